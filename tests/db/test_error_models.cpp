// Schema v2 and the error-model store on real SQLite files: the v1 -> v2 migration keeps the
// profiles, a v2 catalog opens, a new stats run replaces the current rows of its site, option set
// and leads and keeps the history, one failed store changes nothing, and what is read back is what
// was written (blobs bit for bit).

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "db/schema.hpp"
#include "db/statement.hpp"
#include "db/transaction.hpp"
#include "tests/db/temp_dir.hpp"

#include <fmt/core.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

using namespace bdisp;
using namespace bdisp::db;
using bdisp::test::TempDir;

namespace {

long long count(Catalog& c, const std::string& sql) {
    Statement st(c.database(), sql);
    return st.step() ? st.column_int64(0) : -1;
}

StoredErrorModel model(double lead, const std::string& var, const std::string& est, double r0, double z) {
    StoredErrorModel m;
    m.lead_h = lead;
    m.variable = var;
    m.estimator = est;
    m.r0 = r0;
    m.z_m = z;
    m.r0_ci_lo = 0.9 * r0;
    m.r0_ci_hi = 1.1 * r0;
    m.z_ci_lo_m = 0.8 * z;  // z_ci_hi_m left empty: stored as NULL
    m.fit_rmse = 0.01;
    m.n_pairs = 40;
    m.from = 1167609600;  // 2007-01-01
    m.to = 1170979200;
    m.n_bootstrap = 200;
    for (int l = 0; l < 4; ++l)
        m.acf.push_back({100.0 * l, l == 2 ? std::nullopt : std::optional<double>(r0 * std::exp(-100.0 * l / z)),
                         l == 2 ? 0.0 : 10.0 * (4 - l), r0 * std::exp(-100.0 * l / z)});
    return m;
}

StatsRunResults run_of(const std::string& key, std::vector<double> leads, std::vector<StoredErrorModel> models) {
    StatsRunResults r;
    r.run = {"test", "stats", "{}", "[]", 1000};
    r.ended_at = 1001;
    r.summary_json = "{}";
    r.site = "arbatax";
    r.option_key = key;
    r.leads_h = std::move(leads);
    r.models = std::move(models);
    return r;
}

}  // namespace

