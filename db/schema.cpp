#include "db/schema.hpp"

#include "db/database.hpp"
#include "db/transaction.hpp"

#include <fmt/core.h>

namespace bdisp::db {
namespace {

// Schema v1. Times are UTC seconds since 1970 (INTEGER), steps in hours (REAL, exact for any
// whole number of minutes that matters here), angles in degrees at the edges (sites).
const char* const schema_v1 = R"sql(
CREATE TABLE sites (
    site_id     INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    lat_deg     REAL NOT NULL CHECK (lat_deg BETWEEN -90 AND 90),
    lon_deg     REAL NOT NULL CHECK (lon_deg BETWEEN -360 AND 360),
    created_at  INTEGER NOT NULL
);

CREATE TABLE runs (
    run_id        INTEGER PRIMARY KEY,
    tool_version  TEXT NOT NULL,
    command       TEXT NOT NULL,
    options_json  TEXT NOT NULL,
    inputs_json   TEXT NOT NULL,
    started_at    INTEGER NOT NULL,
    ended_at      INTEGER,          -- NULL: still running, or killed
    exit_code     INTEGER,
    summary_json  TEXT
);

-- Each file ingested for a site. A path can feed several sites (values differ per site).
CREATE TABLE sources (
    source_id       INTEGER PRIMARY KEY,
    site_id         INTEGER NOT NULL REFERENCES sites(site_id),
    path            TEXT NOT NULL,     -- absolute, lexically normal
    size_bytes      INTEGER NOT NULL,
    mtime           INTEGER NOT NULL,  -- UTC seconds
    content_hash    TEXT NOT NULL,     -- XXH64 of the bytes, 16 hex digits
    decode_options  TEXT NOT NULL,     -- what else changes the values (interpolation, ...)
    status          TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    n_messages      INTEGER NOT NULL,  -- messages in the file
    n_used          INTEGER NOT NULL,  -- messages that gave a value at the site
    n_skipped       INTEGER NOT NULL,  -- other messages (parameters, levels not used)
    error_text      TEXT,              -- status 'failed': why
    ingested_at     INTEGER NOT NULL,
    run_id          INTEGER REFERENCES runs(run_id),
    UNIQUE (site_id, path)
);

-- Hybrid-level PV arrays (a coefficients in Pa, then b), stored once.
CREATE TABLE pv_arrays (
    pv_id    INTEGER PRIMARY KEY,
    pv_hash  TEXT NOT NULL UNIQUE,
    n_pv     INTEGER NOT NULL,
    pv       BLOB NOT NULL CHECK (length(pv) = 8 * n_pv)
);

-- One row per message value at the site per source: what lets a later file complete a
-- profile and a changed file replace what it gave.
CREATE TABLE site_values (
    source_id        INTEGER NOT NULL REFERENCES sources(source_id) ON DELETE CASCADE,
    site_id          INTEGER NOT NULL REFERENCES sites(site_id),
    kind             TEXT NOT NULL CHECK (kind IN ('an', 'fc')),
    base_time        INTEGER NOT NULL,
    step_h           REAL NOT NULL,
    ensemble_number  INTEGER NOT NULL,
    level_type       TEXT NOT NULL,  -- isobaric | hybrid | surface
    level            REAL NOT NULL,  -- isobaric: Pa; hybrid: model level number; surface: 0
    variable         TEXT NOT NULL,  -- u v t z gh q lnsp
    value            REAL NOT NULL,  -- SI
    message_index    INTEGER NOT NULL,
    pv_id            INTEGER REFERENCES pv_arrays(pv_id)
);
CREATE INDEX site_values_by_key ON site_values (site_id, kind, base_time, step_h, ensemble_number);
CREATE INDEX site_values_by_source ON site_values (source_id);

-- Complete profiles. levels: n_levels records of 5 IEEE-754 little-endian doubles
-- (pressure_pa, altitude_m, u_m_s, v_m_s, temperature_k), by increasing altitude.
CREATE TABLE profiles (
    profile_id       INTEGER PRIMARY KEY,
    site_id          INTEGER NOT NULL REFERENCES sites(site_id),
    kind             TEXT NOT NULL CHECK (kind IN ('an', 'fc')),
    base_time        INTEGER NOT NULL,
    step_h           REAL NOT NULL,
    ensemble_number  INTEGER NOT NULL,
    valid_time       INTEGER NOT NULL,
    level_type       TEXT NOT NULL,
    n_levels         INTEGER NOT NULL CHECK (n_levels > 0),
    levels           BLOB NOT NULL CHECK (length(levels) = 40 * n_levels),
    UNIQUE (site_id, kind, base_time, step_h, ensemble_number)
);
CREATE INDEX profiles_by_valid_time ON profiles (site_id, kind, step_h, valid_time);

-- Keys whose values do not (yet) make a profile, and what is missing.
CREATE TABLE incomplete_profiles (
    site_id          INTEGER NOT NULL REFERENCES sites(site_id),
    kind             TEXT NOT NULL CHECK (kind IN ('an', 'fc')),
    base_time        INTEGER NOT NULL,
    step_h           REAL NOT NULL,
    ensemble_number  INTEGER NOT NULL,
    valid_time       INTEGER NOT NULL,
    missing          TEXT NOT NULL,
    UNIQUE (site_id, kind, base_time, step_h, ensemble_number)
);
)sql";

// Schema v2: the fitted forecast-error models and what they were fitted from.
// option_key is the canonical text of the stats options that change the statistics
// (db::stats_option_key); a new `bdisp stats` run of a site, option set and lead makes the older
// rows of that key history (current = 0) and adds its own (current = 1): docs/stats.md.
const char* const schema_v2 = R"sql(
CREATE TABLE error_models (
    model_id            INTEGER PRIMARY KEY,
    site_id             INTEGER NOT NULL REFERENCES sites(site_id),
    run_id              INTEGER NOT NULL REFERENCES runs(run_id),
    lead_h              REAL NOT NULL,
    variable            TEXT NOT NULL CHECK (variable IN ('u', 'v', 't', 'p')),
    estimator           TEXT NOT NULL CHECK (estimator IN ('levels', 'grid')),
    option_key          TEXT NOT NULL,
    r0                  REAL NOT NULL,  -- variable's SI unit squared (m2/s2, K2, Pa2)
    z_m                 REAL NOT NULL,
    r0_ci_lo            REAL,           -- 95% block-bootstrap interval; NULL: none
    r0_ci_hi            REAL,
    z_ci_lo_m           REAL,
    z_ci_hi_m           REAL,
    fit_rmse            REAL NOT NULL,  -- variable's unit squared
    n_pairs             INTEGER NOT NULL,
    from_time           INTEGER NOT NULL,  -- first and last base time of the pairs, UTC seconds
    to_time             INTEGER NOT NULL,
    n_bootstrap         INTEGER NOT NULL,
    n_bootstrap_failed  INTEGER NOT NULL,
    current             INTEGER NOT NULL CHECK (current IN (0, 1))
);
CREATE UNIQUE INDEX error_models_current ON error_models (site_id, option_key, lead_h, variable, estimator)
    WHERE current = 1;
CREATE INDEX error_models_by_site ON error_models (site_id, lead_h, variable, estimator);

-- The empirical autocorrelation each model was fitted to, and the fitted curve at its lags.
CREATE TABLE acf (
    model_id    INTEGER NOT NULL REFERENCES error_models(model_id) ON DELETE CASCADE,
    lag_index   INTEGER NOT NULL,
    lag_m       REAL NOT NULL,
    r           REAL,              -- NULL: no products in the bin
    n_products  REAL NOT NULL,
    r_fit       REAL NOT NULL,     -- r0 exp(-lag/z)
    PRIMARY KEY (model_id, lag_index)
);

-- Grid covariance C(z1, z2) of the error (grid estimator): n x n little-endian doubles, row-major,
-- nodes zmin_m + k dz_m.
CREATE TABLE covariances (
    covariance_id  INTEGER PRIMARY KEY,
    site_id        INTEGER NOT NULL REFERENCES sites(site_id),
    run_id         INTEGER NOT NULL REFERENCES runs(run_id),
    lead_h         REAL NOT NULL,
    variable       TEXT NOT NULL CHECK (variable IN ('u', 'v', 't', 'p')),
    option_key     TEXT NOT NULL,
    zmin_m         REAL NOT NULL,
    dz_m           REAL NOT NULL,
    n              INTEGER NOT NULL CHECK (n > 0),
    matrix         BLOB NOT NULL CHECK (length(matrix) = 8 * n * n),
    n_pairs        INTEGER NOT NULL,
    current        INTEGER NOT NULL CHECK (current IN (0, 1))
);
CREATE UNIQUE INDEX covariances_current ON covariances (site_id, option_key, lead_h, variable) WHERE current = 1;

-- Per site x lead x estimator: what the pairing left out, the lag-0 cross-correlations.
CREATE TABLE error_summaries (
    summary_id           INTEGER PRIMARY KEY,
    site_id              INTEGER NOT NULL REFERENCES sites(site_id),
    run_id               INTEGER NOT NULL REFERENCES runs(run_id),
    lead_h               REAL NOT NULL,
    estimator            TEXT NOT NULL CHECK (estimator IN ('levels', 'grid')),
    option_key           TEXT NOT NULL,
    n_forecasts          INTEGER NOT NULL,  -- forecasts of that lead passing the filters
    n_without_analysis   INTEGER NOT NULL,
    n_pairs_used         INTEGER NOT NULL,
    n_not_covering       INTEGER NOT NULL,
    n_level_set_differs  INTEGER NOT NULL,
    n_invalid            INTEGER NOT NULL,
    corr_uv              REAL,
    corr_tp              REAL,
    current              INTEGER NOT NULL CHECK (current IN (0, 1))
);
CREATE UNIQUE INDEX error_summaries_current ON error_summaries (site_id, option_key, lead_h, estimator)
    WHERE current = 1;

-- Bias and standard deviation of the error by altitude (levels: mean altitude of the level).
CREATE TABLE error_profiles (
    summary_id  INTEGER NOT NULL REFERENCES error_summaries(summary_id) ON DELETE CASCADE,
    variable    TEXT NOT NULL CHECK (variable IN ('u', 'v', 't', 'p')),
    k           INTEGER NOT NULL,
    altitude_m  REAL NOT NULL,
    n           INTEGER NOT NULL,
    bias        REAL,
    sd          REAL,
    PRIMARY KEY (summary_id, variable, k)
);
)sql";

