#include "db/error_models.hpp"

#include "core/error.hpp"
#include "db/statement.hpp"
#include "db/transaction.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <set>

namespace bdisp::db {
namespace {

std::optional<double> finite_or_null(double x) {
    if (std::isfinite(x)) return x;
    return std::nullopt;
}

std::vector<std::byte> encode_doubles(const std::vector<double>& v) {
    std::vector<std::byte> out(v.size() * sizeof(double));
    if (!v.empty()) std::memcpy(out.data(), v.data(), out.size());
    return out;
}

std::vector<double> decode_doubles(const std::vector<std::byte>& blob) {
    std::vector<double> v(blob.size() / sizeof(double));
    if (!v.empty()) std::memcpy(v.data(), blob.data(), v.size() * sizeof(double));
    return v;
}

// The lower triangle of a row-major n x n matrix, row by row (C(z_i, z_0..z_i)), when the matrix is
// symmetric to the bit (as bdisp stats makes its covariances): what schema v7 stores, half the bytes.
std::optional<std::vector<double>> lower_triangle(const std::vector<double>& m, int n) {
    const auto un = static_cast<std::size_t>(n);
    std::vector<double> out;
    out.reserve(un * (un + 1) / 2);
    for (std::size_t i = 0; i < un; ++i)
        for (std::size_t j = 0; j <= i; ++j) {
            const double a = m[i * un + j], b = m[j * un + i];
            if (std::bit_cast<std::uint64_t>(a) != std::bit_cast<std::uint64_t>(b)) return std::nullopt;  // NaN, -0 too
            out.push_back(a);
        }
    return out;
}

// The row-major n x n matrix of a stored one: 'full' as it is, 'lower' mirrored.
std::vector<double> full_matrix(const std::vector<double>& stored, const std::string& layout, int n) {
    if (layout == "full") return stored;
    const auto un = static_cast<std::size_t>(n);
    std::vector<double> m(un * un);
    std::size_t k = 0;
    for (std::size_t i = 0; i < un; ++i)
        for (std::size_t j = 0; j <= i; ++j, ++k) m[i * un + j] = m[j * un + i] = stored[k];
    return m;
}

std::optional<double> column_optional(const Statement& st, int col) {
    if (st.column_is_null(col)) return std::nullopt;
    return st.column_double(col);
}

int variable_rank(const std::string& v) {
    constexpr const char* order[] = {"u", "v", "t", "p"};
    for (int i = 0; i < 4; ++i)
        if (v == order[i]) return i;
    return 4;
}

bool has_v2(Catalog& catalog) { return catalog.schema_version() >= 2; }
bool has_v3(Catalog& catalog) { return catalog.schema_version() >= 3; }

// Retires the current rows of (site, option key, lead) in one table.
void retire(Database& db, const char* table, std::int64_t site_id, const std::string& key, double lead_h) {
    // A retired covariance keeps its row but not its matrix (docs/catalog.md, "Covariances").
    const bool drop_matrix = std::strcmp(table, "covariances") == 0;
    Statement st(db, fmt::format("UPDATE {} SET current = 0{} WHERE site_id = ?1 AND option_key = ?2 AND lead_h = ?3 "
                                 "AND current = 1",
                                 table, drop_matrix ? ", matrix = NULL" : ""));
    st.bind(1, site_id).bind(2, key).bind(3, lead_h);
    st.run();
}

std::string leads_with_models(Catalog& catalog, std::int64_t site_id, const std::string& estimator) {
    Statement st(catalog.database(),
                 "SELECT DISTINCT lead_h FROM error_models WHERE site_id = ?1 AND estimator = ?2 AND current = 1 "
                 "ORDER BY lead_h");
    st.bind(1, site_id).bind(2, estimator);
    std::string out;
    while (st.step()) out += (out.empty() ? "" : ", ") + fmt::format("{}", st.column_double(0));
    return out.empty() ? "none" : out + " h";
}

// The option set of the newest run with current rows of (site, lead[, estimator]) in `table`.
std::optional<std::string> newest_option_key(Catalog& catalog, const char* table, std::int64_t site_id, double lead_h,
                                             const std::optional<std::string>& estimator) {
    Statement st(catalog.database(),
                 fmt::format("SELECT option_key FROM {} WHERE site_id = ?1 AND lead_h = ?2 AND current = 1 {} "
                             "ORDER BY run_id DESC LIMIT 1",
                             table, estimator ? "AND estimator = ?3" : ""));
    st.bind(1, site_id).bind(2, lead_h);
    if (estimator) st.bind(3, *estimator);
    if (st.step()) return st.column_text(0);
    return std::nullopt;
}

// The WHERE clauses an ErrorModelQuery asks for, on a table aliased m with site_id, lead_h,
// option_key, current (and estimator when `with_estimator`); parameters ?1 site, ?2 lead,
// ?3 estimator, ?4 option key, bound by bind_query_filters.
std::string query_filters(const ErrorModelQuery& q, const std::optional<Site>& site, bool with_estimator) {
    std::string sql;
    if (site) sql += " AND m.site_id = ?1";
    if (q.lead_h) sql += " AND m.lead_h = ?2";
    if (with_estimator && q.estimator) sql += " AND m.estimator = ?3";
    if (q.option_key) sql += " AND m.option_key = ?4";
    if (!q.history) sql += " AND m.current = 1";
    return sql;
}

void bind_query_filters(Statement& st, const ErrorModelQuery& q, const std::optional<Site>& site, bool with_estimator) {
    if (site) st.bind(1, site->id);
    if (q.lead_h) st.bind(2, *q.lead_h);
    if (with_estimator && q.estimator) st.bind(3, *q.estimator);
    if (q.option_key) st.bind(4, *q.option_key);
}

}  // namespace

std::string stats_option_key(const StatsOptionSet& o) {
    std::set<int> months(o.months.begin(), o.months.end());
    std::string m;
    for (int x : months) {
        // Appended in two steps: g++ 12 at -O3 raises a false -Wrestrict on `m += (a ? "" : ",") + s`.
        if (!m.empty()) m += ',';
        m += std::to_string(x);
    }
    return fmt::format("dz={} zmin={} zmax={} max_lag={} months={} from={} to={}", o.dz_m, o.zmin_m, o.zmax_m,
                       o.max_lag_m, m.empty() ? "all" : m, o.from ? format_iso8601(*o.from) : "-",
                       o.to ? format_iso8601(*o.to) : "-");
}

std::int64_t store_stats_run(Catalog& catalog, const StatsRunResults& r) {
    const Site site = catalog.require_site(r.site);
    Database& db = catalog.database();
    Transaction tx(db);

    Statement run(db,
                  "INSERT INTO runs (tool_version, command, options_json, inputs_json, started_at, ended_at, "
                  "exit_code, summary_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
    run.bind(1, r.run.tool_version).bind(2, r.run.command).bind(3, r.run.options_json).bind(4, r.run.inputs_json);
    run.bind(5, static_cast<std::int64_t>(r.run.started_at)).bind(6, static_cast<std::int64_t>(r.ended_at));
    run.bind(7, r.exit_code).bind(8, r.summary_json);
    run.run();
    const std::int64_t run_id = db.last_insert_rowid();

    for (double lead : r.leads_h)
        for (const char* table : {"error_models", "covariances", "error_summaries", "temporal_models"})
            retire(db, table, site.id, r.option_key, lead);

    Statement model(db,
                    "INSERT INTO error_models (site_id, run_id, lead_h, variable, estimator, option_key, r0, z_m, "
                    "r0_ci_lo, r0_ci_hi, z_ci_lo_m, z_ci_hi_m, fit_rmse, n_pairs, from_time, to_time, n_bootstrap, "
                    "n_bootstrap_failed, current) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, 1)");
    Statement acf(db,
                  "INSERT INTO acf (model_id, lag_index, lag_m, r, n_products, r_fit) VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    for (const auto& m : r.models) {
        model.bind(1, site.id).bind(2, run_id).bind(3, m.lead_h).bind(4, m.variable).bind(5, m.estimator);
        model.bind(6, r.option_key).bind(7, m.r0).bind(8, m.z_m);
        model.bind(9, m.r0_ci_lo).bind(10, m.r0_ci_hi).bind(11, m.z_ci_lo_m).bind(12, m.z_ci_hi_m);
        model.bind(13, m.fit_rmse).bind(14, m.n_pairs).bind(15, static_cast<std::int64_t>(m.from));
        model.bind(16, static_cast<std::int64_t>(m.to)).bind(17, m.n_bootstrap).bind(18, m.n_bootstrap_failed);
        model.run();
        const std::int64_t id = db.last_insert_rowid();
        for (std::size_t i = 0; i < m.acf.size(); ++i) {
            const AcfPoint& p = m.acf[i];
            acf.bind(1, id).bind(2, static_cast<long long>(i)).bind(3, p.lag_m);
            acf.bind(4, p.r ? finite_or_null(*p.r) : std::nullopt).bind(5, p.n_products).bind(6, p.r_fit);
            acf.run();
        }
    }

    Statement summary(db,
                      "INSERT INTO error_summaries (site_id, run_id, lead_h, estimator, option_key, n_forecasts, "
                      "n_without_analysis, n_pairs_used, n_not_covering, n_level_set_differs, n_invalid, corr_uv, "
                      "corr_tp, current) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, 1)");
    Statement level(db,
                    "INSERT INTO error_profiles (summary_id, variable, k, altitude_m, n, bias, sd) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
    for (const auto& s : r.summaries) {
        summary.bind(1, site.id).bind(2, run_id).bind(3, s.lead_h).bind(4, s.estimator).bind(5, r.option_key);
        summary.bind(6, s.n_forecasts).bind(7, s.n_without_analysis).bind(8, s.n_pairs_used);
        summary.bind(9, s.n_not_covering).bind(10, s.n_level_set_differs).bind(11, s.n_invalid);
        summary.bind(12, s.corr_uv ? finite_or_null(*s.corr_uv) : std::nullopt);
        summary.bind(13, s.corr_tp ? finite_or_null(*s.corr_tp) : std::nullopt);
        summary.run();
        const std::int64_t id = db.last_insert_rowid();
        for (const auto& a : s.by_altitude)
            for (std::size_t k = 0; k < a.altitude_m.size(); ++k) {
                level.bind(1, id).bind(2, a.variable).bind(3, static_cast<long long>(k)).bind(4, a.altitude_m[k]);
                level.bind(5, a.n[k]);
                level.bind(6, a.bias[k] ? finite_or_null(*a.bias[k]) : std::nullopt);
                level.bind(7, a.sd[k] ? finite_or_null(*a.sd[k]) : std::nullopt);
                level.run();
            }
    }

    Statement cov(db,
                  "INSERT INTO covariances (site_id, run_id, lead_h, variable, option_key, zmin_m, dz_m, n, layout, "
                  "matrix, n_pairs, current) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, 1)");
    for (const auto& c : r.covariances) {
        if (c.matrix.size() != static_cast<std::size_t>(c.n) * static_cast<std::size_t>(c.n))
            throw DataError(fmt::format("covariance of {} at lead {} h: {} values for a {} x {} matrix", c.variable,
                                        c.lead_h, c.matrix.size(), c.n, c.n));
        // The lower triangle when the matrix is symmetric to the bit, else (never from bdisp stats) all of it.
        const auto lower = lower_triangle(c.matrix, c.n);
        const auto blob = encode_doubles(lower ? *lower : c.matrix);
        cov.bind(1, site.id).bind(2, run_id).bind(3, c.lead_h).bind(4, c.variable).bind(5, r.option_key);
        cov.bind(6, c.zmin_m).bind(7, c.dz_m).bind(8, c.n).bind(9, lower ? "lower" : "full");
        cov.bind_blob(10, blob).bind(11, c.n_pairs);
        cov.run();
    }

    Statement temporal(
        db,
        "INSERT INTO temporal_models (site_id, run_id, lead_h, variable, option_key, tau_h, tau_ci_lo_h, "
        "tau_ci_hi_h, fit_rmse, n_runs, from_time, to_time, n_bootstrap, n_bootstrap_failed, current) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, 1)");
    Statement point(db,
                    "INSERT INTO temporal_acf (temporal_id, lag_index, lag_h, rho, n_pairs, rho_fit) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    for (const auto& t : r.temporal_models) {
        temporal.bind(1, site.id).bind(2, run_id).bind(3, t.lead_h).bind(4, t.variable).bind(5, r.option_key);
        temporal.bind(6, t.tau_h).bind(7, t.tau_ci_lo_h).bind(8, t.tau_ci_hi_h).bind(9, t.fit_rmse);
        temporal.bind(10, t.n_runs)
            .bind(11, static_cast<std::int64_t>(t.from))
            .bind(12, static_cast<std::int64_t>(t.to));
        temporal.bind(13, t.n_bootstrap).bind(14, t.n_bootstrap_failed);
        temporal.run();
        const std::int64_t id = db.last_insert_rowid();
        for (std::size_t i = 0; i < t.points.size(); ++i) {
            const auto& p = t.points[i];
            point.bind(1, id).bind(2, static_cast<long long>(i)).bind(3, p.lag_h);
            point.bind(4, p.rho ? finite_or_null(*p.rho) : std::nullopt).bind(5, p.n_pairs).bind(6, p.rho_fit);
            point.run();
        }
    }
    tx.commit();
    return run_id;
}

std::vector<StoredTemporalModel> temporal_models(Catalog& catalog, const ErrorModelQuery& q) {
    std::optional<Site> site;
    if (!q.site.empty()) site = catalog.require_site(q.site);
    if (!has_v3(catalog)) return {};
    std::string sql =
        "SELECT m.temporal_id, s.name, m.run_id, m.lead_h, m.variable, m.option_key, m.tau_h, m.tau_ci_lo_h, "
        "m.tau_ci_hi_h, m.fit_rmse, m.n_runs, m.from_time, m.to_time, m.n_bootstrap, m.n_bootstrap_failed, m.current "
        "FROM temporal_models m JOIN sites s ON s.site_id = m.site_id WHERE 1";
    sql += query_filters(q, site, false) + " ORDER BY s.name, m.option_key, m.lead_h, m.run_id";
    Statement st(catalog.database(), sql);
    bind_query_filters(st, q, site, false);
    std::vector<StoredTemporalModel> out;
    while (st.step()) {
        StoredTemporalModel m;
        m.id = st.column_int64(0);
        m.site = st.column_text(1);
        m.run_id = st.column_int64(2);
        m.lead_h = st.column_double(3);
        m.variable = st.column_text(4);
        if (!q.variables.empty() && std::find(q.variables.begin(), q.variables.end(), m.variable) == q.variables.end())
            continue;
        m.option_key = st.column_text(5);
        m.tau_h = st.column_double(6);
        m.tau_ci_lo_h = column_optional(st, 7);
        m.tau_ci_hi_h = column_optional(st, 8);
        m.fit_rmse = st.column_double(9);
        m.n_runs = static_cast<long>(st.column_int64(10));
        m.from = st.column_int64(11);
        m.to = st.column_int64(12);
        m.n_bootstrap = static_cast<int>(st.column_int64(13));
        m.n_bootstrap_failed = static_cast<int>(st.column_int64(14));
        m.current = st.column_int64(15) != 0;
        out.push_back(std::move(m));
    }
    std::stable_sort(out.begin(), out.end(), [](const StoredTemporalModel& a, const StoredTemporalModel& b) {
        if (a.site != b.site) return a.site < b.site;
        if (a.option_key != b.option_key) return a.option_key < b.option_key;
        if (a.lead_h != b.lead_h) return a.lead_h < b.lead_h;
        if (a.variable != b.variable) return variable_rank(a.variable) < variable_rank(b.variable);
        return a.run_id < b.run_id;
    });
    Statement p(catalog.database(),
                "SELECT lag_h, rho, n_pairs, rho_fit FROM temporal_acf WHERE temporal_id = ?1 ORDER BY lag_index");
    for (auto& m : out) {
        p.bind(1, m.id);
        while (p.step())
            m.points.push_back(
                {p.column_double(0), column_optional(p, 1), static_cast<long>(p.column_int64(2)), p.column_double(3)});
        p.reset();
    }
    return out;
}

std::vector<StoredTemporalModel> current_temporal_models(Catalog& catalog, const std::string& site_name, double lead_h,
                                                         const std::optional<std::string>& option_key) {
    const Site site = catalog.require_site(site_name);
    const std::string where =
        fmt::format("in {} for site '{}' at lead {} h", catalog.database().path().string(), site_name, lead_h);
    if (!has_v3(catalog))
        throw DataError("there are no temporal models " + where + " (the catalog predates them: run bdisp stats)");
    std::optional<std::string> key = option_key;
    if (!key) key = newest_option_key(catalog, "temporal_models", site.id, lead_h, std::nullopt);
    std::vector<StoredTemporalModel> out;
    if (key) {
        ErrorModelQuery q;
        q.site = site_name;
        q.lead_h = lead_h;
        q.option_key = key;
        out = temporal_models(catalog, q);
    }
    if (out.empty())
        throw DataError(
            fmt::format("there are no current temporal models {}{}; the temporal models need "
                        "statistics of at least two leads",
                        where, option_key ? " and options '" + *option_key + "'" : ""));
    return out;
}

std::vector<StoredErrorModel> error_models(Catalog& catalog, const ErrorModelQuery& q) {
    std::optional<Site> site;
    if (!q.site.empty()) site = catalog.require_site(q.site);
    if (!has_v2(catalog)) return {};
    std::string sql =
        "SELECT m.model_id, s.name, m.run_id, m.lead_h, m.variable, m.estimator, m.option_key, m.r0, m.z_m, "
        "m.r0_ci_lo, m.r0_ci_hi, m.z_ci_lo_m, m.z_ci_hi_m, m.fit_rmse, m.n_pairs, m.from_time, m.to_time, "
        "m.n_bootstrap, m.n_bootstrap_failed, m.current, r.started_at "
        "FROM error_models m JOIN sites s ON s.site_id = m.site_id JOIN runs r ON r.run_id = m.run_id WHERE 1";
    sql += query_filters(q, site, true) + " ORDER BY s.name, m.option_key, m.lead_h, m.estimator, m.run_id";
    Statement st(catalog.database(), sql);
    bind_query_filters(st, q, site, true);
    std::vector<StoredErrorModel> out;
    while (st.step()) {
        StoredErrorModel m;
        m.id = st.column_int64(0);
        m.site = st.column_text(1);
        m.run_id = st.column_int64(2);
        m.lead_h = st.column_double(3);
        m.variable = st.column_text(4);
        if (!q.variables.empty() && std::find(q.variables.begin(), q.variables.end(), m.variable) == q.variables.end())
            continue;
        m.estimator = st.column_text(5);
        m.option_key = st.column_text(6);
        m.r0 = st.column_double(7);
        m.z_m = st.column_double(8);
        m.r0_ci_lo = column_optional(st, 9);
        m.r0_ci_hi = column_optional(st, 10);
        m.z_ci_lo_m = column_optional(st, 11);
        m.z_ci_hi_m = column_optional(st, 12);
        m.fit_rmse = st.column_double(13);
        m.n_pairs = static_cast<long>(st.column_int64(14));
        m.from = st.column_int64(15);
        m.to = st.column_int64(16);
        m.n_bootstrap = static_cast<int>(st.column_int64(17));
        m.n_bootstrap_failed = static_cast<int>(st.column_int64(18));
        m.current = st.column_int64(19) != 0;
        m.run_started_at = st.column_int64(20);
        out.push_back(std::move(m));
    }
    // levels before grid, u v t p within each (site, option set, lead, estimator), then by run.
    std::stable_sort(out.begin(), out.end(), [](const StoredErrorModel& a, const StoredErrorModel& b) {
        if (a.site != b.site) return a.site < b.site;
        if (a.option_key != b.option_key) return a.option_key < b.option_key;
        if (a.lead_h != b.lead_h) return a.lead_h < b.lead_h;
        if (a.estimator != b.estimator) return a.estimator == "levels";  // the default first
        if (a.variable != b.variable) return variable_rank(a.variable) < variable_rank(b.variable);
        return a.run_id < b.run_id;
    });
    if (q.with_acf) {
        Statement a(catalog.database(),
                    "SELECT lag_m, r, n_products, r_fit FROM acf WHERE model_id = ?1 ORDER BY lag_index");
        for (auto& m : out) {
            a.bind(1, m.id);
            while (a.step())
                m.acf.push_back({a.column_double(0), column_optional(a, 1), a.column_double(2), a.column_double(3)});
            a.reset();
        }
    }
    return out;
}

std::vector<StoredErrorModel> current_error_models(Catalog& catalog, const std::string& site_name, double lead_h,
                                                   const std::string& estimator,
                                                   const std::optional<std::string>& option_key) {
    const Site site = catalog.require_site(site_name);
    const std::string where = fmt::format("in {} for site '{}' at lead {} h with the {} estimator",
                                          catalog.database().path().string(), site_name, lead_h, estimator);
    if (!has_v2(catalog))
        throw DataError("there are no error models " + where + " (the catalog predates them: run bdisp stats)");
    std::optional<std::string> key = option_key;
    if (!key) key = newest_option_key(catalog, "error_models", site.id, lead_h, estimator);
    std::vector<StoredErrorModel> out;
    if (key) {
        ErrorModelQuery q;
        q.site = site_name;
        q.lead_h = lead_h;
        q.estimator = estimator;
        q.option_key = key;
        q.with_acf = true;
        out = error_models(catalog, q);
    }
    if (out.empty())
        throw DataError(fmt::format("there are no current error models {}{} (leads with models: {}); run bdisp stats",
                                    where, option_key ? " and options '" + *option_key + "'" : "",
                                    leads_with_models(catalog, site.id, estimator)));
    return out;
}

StoredCovariance current_covariance(Catalog& catalog, const std::string& site_name, double lead_h,
                                    const std::string& variable, const std::optional<std::string>& option_key) {
    const Site site = catalog.require_site(site_name);
    const std::string what = fmt::format("no current covariance of {} in {} for site '{}' at lead {} h{}", variable,
                                         catalog.database().path().string(), site_name, lead_h,
                                         option_key ? " and options '" + *option_key + "'" : "");
    if (!has_v2(catalog)) throw DataError("there is " + what + " (the catalog predates them: run bdisp stats)");
    std::optional<std::string> key = option_key;
    if (!key) key = newest_option_key(catalog, "covariances", site.id, lead_h, std::nullopt);
    if (key) {
        Statement st(catalog.database(),
                     "SELECT run_id, zmin_m, dz_m, n, layout, matrix, n_pairs FROM covariances WHERE site_id = ?1 AND "
                     "lead_h = ?2 AND variable = ?3 AND option_key = ?4 AND current = 1");
        st.bind(1, site.id).bind(2, lead_h).bind(3, variable).bind(4, *key);
        if (st.step()) {
            StoredCovariance c;
            c.site = site_name;
            c.run_id = st.column_int64(0);
            c.lead_h = lead_h;
            c.variable = variable;
            c.option_key = *key;
            c.zmin_m = st.column_double(1);
            c.dz_m = st.column_double(2);
            c.n = static_cast<int>(st.column_int64(3));
            c.matrix = full_matrix(decode_doubles(st.column_blob(5)), st.column_text(4), c.n);
            c.n_pairs = static_cast<long>(st.column_int64(6));
            return c;
        }
    }
    throw DataError("there is " + what +
                    " (it comes from the grid estimator: run bdisp stats with the grid estimator)");
}

std::vector<StoredLeadSummary> current_lead_summaries(Catalog& catalog, const std::string& site_name,
                                                      const std::optional<std::string>& option_key) {
    const Site site = catalog.require_site(site_name);
    if (!has_v2(catalog)) return {};
    std::string sql =
        "SELECT summary_id, lead_h, estimator, n_forecasts, n_without_analysis, n_pairs_used, n_not_covering, "
        "n_level_set_differs, n_invalid, corr_uv, corr_tp FROM error_summaries WHERE site_id = ?1 AND current = 1";
    if (option_key) sql += " AND option_key = ?2";
    sql += " ORDER BY lead_h, estimator, run_id";
    Statement st(catalog.database(), sql);
    st.bind(1, site.id);
    if (option_key) st.bind(2, *option_key);
    Statement lv(catalog.database(),
                 "SELECT variable, altitude_m, n, bias, sd FROM error_profiles WHERE summary_id = ?1 "
                 "ORDER BY variable, k");
    std::vector<StoredLeadSummary> out;
    while (st.step()) {
        StoredLeadSummary s;
        s.lead_h = st.column_double(1);
        s.estimator = st.column_text(2);
        s.n_forecasts = static_cast<long>(st.column_int64(3));
        s.n_without_analysis = static_cast<long>(st.column_int64(4));
        s.n_pairs_used = static_cast<long>(st.column_int64(5));
        s.n_not_covering = static_cast<long>(st.column_int64(6));
        s.n_level_set_differs = static_cast<long>(st.column_int64(7));
        s.n_invalid = static_cast<long>(st.column_int64(8));
        s.corr_uv = column_optional(st, 9);
        s.corr_tp = column_optional(st, 10);
        lv.bind(1, st.column_int64(0));
        while (lv.step()) {
            const std::string var = lv.column_text(0);
            if (s.by_altitude.empty() || s.by_altitude.back().variable != var)
                s.by_altitude.push_back({var, {}, {}, {}, {}});
            auto& a = s.by_altitude.back();
            a.altitude_m.push_back(lv.column_double(1));
            a.n.push_back(static_cast<long>(lv.column_int64(2)));
            a.bias.push_back(column_optional(lv, 3));
            a.sd.push_back(column_optional(lv, 4));
        }
        lv.reset();
        std::sort(s.by_altitude.begin(), s.by_altitude.end(),
                  [](const auto& a, const auto& b) { return variable_rank(a.variable) < variable_rank(b.variable); });
        out.push_back(std::move(s));
    }
    return out;
}

void for_each_forecast_pair(Catalog& catalog, const std::string& site_name, double lead_h,
                            const std::optional<UtcSeconds>& from, const std::optional<UtcSeconds>& to,
                            const std::vector<int>& months, const std::function<void(const ForecastPair&)>& fn) {
    const Site site = catalog.require_site(site_name);
    // The analysis valid at the forecast's valid time, found through profiles_by_valid_time.
    std::string sql =
        "SELECT f.base_time, f.step_h, f.ensemble_number, f.level_type, f.levels, f.valid_time, "
        "a.base_time, a.ensemble_number, a.level_type, a.levels "
        "FROM profiles f LEFT JOIN profiles a ON a.profile_id = ("
        "  SELECT x.profile_id FROM profiles x WHERE x.site_id = f.site_id AND x.kind = 'an' AND x.step_h = 0 "
        "  AND x.valid_time = f.valid_time ORDER BY x.ensemble_number LIMIT 1) "
        "WHERE f.site_id = ?1 AND f.kind = 'fc' AND f.step_h = ?2";
    if (from) sql += " AND f.valid_time >= ?3";
    if (to) sql += " AND f.valid_time <= ?4";
    sql += " ORDER BY f.base_time, f.ensemble_number";
    Statement st(catalog.database(), sql);
    st.bind(1, site.id).bind(2, lead_h);
    if (from) st.bind(3, static_cast<std::int64_t>(*from));
    if (to) st.bind(4, static_cast<std::int64_t>(*to));
    ForecastPair pair;
    while (st.step()) {
        const UtcSeconds valid = st.column_int64(5);
        if (!months.empty() && std::find(months.begin(), months.end(), month_of(valid)) == months.end()) continue;
        auto& f = pair.forecast;
        f.key.kind = ProfileKind::forecast;
        f.key.base_time = st.column_int64(0);
        f.key.step_h = st.column_double(1);
        f.key.ensemble_number = static_cast<long>(st.column_int64(2));
        f.level_type = st.column_text(3);
        f.levels = decode_levels(st.column_blob(4));
        if (st.column_is_null(6)) {
            pair.analysis.reset();
        } else {
            SiteProfile a;
            a.key.kind = ProfileKind::analysis;
            a.key.base_time = st.column_int64(6);
            a.key.step_h = 0.0;
            a.key.ensemble_number = static_cast<long>(st.column_int64(7));
            a.level_type = st.column_text(8);
            a.levels = decode_levels(st.column_blob(9));
            pair.analysis = std::move(a);
        }
        fn(pair);
    }
}

}  // namespace bdisp::db