TEST(SchemaV2, MigratingAV1CatalogWithProfilesKeepsThemAndAddsTheErrorTables) {
    TempDir dir;
    const auto path = dir / "v1.sqlite";
    const std::vector<ProfileLevel> levels = {{100000.0, 111.0, 1.25, -2.5, 288.0},
                                              {50000.0, 5574.0, 10.0 / 3.0, 0.1, 252.0}};
    {
        // A catalog as a build of schema v1 left it: only the first step, one site, one profile.
        Database db(path, OpenMode::create);
        Transaction tx(db);
        db.exec(migrations().front().sql);
        db.exec("PRAGMA user_version = 1");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('arbatax', 39.93, 9.7, 0)");
        Statement st(db,
                     "INSERT INTO profiles (site_id, kind, base_time, step_h, ensemble_number, valid_time, "
                     "level_type, n_levels, levels) VALUES (1, 'fc', 1167609600, 6, 0, 1167631200, 'isobaric', 2, ?1)");
        const auto blob = encode_levels(levels);
        st.bind_blob(1, blob);
        st.run();
        tx.commit();
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    EXPECT_GE(latest_schema_version(), 3);
    ProfileQuery q;
    q.site = "arbatax";
    const auto profiles = cat.profiles(q);
    ASSERT_EQ(profiles.size(), 1u);
    EXPECT_EQ(profiles[0].key.step_h, 6.0);
    ASSERT_EQ(profiles[0].levels.size(), 2u);
    EXPECT_EQ(profiles[0].levels[1].u_m_s, 10.0 / 3.0);  // bit for bit
    for (const char* table :
         {"error_models", "acf", "covariances", "error_summaries", "error_profiles", "temporal_models", "temporal_acf"})
        EXPECT_EQ(count(cat, std::string("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = '") +
                                 table + "'"),
                  1)
            << table;
    // The migrated catalog takes a stats run.
    store_stats_run(cat, run_of("k", {6}, {model(6, "u", "levels", 2.0, 1000.0)}));
    EXPECT_EQ(count(cat, "SELECT count(*) FROM error_models"), 1);
}

TEST(SchemaV2, AV2CatalogOpensReadOnlyAndAgainForWriting) {
    TempDir dir;
    const auto path = dir / "v2.sqlite";
    {
        Catalog cat(path, OpenMode::create);
        cat.ensure_site("arbatax", 39.93, 9.7);
        store_stats_run(cat, run_of("k", {6}, {model(6, "u", "levels", 2.0, 1000.0)}));
    }
    {
        Catalog cat(path, OpenMode::read_only);
        EXPECT_EQ(cat.schema_version(), latest_schema_version());
        EXPECT_EQ(current_error_models(cat, "arbatax", 6).size(), 1u);
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
}

TEST(SchemaV3, AV2CatalogMigratesKeepingItsModelsAndStoresTemporalOnes) {
    TempDir dir;
    const auto path = dir / "v2.sqlite";
    {
        // A catalog as a build of schema v2 left it, holding one error model.
        Database db(path, OpenMode::create);
        Transaction tx(db);
        db.exec(migrations()[0].sql);
        db.exec(migrations()[1].sql);
        db.exec("PRAGMA user_version = 2");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('arbatax', 39.93, 9.7, 0)");
        db.exec(
            "INSERT INTO runs (tool_version, command, options_json, inputs_json, started_at) "
            "VALUES ('old', 'stats', '{}', '[]', 5)");
        db.exec(
            "INSERT INTO error_models (site_id, run_id, lead_h, variable, estimator, option_key, r0, z_m, fit_rmse, "
            "n_pairs, from_time, to_time, n_bootstrap, n_bootstrap_failed, current) "
            "VALUES (1, 1, 6, 'u', 'levels', 'k', 2.5, 1500, 0.01, 40, 0, 1, 0, 0, 1)");
        tx.commit();
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    const auto old = current_error_models(cat, "arbatax", 6);
    ASSERT_EQ(old.size(), 1u);
    EXPECT_EQ(old[0].r0, 2.5);
    EXPECT_THROW(current_temporal_models(cat, "arbatax", 6), DataError);  // none yet, named

    auto r = run_of("k", {6, 12}, {model(6, "u", "levels", 2.0, 1000.0)});
    for (const char* v : {"u", "t"}) {
        StoredTemporalModel t;
        t.lead_h = 6;
        t.variable = v;
        t.tau_h = std::string(v) == "u" ? 30.0 : 40.0;
        t.tau_ci_lo_h = 0.9 * t.tau_h;  // hi left empty: NULL
        t.fit_rmse = 0.004;
        t.n_runs = 300;
        t.from = 1167609600;
        t.to = 1170979200;
        t.n_bootstrap = 100;
        t.points = {{6.0, 0.82, 300, std::exp(-6.0 / t.tau_h)}, {12.0, std::nullopt, 0, std::exp(-12.0 / t.tau_h)}};
        r.temporal_models.push_back(t);
    }
    store_stats_run(cat, r);
    const auto t = current_temporal_models(cat, "arbatax", 6);
    ASSERT_EQ(t.size(), 2u);
    EXPECT_EQ(t[0].variable, "u");
    EXPECT_EQ(t[1].variable, "t");
    EXPECT_EQ(t[0].tau_h, 30.0);
    EXPECT_EQ(t[0].tau_ci_lo_h, 27.0);
    EXPECT_FALSE(t[0].tau_ci_hi_h.has_value());
    EXPECT_EQ(t[0].option_key, "k");
    ASSERT_EQ(t[0].points.size(), 2u);
    EXPECT_EQ(t[0].points[0].rho, 0.82);
    EXPECT_FALSE(t[0].points[1].rho.has_value());
    EXPECT_EQ(t[0].points[1].rho_fit, std::exp(-12.0 / 30.0));
    // A later run of the same key and lead replaces them (history kept), another lead has none.
    store_stats_run(cat, run_of("k", {6}, {model(6, "u", "levels", 2.0, 1000.0)}));
    EXPECT_THROW(current_temporal_models(cat, "arbatax", 6), DataError);
    ErrorModelQuery q;
    q.site = "arbatax";
    q.history = true;
    EXPECT_EQ(temporal_models(cat, q).size(), 2u);
    EXPECT_THROW(current_temporal_models(cat, "arbatax", 12), DataError);
}

TEST(ErrorModelStore, WhatIsStoredIsReadBack) {
    TempDir dir;
    Catalog cat(dir / "c.sqlite", OpenMode::create);
    cat.ensure_site("arbatax", 39.93, 9.7);
    auto r = run_of("dz=100", {6}, {model(6, "u", "levels", 2.0, 1000.0), model(6, "t", "levels", 0.5, 1500.0)});
    StoredCovariance c;
    c.lead_h = 6;
    c.variable = "t";
    c.zmin_m = 0;
    c.dz_m = 100;
    c.n = 3;
    c.matrix = {1.0, 0.5, 1.0 / 3.0, 0.5, 1.0, 0.25, 1.0 / 3.0, 0.25, 1.0};
    c.n_pairs = 40;
    r.covariances = {c};
    StoredLeadSummary s;
    s.lead_h = 6;
    s.estimator = "levels";
    s.n_forecasts = 41;
    s.n_without_analysis = 1;
    s.n_pairs_used = 40;
    s.corr_uv = 0.125;
    s.by_altitude = {{"u", {111.0, 5574.0}, {40, 40}, {0.25, std::nullopt}, {1.5, 1.25}}};
    r.summaries = {s};
    const std::int64_t run_id = store_stats_run(cat, r);

    const auto models = current_error_models(cat, "arbatax", 6, "levels");
    ASSERT_EQ(models.size(), 2u);
    EXPECT_EQ(models[0].variable, "u");  // u before t
    EXPECT_EQ(models[1].variable, "t");
    const auto& m = models[1];
    EXPECT_EQ(m.run_id, run_id);
    EXPECT_EQ(m.r0, 0.5);
    EXPECT_EQ(m.z_m, 1500.0);
    EXPECT_EQ(m.r0_ci_hi, 0.55);
    EXPECT_FALSE(m.z_ci_hi_m);
    EXPECT_EQ(m.n_pairs, 40);
    EXPECT_EQ(m.from, 1167609600);
    EXPECT_EQ(m.option_key, "dz=100");
    ASSERT_EQ(m.acf.size(), 4u);
    EXPECT_FALSE(m.acf[2].r);
    EXPECT_EQ(m.acf[1].lag_m, 100.0);
    EXPECT_EQ(*m.acf[1].r, 0.5 * std::exp(-100.0 / 1500.0));

    const StoredCovariance back = current_covariance(cat, "arbatax", 6, "t");
    EXPECT_EQ(back.n, 3);
    EXPECT_EQ(back.matrix, c.matrix);  // bit for bit
    EXPECT_THROW(current_covariance(cat, "arbatax", 6, "u"), DataError);

    const auto sums = current_lead_summaries(cat, "arbatax");
    ASSERT_EQ(sums.size(), 1u);
    EXPECT_EQ(sums[0].n_forecasts, 41);
    EXPECT_EQ(sums[0].corr_uv, 0.125);
    EXPECT_FALSE(sums[0].corr_tp);
    ASSERT_EQ(sums[0].by_altitude.size(), 1u);
    EXPECT_EQ(sums[0].by_altitude[0].altitude_m[1], 5574.0);
    EXPECT_FALSE(sums[0].by_altitude[0].bias[1]);

    // No models for another lead or estimator: one sentence naming them and the leads that have some.
    try {
        current_error_models(cat, "arbatax", 18, "levels");
        ADD_FAILURE() << "no throw";
    } catch (const DataError& e) {
        const std::string w = e.what();
        EXPECT_NE(w.find("lead 18 h"), std::string::npos) << w;
        EXPECT_NE(w.find("leads with models: 6 h"), std::string::npos) << w;
    }
    EXPECT_THROW(current_error_models(cat, "nowhere", 6), DataError);
}

TEST(ErrorModelStore, ANewRunReplacesTheCurrentRowsOfItsOptionSetAndLeadsAndKeepsTheHistory) {
    TempDir dir;
    Catalog cat(dir / "c.sqlite", OpenMode::create);
    cat.ensure_site("arbatax", 39.93, 9.7);
    const std::int64_t a =
        store_stats_run(cat, run_of("K", {6, 18},
                                    {model(6, "u", "levels", 2.0, 1000.0), model(6, "v", "levels", 3.0, 1100.0),
                                     model(18, "u", "levels", 4.0, 1200.0)}));
    // Run b: same option set, only lead 6, and only u could be fitted.
    const std::int64_t b = store_stats_run(cat, run_of("K", {6}, {model(6, "u", "levels", 2.5, 900.0)}));
    // Run c: another option set (say --months 2): its rows coexist.
    const std::int64_t c = store_stats_run(cat, run_of("K-feb", {6}, {model(6, "u", "levels", 7.0, 700.0)}));

    ErrorModelQuery q;
    q.site = "arbatax";
    q.option_key = "K";
    auto current = error_models(cat, q);
    ASSERT_EQ(current.size(), 2u);
    EXPECT_EQ(current[0].lead_h, 6.0);
    EXPECT_EQ(current[0].run_id, b);  // replaced by b
    EXPECT_EQ(current[0].r0, 2.5);
    EXPECT_EQ(current[1].lead_h, 18.0);  // lead 18 was not in b: untouched
    EXPECT_EQ(current[1].run_id, a);
    // Lead 6 v failed in b: the current models of a lead come from one run, so it is history now.
    q.history = true;
    const auto all = error_models(cat, q);
    ASSERT_EQ(all.size(), 4u);
    long n_old = 0;
    for (const auto& m : all) n_old += m.current ? 0 : 1;
    EXPECT_EQ(n_old, 2);                                       // a's lead 6 u and v
    EXPECT_EQ(count(cat, "SELECT count(*) FROM acf"), 5 * 4);  // history keeps its curves

    // The read API: without an option key, the option set of the newest run (c); with one, that set.
    const auto newest = current_error_models(cat, "arbatax", 6);
    ASSERT_EQ(newest.size(), 1u);
    EXPECT_EQ(newest[0].run_id, c);
    EXPECT_EQ(current_error_models(cat, "arbatax", 6, "levels", std::string("K"))[0].run_id, b);
    EXPECT_THROW(current_error_models(cat, "arbatax", 6, "grid"), DataError);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM runs WHERE command = 'stats' AND ended_at IS NOT NULL"), 3);
}

TEST(ErrorModelStore, AFailedStoreLeavesTheCatalogAsBefore) {
    TempDir dir;
    Catalog cat(dir / "c.sqlite", OpenMode::create);
    cat.ensure_site("arbatax", 39.93, 9.7);
    store_stats_run(cat, run_of("K", {6}, {model(6, "u", "levels", 2.0, 1000.0)}));
    // A run whose last write fails (a covariance blob of the wrong size), after its runs row, the
    // retirement of the old rows and its models were written: the transaction rolls back.
    auto bad = run_of("K", {6}, {model(6, "u", "levels", 9.0, 500.0)});
    StoredCovariance c;
    c.lead_h = 6;
    c.variable = "u";
    c.n = 2;
    c.matrix = {1.0, 2.0, 3.0};
    bad.covariances = {c};
    EXPECT_THROW(store_stats_run(cat, bad), DataError);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM runs"), 1);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM error_models"), 1);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM acf"), 4);
    const auto m = current_error_models(cat, "arbatax", 6);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0].r0, 2.0);
}