// Schema v3 : the correlation of a run's errors in time. Per site x lead x variable,
// the fit rho(dt) = exp(-dt / tau) of the pooled correlation between the run's steps at fixed
// altitude (docs/stats.md "Correlation in time"), and the empirical points it was fitted to.
const char* const schema_v3 = R"sql(
CREATE TABLE temporal_models (
    temporal_id         INTEGER PRIMARY KEY,
    site_id             INTEGER NOT NULL REFERENCES sites(site_id),
    run_id              INTEGER NOT NULL REFERENCES runs(run_id),
    lead_h              REAL NOT NULL,
    variable            TEXT NOT NULL CHECK (variable IN ('u', 'v', 't', 'p')),
    option_key          TEXT NOT NULL,
    tau_h               REAL NOT NULL CHECK (tau_h > 0),
    tau_ci_lo_h         REAL,           -- 95% block-bootstrap interval; NULL: none
    tau_ci_hi_h         REAL,
    fit_rmse            REAL NOT NULL,  -- of the correlation, dimensionless
    n_runs              INTEGER NOT NULL,
    from_time           INTEGER NOT NULL,
    to_time             INTEGER NOT NULL,
    n_bootstrap         INTEGER NOT NULL,
    n_bootstrap_failed  INTEGER NOT NULL,
    current             INTEGER NOT NULL CHECK (current IN (0, 1))
);
CREATE UNIQUE INDEX temporal_models_current ON temporal_models (site_id, option_key, lead_h, variable)
    WHERE current = 1;

