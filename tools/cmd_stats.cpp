// bdisp stats: per-lead forecast-error statistics of a site from the catalog's profiles, fitted
// exponential models R0 exp(-|dz|/Z) of u, v, T, p by both estimators, stored in the catalog
// (schema v2) in one transaction. Numerics: stats/ (docs/stats.md); storage: db/error_models.hpp.

#include "tools/cmd_stats.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "pipeline/ingest_run.hpp"
#include "stats/error_accumulator.hpp"
#include "stats/exponential_fit.hpp"
#include "stats/lead_statistics.hpp"
#include "stats/temporal_correlation.hpp"
#include "tools/options.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <ctime>
#include <optional>

namespace bdisp::tools {
namespace {

std::string format_ci(double lo, double hi, const char* fmt_spec) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) return "[-]";
    return fmt::format(fmt::runtime(std::string("[") + fmt_spec + ", " + fmt_spec + "]"), lo, hi);
}

std::optional<double> opt(double x) {
    if (std::isfinite(x)) return x;
    return std::nullopt;
}

class StatsCommand final : public Command {
public:
    StatsCommand()
        : Command("stats", "fit the forecast-error autocorrelation models of a site per lead time into the catalog") {
        m_app.description(
            "Pairs every forecast of each lead with the analysis valid at its base time + lead, takes the error\n"
            "fc - an of u, v, T and of pressure at fixed altitude, and fits R(dz) = R0 exp(-|dz|/Z) to its\n"
            "autocorrelation (per-altitude mean removed) by both estimators, with 95% block-bootstrap intervals.\n"
            "A new run replaces the current models of that site, option set and lead and keeps the older ones\n"
            "as history. See docs/stats.md.");
        m_app.add_option("--db", m_db, "catalog file (SQLite), written by bdisp ingest")->required();
        m_app.add_option("--site", m_site, "launch site name")->required();
        m_app.add_option("--leads-h,--leads", m_leads, "lead times, hours, comma-separated (0..10000)")
            ->capture_default_str();
        m_app.add_option("--dz-m,--dz", m_o.dz_m, "grid spacing and lag-bin width, m (1..5000)")
            ->check(number_range(1.0, 5000.0))
            ->capture_default_str();
        m_app.add_option("--zmin-m,--zmin", m_o.zmin_m, "bottom of the altitude range, m (-1000..100000)")
            ->check(number_range(-1000.0, 100000.0))
            ->capture_default_str();
        m_app.add_option("--zmax-m,--zmax", m_o.zmax_m, "top of the altitude range, m (0..100000)")
            ->check(number_range(0.0, 100000.0))
            ->capture_default_str();
        m_app
            .add_option("--max-lag-m,--max-lag", m_o.max_lag_m,
                        "largest altitude difference kept and fitted, m (>= 3 dz)")
            ->check(number_range(1.0, 100000.0))
            ->capture_default_str();
        m_app.add_option("--from", m_from,
                         "first valid time of the pairs, UTC (YYYY-MM-DD[THH:MM[:SS]][Z]), inclusive");
        m_app.add_option("--to", m_to, "last valid time of the pairs, UTC, inclusive (a bare date means its 00:00)");
        m_app.add_option("--months", m_months,
                         "months of the valid time, 1..12, comma-separated (e.g. 12,1,2); default all");
        m_app
            .add_option("--estimator", m_estimator,
                        "levels (native levels; right for pressure levels), grid (uniform dz grid; dense model "
                        "levels) or both, each stored and labelled")
            ->check(CLI::IsMember({"levels", "grid", "both"}))
            ->capture_default_str();
        m_app
            .add_option("--bootstrap", m_o.n_bootstrap,
                        "block-bootstrap replicates for the 95% intervals (0..10000; 0: none)")
            ->check(number_range(0, 10000))
            ->capture_default_str();
        m_app.add_option("--block-days", m_o.block_days, "bootstrap block length over base dates, days (0.01..3650)")
            ->check(number_range(0.01, 3650.0))
            ->capture_default_str();
        m_app
            .add_option("--coverage-tolerance-m,--coverage-tolerance", m_o.coverage_tolerance_m,
                        "a pair is used when both profiles reach within this distance of --zmin-m and --zmax-m, m "
                        "(0..5000); the default lets 1000 hPa (near 110 m, +-300 m with the weather) stand for 0 m")
            ->check(number_range(0.0, 5000.0))
            ->capture_default_str();
        m_app.add_option("--min-pairs", m_o.min_pairs, "fewest forecast-analysis pairs a fit accepts (3..1000000)")
            ->check(number_range(3L, 1000000L))
            ->capture_default_str();
        m_app.add_option("--seed", m_o.seed, "bootstrap seed (same seed, same intervals)")->capture_default_str();
        add_summary_format_option(m_app, m_format, "the run summary stored in the catalog, with run and site");
    }

protected:
    void validate() override {
        m_leads_h = parse_number_list(m_leads, "--leads-h", 0.0, max_lead_h, "a lead time in hours");
        if (m_leads_h.empty()) throw UsageError("--leads-h needs at least one lead time");
        if (!m_months.empty())
            for (long m : parse_integer_list(m_months, "--months", 1, 12, "a month number"))
                m_set.months.push_back(static_cast<int>(m));
        if (!m_from.empty()) m_set.from = parse_time_flag(m_from, "--from");
        if (!m_to.empty()) m_set.to = parse_time_flag(m_to, "--to");
        if (m_set.from && m_set.to && *m_set.from > *m_set.to)
            throw UsageError("--from " + m_from + " is after --to " + m_to);
        m_o.levels_estimator = m_estimator != "grid";
        m_o.grid_estimator = m_estimator != "levels";
        m_o.covariance = m_o.grid_estimator;
        check_stats_flags(m_o);
        m_set.dz_m = m_o.dz_m;
        m_set.zmin_m = m_o.zmin_m;
        m_set.zmax_m = m_o.zmax_m;
        m_set.max_lag_m = m_o.max_lag_m;
    }

public:
    int run() override {
        const auto now = [] { return static_cast<UtcSeconds>(std::time(nullptr)); };
        const UtcSeconds started = now();
        // Under mpirun every rank reads every pair and accumulates its share (pair i of a lead to
        // rank i mod N); rank 0 merges the accumulators, fits and alone writes (docs/cluster.md).
        pipeline::Peers* const peers = this->peers();
        const int rank = peers ? peers->rank() : 0, n_ranks = peers ? peers->size() : 1;
        std::optional<db::Catalog> opened;
        if (rank == 0) {
            opened.emplace(m_db, db::OpenMode::read_write);
            const db::Site site = opened->require_site(m_site);
            if (opened->count_profiles(site.id) == 0)
                throw DataError(
                    fmt::format("the catalog {} holds no profiles of site '{}': run bdisp ingest first", m_db, m_site));
        }
        if (n_ranks > 1) (void)peers->broadcast({});  // the others open the catalog once rank 0 has checked it
        if (rank != 0) opened.emplace(m_db, db::OpenMode::read_only);
        db::Catalog& catalog = *opened;

        std::vector<stats::Estimator> estimators;
        if (m_o.levels_estimator) estimators.push_back(stats::Estimator::levels);
        if (m_o.grid_estimator) estimators.push_back(stats::Estimator::grid);

        say("R(dz) is the autocorrelation of the error fc - an with the per-altitude mean "
            "(bias) removed; {:g}..{:g} m, dz {:g} m, lags up to {:g} m, coverage tolerance {:g} m",
            m_o.zmin_m, m_o.zmax_m, m_o.dz_m, m_o.max_lag_m, m_o.coverage_tolerance_m);

        db::StatsRunResults res;
        res.site = m_site;
        res.option_key = db::stats_option_key(m_set);
        res.leads_h = m_leads_h;
        long n_left_out = 0;
        nlohmann::json lead_summaries = nlohmann::json::array();
        const bool table = m_format == "table";
        if (table && rank == 0)  // the other ranks of an mpirun only accumulate
            fmt::print("{:>6} {:>3} {:>7} {:>12} {:>25} {:>9} {:>21} {:>6} {:>10}\n", "lead_h", "var", "estim", "r0",
                       "r0_ci", "z_m", "z_ci", "pairs", "fit_rmse");
        stats::TemporalAccumulator temporal(m_o);
        for (double lead : m_leads_h) {
            stats::ErrorAccumulator acc(m_o);
            long n_forecasts = 0, n_without = 0, n_pairs = 0;
            db::for_each_forecast_pair(
                catalog, m_site, lead, m_set.from, m_set.to, m_set.months, [&](const db::ForecastPair& p) {
                    ++n_forecasts;
                    if (!p.analysis) {
                        ++n_without;
                        return;
                    }
                    if (pipeline::owner_rank(static_cast<std::size_t>(n_pairs++), n_ranks) != rank) return;
                    if (acc.add(p.forecast, *p.analysis) == stats::PairStatus::used)
                        temporal.add(p.forecast, *p.analysis);
                });
            if (n_ranks > 1) {
                if (rank != 0) {
                    peers->send(0, acc.to_bytes());
                    continue;
                }
                for (int r = 1; r < n_ranks; ++r) acc.merge_bytes(peers->receive(r));
            }
            const std::string counts = fmt::format(
                "{} forecast(s) of step {:g} h, {} without an analysis at their valid time, {} not covering "
                "{:g}..{:g} m (tolerance {:g} m), {} with another level set, {} invalid",
                n_forecasts, lead, n_without, acc.n_not_covering(), m_o.zmin_m, m_o.zmax_m, m_o.coverage_tolerance_m,
                acc.n_level_set_differs(), acc.n_invalid());
            if (acc.n_used() > 0) say("lead {:g} h: {} pair(s) used; {}", lead, acc.n_used(), counts);
            lead_summaries.push_back({{"lead_h", lead},
                                      {"forecasts", n_forecasts},
                                      {"without_analysis", n_without},
                                      {"used", acc.n_used()},
                                      {"not_covering", acc.n_not_covering()},
                                      {"level_set_differs", acc.n_level_set_differs()},
                                      {"invalid", acc.n_invalid()}});
            if (acc.n_used() == 0) {
                say("lead {:g} h has no forecast-analysis pairs ({}); nothing stored for it", lead, counts);
                n_left_out += static_cast<long>(estimators.size() * stats::n_variables);
                continue;
            }
            const stats::LeadStatistics ls = stats::lead_statistics(acc, lead);
            for (const stats::EstimatorSummary& s : ls.summaries) {
                db::StoredLeadSummary st;
                st.lead_h = lead;
                st.estimator = to_string(s.estimator);
                st.n_forecasts = n_forecasts;
                st.n_without_analysis = n_without;
                st.n_pairs_used = ls.n_used;
                st.n_not_covering = ls.n_not_covering;
                st.n_level_set_differs = ls.n_level_set_differs;
                st.n_invalid = ls.n_invalid;
                st.corr_uv = opt(s.corr_uv);
                st.corr_tp = opt(s.corr_tp);
                for (stats::Variable v : stats::all_variables) {
                    const auto& a = s.by_altitude[index_of(v)];
                    db::StoredAltitudeStats alt;
                    alt.variable = to_string(v);
                    for (std::size_t k = 0; k < a.mean.size(); ++k) {
                        // Levels of the level set outside [zmin, zmax] have no errors: not stored.
                        if (a.n[k] == 0 || !std::isfinite(a.altitude_m[k])) continue;
                        alt.altitude_m.push_back(a.altitude_m[k]);
                        alt.n.push_back(a.n[k]);
                        alt.bias.push_back(opt(a.mean[k]));
                        alt.sd.push_back(opt(a.sd[k]));
                    }
                    st.by_altitude.push_back(std::move(alt));
                }
                res.summaries.push_back(std::move(st));
                say("lead {:g} h, {}: lag-0 correlation u-v {:.3f}, T-p {:.3f}", lead, to_string(s.estimator),
                    s.corr_uv, s.corr_tp);
            }
            for (const stats::ErrorModel& m : ls.models) {
                res.models.push_back(to_stored(m, lead));
                if (table)
                    fmt::print("{:>6g} {:>3} {:>7} {:>12.5g} {:>25} {:>9.1f} {:>21} {:>6} {:>10.3g}\n", lead,
                               to_string(m.variable), to_string(m.estimator), m.r0,
                               format_ci(m.r0_ci[0], m.r0_ci[1], "{:.5g}"), m.z_m,
                               format_ci(m.z_ci_m[0], m.z_ci_m[1], "{:.0f}"), m.n_pairs, m.fit_rmse);
                // The covariance of a variable is stored with its grid model (nothing for a left-out one).
                const Eigen::MatrixXd& c = ls.covariance[index_of(m.variable)];
                if (m.estimator != stats::Estimator::grid || c.size() == 0) continue;
                db::StoredCovariance sc;
                sc.lead_h = lead;
                sc.variable = to_string(m.variable);
                sc.zmin_m = m_o.zmin_m;
                sc.dz_m = m_o.dz_m;
                sc.n = static_cast<int>(c.rows());
                sc.n_pairs = ls.n_used;
                sc.matrix.resize(static_cast<std::size_t>(c.size()));
                for (Eigen::Index i = 0; i < c.rows(); ++i)
                    for (Eigen::Index j = 0; j < c.cols(); ++j)
                        sc.matrix[static_cast<std::size_t>(i * c.cols() + j)] = c(i, j);
                res.covariances.push_back(std::move(sc));
            }
            for (const std::string& problem : ls.problems) {
                ++n_left_out;
                say("{}; nothing stored for it", problem);
            }
        }
        if (n_ranks > 1) {
            if (rank != 0) {
                peers->send(0, temporal.to_bytes());
                return 0;
            }
            for (int r = 1; r < n_ranks; ++r) temporal.merge_bytes(peers->receive(r));
        }
        // The correlation of a run's errors between its steps (needs the pairs of every lead).
        bool temporal_header = false;
        for (double lead : m_leads_h)
            for (const stats::TemporalModel& t : temporal.fit(lead, m_o.min_pairs)) {
                if (!temporal_header) {
                    if (table)
                        fmt::print("\n{:>6} {:>3} {:>9} {:>21} {:>6} {:>9}  rho at lags (h)\n", "lead_h", "var",
                                   "tau_h", "tau_ci_h", "runs", "fit_rmse");
                    temporal_header = true;
                }
                std::string rho;
                for (std::size_t i = 0; i < t.lag_h.size(); ++i)
                    rho += fmt::format("{}{:g}:{:.3f}", i ? " " : "", t.lag_h[i], t.rho[i]);
                if (table)
                    fmt::print("{:>6g} {:>3} {:>9.1f} {:>21} {:>6} {:>9.3g}  {}\n", lead, to_string(t.variable),
                               t.tau_h, format_ci(t.tau_ci_h[0], t.tau_ci_h[1], "{:.1f}"), t.n_runs, t.fit_rmse, rho);
                db::StoredTemporalModel st;
                st.lead_h = lead;
                st.variable = to_string(t.variable);
                st.tau_h = t.tau_h;
                st.tau_ci_lo_h = opt(t.tau_ci_h[0]);
                st.tau_ci_hi_h = opt(t.tau_ci_h[1]);
                st.fit_rmse = t.fit_rmse;
                st.n_runs = t.n_runs;
                st.from = t.from;
                st.to = t.to;
                st.n_bootstrap = t.n_bootstrap;
                st.n_bootstrap_failed = t.n_bootstrap_failed;
                for (std::size_t i = 0; i < t.lag_h.size(); ++i)
                    st.points.push_back({t.lag_h[i], opt(t.rho[i]), t.n_pairs[i], std::exp(-t.lag_h[i] / t.tau_h)});
                res.temporal_models.push_back(std::move(st));
            }
        if (!temporal_header && m_leads_h.size() > 1)
            say("no lead has {} run(s) holding it and another lead: no correlation in time "
                "fitted",
                m_o.min_pairs);
        res.exit_code = n_left_out > 0 ? 1 : 0;
        res.run = {BDISP_VERSION, "stats", options_json().dump(), nlohmann::json::array({m_db}).dump(), started};
        res.ended_at = now();
        const nlohmann::json summary = {{"models_stored", res.models.size()},
                                        {"left_out", n_left_out},
                                        {"temporal_models_stored", res.temporal_models.size()},
                                        {"option_key", res.option_key},
                                        {"leads", lead_summaries}};
        res.summary_json = summary.dump();
        const std::int64_t run_id = db::store_stats_run(catalog, res);
        if (!table) {
            // The run's summary as the catalog stores it (runs.summary), with the run's number and site.
            nlohmann::json j = summary;
            j["run"] = run_id;
            j["site"] = m_site;
            fmt::print("{}\n", j.dump(2));
        }
        say("run {}: {} model(s) stored for site '{}' (options: {}){}", run_id, res.models.size(), m_site,
            res.option_key,
            n_left_out > 0 ? fmt::format("; {} lead/variable/estimator fit(s) left out", n_left_out) : "");
        return res.exit_code;
    }

private:
    db::StoredErrorModel to_stored(const stats::ErrorModel& m, double lead) const {
        db::StoredErrorModel s;
        s.lead_h = lead;
        s.variable = to_string(m.variable);
        s.estimator = to_string(m.estimator);
        s.r0 = m.r0;
        s.z_m = m.z_m;
        s.r0_ci_lo = opt(m.r0_ci[0]);
        s.r0_ci_hi = opt(m.r0_ci[1]);
        s.z_ci_lo_m = opt(m.z_ci_m[0]);
        s.z_ci_hi_m = opt(m.z_ci_m[1]);
        s.fit_rmse = m.fit_rmse;
        s.n_pairs = m.n_pairs;
        s.from = m.from;
        s.to = m.to;
        s.n_bootstrap = m.n_bootstrap;
        s.n_bootstrap_failed = m.n_bootstrap_failed;
        const auto& e = m.empirical;
        for (std::size_t i = 0; i < e.lag_m.size(); ++i) {
            db::AcfPoint p;
            // An empty bin has no mean lag: its nominal lag l dz.
            p.lag_m = std::isfinite(e.lag_m[i]) ? e.lag_m[i] : static_cast<double>(i) * m_o.dz_m;
            p.r = e.n_products[i] > 0 ? opt(e.r[i]) : std::nullopt;
            p.n_products = e.n_products[i];
            p.r_fit = stats::exponential_acf(p.lag_m, m.r0, m.z_m);
            s.acf.push_back(p);
        }
        return s;
    }