TEST(ErrorModelStore, TheOptionKeyIsCanonical) {
    StatsOptionSet a;
    a.months = {12, 1, 2, 1};
    StatsOptionSet b;
    b.months = {1, 2, 12};
    EXPECT_EQ(stats_option_key(a), stats_option_key(b));
    EXPECT_EQ(stats_option_key(StatsOptionSet{}), "dz=100 zmin=0 zmax=35000 max_lag=15000 months=all from=- to=-");
    b.from = 1167609600;
    EXPECT_NE(stats_option_key(b).find("from=2007-01-01T00:00:00Z"), std::string::npos) << stats_option_key(b);
}

namespace {

StoredCovariance covariance(double lead, const std::string& var, std::vector<double> matrix, int n) {
    StoredCovariance c;
    c.lead_h = lead;
    c.variable = var;
    c.zmin_m = 0;
    c.dz_m = 100;
    c.n = n;
    c.matrix = std::move(matrix);
    c.n_pairs = 40;
    return c;
}

std::string text(Catalog& c, const std::string& sql) {
    Statement st(c.database(), sql);
    return st.step() && !st.column_is_null(0) ? st.column_text(0) : "NULL";
}

}  // namespace

// Schema v7: a symmetric covariance is stored as its lower triangle (half the bytes) and read back whole, bit for
// bit; a matrix that is not symmetric to the bit (never one of bdisp stats) is stored whole.
TEST(SchemaV7, ASymmetricCovarianceIsStoredAsItsLowerTriangleAndReadBackWhole) {
    TempDir dir;
    Catalog cat(dir / "c.sqlite", OpenMode::create);
    cat.ensure_site("arbatax", 39.93, 9.7);
    auto r = run_of("K", {6}, {model(6, "u", "grid", 2.0, 1000.0)});
    const std::vector<double> sym = {1.0, 0.5, 1.0 / 3.0, 0.5, 1.0, -0.0, 1.0 / 3.0, -0.0, 1.0};
    const std::vector<double> asym = {1.0, 0.5, 0.25, 0.5000000000000001, 1.0, 0.125, 0.25, 0.125, 1.0};
    r.covariances = {covariance(6, "u", sym, 3), covariance(6, "v", asym, 3)};
    store_stats_run(cat, r);
    EXPECT_EQ(text(cat, "SELECT layout FROM covariances WHERE variable = 'u'"), "lower");
    EXPECT_EQ(count(cat, "SELECT length(matrix) FROM covariances WHERE variable = 'u'"), 8 * 6);
    EXPECT_EQ(text(cat, "SELECT layout FROM covariances WHERE variable = 'v'"), "full");
    EXPECT_EQ(count(cat, "SELECT length(matrix) FROM covariances WHERE variable = 'v'"), 8 * 9);
    const StoredCovariance u = current_covariance(cat, "arbatax", 6, "u"),
                           v = current_covariance(cat, "arbatax", 6, "v");
    ASSERT_EQ(u.matrix.size(), 9u);
    for (std::size_t i = 0; i < 9; ++i) {
        EXPECT_EQ(u.matrix[i], sym[i]);
        EXPECT_EQ(std::signbit(u.matrix[i]), std::signbit(sym[i]));
    }
    EXPECT_EQ(v.matrix, asym);
}