CREATE TABLE temporal_acf (
    temporal_id  INTEGER NOT NULL REFERENCES temporal_models(temporal_id) ON DELETE CASCADE,
    lag_index    INTEGER NOT NULL,
    lag_h        REAL NOT NULL,
    rho          REAL,              -- NULL: no variance
    n_pairs      INTEGER NOT NULL,  -- runs holding both steps
    rho_fit      REAL NOT NULL,     -- exp(-lag_h / tau_h)
    PRIMARY KEY (temporal_id, lag_index)
);
)sql";

// Schema v4 (hostile GRIB, docs/robustness.md): what a file holds that is not stored, kept with its sources row: one
// sentence per line (a wanted field whose bitmap masks the site, a file of fields bdisp does not
// use), NULL when there is none. ALTER TABLE ... ADD COLUMN changes the table in place: every row
// is kept, with notes NULL.
const char* const schema_v4 = R"sql(
ALTER TABLE sources ADD COLUMN notes TEXT;
)sql";

// Schema v5: the quick identity of each source (db/content_hash.hpp file_quick_hash: size, mtime in
// nanoseconds, and a sample of the bytes), with which a re-run skips an unchanged file without
// reading it whole (docs/catalog.md, "Unchanged files"). NULL for the rows of older runs.
const char* const schema_v5 = R"sql(
ALTER TABLE sources ADD COLUMN quick_hash TEXT;
)sql";