    nlohmann::json options_json() const {
        return {{"db", m_db},
                {"site", m_site},
                {"leads_h", m_leads_h},
                {"dz_m", m_o.dz_m},
                {"zmin_m", m_o.zmin_m},
                {"zmax_m", m_o.zmax_m},
                {"max_lag_m", m_o.max_lag_m},
                {"from", m_from},
                {"to", m_to},
                {"months", m_set.months},
                {"estimator", m_estimator},
                {"n_bootstrap", m_o.n_bootstrap},
                {"block_days", m_o.block_days},
                {"coverage_tolerance_m", m_o.coverage_tolerance_m},
                {"min_pairs", m_o.min_pairs},
                {"seed", m_o.seed},
                {"ranks", peers() ? peers()->size() : 1}};
    }

    std::string m_db, m_site;
    std::string m_leads = "6,18,30,42,54,66";
    std::string m_from, m_to, m_months;
    std::string m_estimator = "both";
    std::string m_format = "table";
    stats::StatsOptions m_o = [] {
        stats::StatsOptions o;
        o.coverage_tolerance_m = 500.0;
        return o;
    }();
    std::vector<double> m_leads_h;
    db::StatsOptionSet m_set;
};

}  // namespace

std::unique_ptr<Command> make_stats_command() { return std::make_unique<StatsCommand>(); }

}  // namespace bdisp::tools