// A run that replaces the current covariance keeps the old row (its run, grid and pairs) but drops its matrix: the
// history of the models stays whole, and the catalog does not grow by the grids of every run.
TEST(SchemaV7, ARetiredCovarianceKeepsItsRowButNotItsMatrix) {
    TempDir dir;
    Catalog cat(dir / "c.sqlite", OpenMode::create);
    cat.ensure_site("arbatax", 39.93, 9.7);
    auto first = run_of("K", {6}, {model(6, "u", "grid", 2.0, 1000.0)});
    first.covariances = {covariance(6, "u", {4.0, 1.0, 1.0, 4.0}, 2)};
    const std::int64_t a = store_stats_run(cat, first);
    auto second = run_of("K", {6}, {model(6, "u", "grid", 2.5, 900.0)});
    second.covariances = {covariance(6, "u", {5.0, 2.0, 2.0, 5.0}, 2)};
    const std::int64_t b = store_stats_run(cat, second);
    // Another option set's covariance is not retired by either.
    auto other = run_of("K-feb", {6}, {model(6, "u", "grid", 3.0, 800.0)});
    other.covariances = {covariance(6, "u", {6.0, 3.0, 3.0, 6.0}, 2)};
    store_stats_run(cat, other);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM covariances"), 3);
    EXPECT_EQ(count(cat, fmt::format("SELECT current FROM covariances WHERE run_id = {}", a)), 0);
    EXPECT_EQ(text(cat, fmt::format("SELECT matrix FROM covariances WHERE run_id = {}", a)), "NULL");
    EXPECT_EQ(count(cat, fmt::format("SELECT n_pairs FROM covariances WHERE run_id = {}", a)), 40);
    EXPECT_EQ(current_covariance(cat, "arbatax", 6, "u", std::string("K")).matrix, (std::vector<double>{5, 2, 2, 5}));
    EXPECT_EQ(current_covariance(cat, "arbatax", 6, "u", std::string("K")).run_id, b);
    EXPECT_EQ(current_covariance(cat, "arbatax", 6, "u", std::string("K-feb")).matrix,
              (std::vector<double>{6, 3, 3, 6}));
    // The retired run's models are history, whole.
    ErrorModelQuery q;
    q.site = "arbatax";
    q.history = true;
    EXPECT_EQ(error_models(cat, q).size(), 3u);
    // A row without its matrix cannot be current.
    EXPECT_THROW(cat.database().exec("INSERT INTO covariances (site_id, run_id, lead_h, variable, option_key, zmin_m, "
                                     "dz_m, n, layout, matrix, n_pairs, current) VALUES (1, " +
                                     std::to_string(b) + ", 18, 'u', 'K', 0, 100, 2, 'lower', NULL, 40, 1)"),
                 DbError);
}