// Schema v6: a file's values at the site for one profile key in one row, not a row per message
// (docs/catalog.md, "Values at the site"): the writer stores a few rows per file instead of one per
// message. value_list is a JSON array of [level_type, level, variable, value, message_index, pv_id
// or null], one per message of the key; doubles in 17 significant digits (they read back to the
// bit). site_values stays, as a view of one row per value, for reading. The rows of v5 are moved
// over in this step (json() keeps printf's digits as the number's text).
const char* const schema_v6 = R"sql(
CREATE TABLE site_value_sets (
    set_id           INTEGER PRIMARY KEY,
    source_id        INTEGER NOT NULL REFERENCES sources(source_id) ON DELETE CASCADE,
    site_id          INTEGER NOT NULL REFERENCES sites(site_id),
    kind             TEXT NOT NULL CHECK (kind IN ('an', 'fc')),
    base_time        INTEGER NOT NULL,
    step_h           REAL NOT NULL,
    ensemble_number  INTEGER NOT NULL,
    n_values         INTEGER NOT NULL CHECK (n_values > 0),
    value_list       TEXT NOT NULL,
    UNIQUE (site_id, kind, base_time, step_h, ensemble_number, source_id)
);
CREATE INDEX site_value_sets_by_source ON site_value_sets (source_id);
INSERT INTO site_value_sets (source_id, site_id, kind, base_time, step_h, ensemble_number, n_values, value_list)
SELECT source_id, site_id, kind, base_time, step_h, ensemble_number, count(*),
       json_group_array(json_array(level_type, json(printf('%!.17g', level)), variable,
                                   json(printf('%!.17g', value)), message_index, pv_id))
FROM (SELECT * FROM site_values ORDER BY source_id, message_index, level_type, level, variable)
GROUP BY source_id, site_id, kind, base_time, step_h, ensemble_number;
DROP TABLE site_values;
CREATE VIEW site_values AS
SELECT s.source_id, s.site_id, s.kind, s.base_time, s.step_h, s.ensemble_number,
       json_extract(v.value, '$[0]') AS level_type,
       CAST(json_extract(v.value, '$[1]') AS REAL) AS level,
       json_extract(v.value, '$[2]') AS variable,
       CAST(json_extract(v.value, '$[3]') AS REAL) AS value,
       json_extract(v.value, '$[4]') AS message_index,
       json_extract(v.value, '$[5]') AS pv_id
FROM site_value_sets s, json_each(s.value_list) v;
)sql";

// Schema v7: the history's size (docs/catalog.md, "Covariances"). A covariance C(z_i, z_j) is symmetric to the bit
// (bdisp stats makes it so), so a new row stores its lower triangle (layout 'lower': row i holds
// C(z_i, z_0..z_i), 8 n (n + 1) / 2 bytes, half of the full matrix); a row of before stays 'full'
// (n x n, row-major). A retired row (current = 0) keeps its run, grid and n_pairs but not its matrix
// (NULL): nothing reads a retired covariance back, and each run of 24 grid covariances would add
// 24 MB of history. The table is rebuilt (SQLite cannot change a CHECK in place); the matrices of
// the rows retired before this step are dropped by the same rule.
const char* const schema_v7 = R"sql(
CREATE TABLE covariances_v7 (
    covariance_id  INTEGER PRIMARY KEY,
    site_id        INTEGER NOT NULL REFERENCES sites(site_id),
    run_id         INTEGER NOT NULL REFERENCES runs(run_id),
    lead_h         REAL NOT NULL,
    variable       TEXT NOT NULL CHECK (variable IN ('u', 'v', 't', 'p')),
    option_key     TEXT NOT NULL,
    zmin_m         REAL NOT NULL,
    dz_m           REAL NOT NULL,
    n              INTEGER NOT NULL CHECK (n > 0),
    layout         TEXT NOT NULL CHECK (layout IN ('full', 'lower')),
    matrix         BLOB CHECK (matrix IS NULL OR
                               length(matrix) = CASE layout WHEN 'full' THEN 8 * n * n ELSE 4 * n * (n + 1) END),
    n_pairs        INTEGER NOT NULL,
    current        INTEGER NOT NULL CHECK (current IN (0, 1)),
    CHECK (matrix IS NOT NULL OR current = 0)
);
INSERT INTO covariances_v7 (covariance_id, site_id, run_id, lead_h, variable, option_key, zmin_m, dz_m, n, layout,
                            matrix, n_pairs, current)
SELECT covariance_id, site_id, run_id, lead_h, variable, option_key, zmin_m, dz_m, n, 'full',
       CASE WHEN current = 1 THEN matrix END, n_pairs, current
FROM covariances;
DROP TABLE covariances;
ALTER TABLE covariances_v7 RENAME TO covariances;
CREATE UNIQUE INDEX covariances_current ON covariances (site_id, option_key, lead_h, variable) WHERE current = 1;
)sql";

}  // namespace

const std::vector<Migration>& migrations() {
    static const std::vector<Migration> steps = {
        {1, std::string(schema_v1) + fmt::format("PRAGMA application_id = {};\n", catalog_application_id)},
        {2, schema_v2},
        {3, schema_v3},
        {4, schema_v4},
        {5, schema_v5},
        {6, schema_v6},
        {7, schema_v7},
    };
    return steps;
}

int latest_schema_version() { return migrations().back().version; }

int migrate(Database& db) {
    int applied = 0;
    for (const Migration& m : migrations()) {
        Transaction tx(db);
        // Read inside the write lock: another process may have migrated meanwhile.
        if (db.pragma_int("user_version") >= m.version) continue;
        db.exec(m.sql);
        db.exec(fmt::format("PRAGMA user_version = {}", m.version));
        tx.commit();
        ++applied;
    }
    return applied;
}

}  // namespace bdisp::db