// An old catalog (schema v6, full n x n matrices, a retired one among them) migrates: the current covariance reads
// back bit for bit and stays 'full'; the retired one loses its matrix by the same rule; the next run stores a
// triangle and retires the old current one.
TEST(SchemaV7, AV6CatalogWithCovariancesMigratesKeepingTheCurrentOnes) {
    TempDir dir;
    const auto path = dir / "v6.sqlite";
    const std::vector<double> full = {2.0, 0.75, 0.75, 3.0};
    {
        Database db(path, OpenMode::create);
        Transaction tx(db);
        for (int i = 0; i < 6; ++i) db.exec(migrations()[static_cast<std::size_t>(i)].sql);
        db.exec("PRAGMA user_version = 6");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('arbatax', 39.93, 9.7, 0)");
        db.exec(
            "INSERT INTO runs (tool_version, command, options_json, inputs_json, started_at) "
            "VALUES ('old', 'stats', '{}', '[]', 0), ('old', 'stats', '{}', '[]', 1)");
        Statement st(db,
                     "INSERT INTO covariances (site_id, run_id, lead_h, variable, option_key, zmin_m, dz_m, n, matrix, "
                     "n_pairs, current) VALUES (1, ?1, 6, 'u', 'K', 0, 100, 2, ?2, 30, ?3)");
        std::vector<std::byte> blob(full.size() * sizeof(double));
        std::memcpy(blob.data(), full.data(), blob.size());
        st.bind(1, 1).bind_blob(2, blob).bind(3, 0);
        st.run();
        st.reset();
        st.bind(1, 2).bind_blob(2, blob).bind(3, 1);
        st.run();
        tx.commit();
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    EXPECT_GE(latest_schema_version(), 7);
    EXPECT_EQ(count(cat, "SELECT count(*) FROM covariances"), 2);
    EXPECT_EQ(text(cat, "SELECT matrix FROM covariances WHERE run_id = 1"), "NULL");
    EXPECT_EQ(text(cat, "SELECT layout FROM covariances WHERE run_id = 2"), "full");
    const StoredCovariance c = current_covariance(cat, "arbatax", 6, "u");
    EXPECT_EQ(c.run_id, 2);
    EXPECT_EQ(c.n_pairs, 30);
    EXPECT_EQ(c.matrix, full);
    auto next = run_of("K", {6}, {model(6, "u", "grid", 2.5, 900.0)});
    next.covariances = {covariance(6, "u", {5.0, 2.0, 2.0, 5.0}, 2)};
    const std::int64_t id = store_stats_run(cat, next);
    EXPECT_EQ(text(cat, "SELECT matrix FROM covariances WHERE run_id = 2"), "NULL");
    EXPECT_EQ(text(cat, fmt::format("SELECT layout FROM covariances WHERE run_id = {}", id)), "lower");
    EXPECT_EQ(current_covariance(cat, "arbatax", 6, "u").matrix, (std::vector<double>{5, 2, 2, 5}));
}
