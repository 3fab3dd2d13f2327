// bdisp stats: per-lead forecast-error statistics of a site from the catalog's profiles, fitted
// exponential models R0 exp(-|dz|/Z) of u, v, T, p by both estimators, stored in the catalog
// (schema v2) in one transaction. Numerics: stats/ (docs/stats.md); storage: db/error_models.hpp.

#include "tools/cmd_stats.hpp"

#include "core/error.hpp"
#include "core/ordered_queue.hpp"
#include "core/wire.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "pipeline/ingest_run.hpp"
#include "stats/error_accumulator.hpp"
#include "stats/exponential_fit.hpp"
#include "stats/lead_statistics.hpp"
#include "stats/temporal_correlation.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include <fmt/core.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

namespace bdisp::tools {
namespace {

// Z of a fitted model, and of its bootstrap replicates, for the temporal statistic's geometry:
// the levels estimator's where both were fitted (what the interpolated errors at the levels show).
void keep_altitude_scale(stats::AltitudeScales& scales, double lead_h, const stats::ErrorModel& m) {
    constexpr double none = std::numeric_limits<double>::quiet_NaN();
    auto [it, fresh] = scales.try_emplace(lead_h);
    stats::AltitudeScale& a = it->second;
    if (fresh) a.z_m.fill(none);
    const std::size_t v = index_of(m.variable);
    if (!std::isnan(a.z_m[v]) && m.estimator != stats::Estimator::levels) return;
    a.z_m[v] = m.z_m;
    if (a.replicates_m.size() < m.z_replicates_m.size()) {
        stats::VariableValues unknown;
        unknown.fill(none);
        a.replicates_m.resize(m.z_replicates_m.size(), unknown);
    }
    for (std::size_t r = 0; r < a.replicates_m.size(); ++r)
        a.replicates_m[r][v] = r < m.z_replicates_m.size() ? m.z_replicates_m[r] : none;
}

std::string format_ci(double lo, double hi, const char* fmt_spec) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) return "[-]";
    return fmt::format(fmt::runtime(std::string("[") + fmt_spec + ", " + fmt_spec + "]"), lo, hi);
}

std::optional<double> opt(double x) {
    if (std::isfinite(x)) return x;
    return std::nullopt;
}

// f(i) for i in [0, n) on up to n_threads threads (each claims the next i), in a vector by i;
// rethrows the first exception of the lowest i.
template <class F>
auto for_each_lead_on_threads(std::size_t n, int n_threads, const F& f) {
    using Result = decltype(f(std::size_t{0}));
    std::vector<Result> out(n);
    std::vector<std::exception_ptr> errors(n);
    std::atomic<std::size_t> next{0};
    auto work = [&] {
        for (std::size_t i; (i = next++) < n;) {
            try {
                out[i] = f(i);
            } catch (...) {
                errors[i] = std::current_exception();
            }
        }
    };
    {
        std::vector<std::jthread> threads;
        const std::size_t n_extra = std::min<std::size_t>(static_cast<std::size_t>(std::max(n_threads, 1)), n);
        for (std::size_t t = 1; t < n_extra; ++t) threads.emplace_back(work);
        work();
    }
    for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
    return out;
}

// One lead's accumulation: its counts, its accumulator until the lead's statistics are made from
// it, and its errors for the correlation in time.
struct LeadWork {
    long n_forecasts = 0, n_without = 0;
    long n_used = 0, n_not_covering = 0, n_level_set_differs = 0, n_invalid = 0;
    long n_pairs = 0;  ///< forecasts with an analysis, before the share of an mpirun
    /// The top of each pair (the lower of its two profiles' highest levels) that stops below zmax
    /// by more than the coverage tolerance: the data's top, for the --zmax-m hint.
    std::vector<double> tops_below_m;
    std::optional<stats::ErrorAccumulator> acc;
    std::optional<stats::LeadStatistics> stats;
    std::optional<stats::TemporalAccumulator> temporal;

    void take_counts() {
        n_used = acc->n_used();
        n_not_covering = acc->n_not_covering();
        n_level_set_differs = acc->n_level_set_differs();
        n_invalid = acc->n_invalid();
    }
    // The counts and the accumulator, for rank 0 of an mpirun (the errors in time go separately).
    std::string to_bytes() const {
        wire::Writer o;
        o.raw(n_forecasts);
        o.raw(n_without);
        o.raw(n_pairs);
        o.raw(static_cast<long>(tops_below_m.size()));
        for (double t : tops_below_m) o.raw(t);
        o.str(acc->to_bytes());
        return o.take();
    }
    static LeadWork from_bytes(const stats::StatsOptions& options, const std::string& bytes) {
        wire::Reader in(bytes);
        LeadWork w;
        w.n_forecasts = in.raw<long>();
        w.n_without = in.raw<long>();
        w.n_pairs = in.raw<long>();
        const long n_tops = in.raw<long>();
        for (long i = 0; i < n_tops; ++i) w.tops_below_m.push_back(in.raw<double>());
        w.acc.emplace(stats::ErrorAccumulator::from_bytes(options, in.str()));
        return w;
    }
};

// Reads and accumulates the pairs of one lead (pair i to this share when i mod n_shares ==
// share), then, with `fit`, makes the lead's statistics and drops the accumulator.
// `on_forecast` (progress only) is called after each forecast read, from the thread that reads it.
LeadWork accumulate_lead(db::Catalog& catalog, const std::string& site, double lead, const stats::StatsOptions& o,
                         const db::StatsOptionSet& set, int share, int n_shares, bool fit,
                         const std::function<void()>& on_forecast) {
    LeadWork w;
    w.acc.emplace(o);
    w.temporal.emplace(o);
    db::for_each_forecast_pair(catalog, site, lead, set.from, set.to, set.months, [&](const db::ForecastPair& p) {
        ++w.n_forecasts;
        if (on_forecast) on_forecast();
        if (!p.analysis) {
            ++w.n_without;
            return;
        }
        if (!p.forecast.levels.empty() && !p.analysis->levels.empty()) {
            const double top_m = std::min(p.forecast.levels.back().altitude_m, p.analysis->levels.back().altitude_m);
            if (top_m < o.zmax_m - o.coverage_tolerance_m) w.tops_below_m.push_back(top_m);
        }
        if (pipeline::owner_rank(static_cast<std::size_t>(w.n_pairs++), n_shares) != share) return;
        if (w.acc->add(p.forecast, *p.analysis) == stats::PairStatus::used) w.temporal->add(p.forecast, *p.analysis);
    });
    w.take_counts();
    if (fit && w.n_used > 0) {
        w.stats = stats::lead_statistics(*w.acc, lead);
        w.acc.reset();
    }
    return w;
}

// The leads `mine` (indexes into `leads`, increasing) accumulated on worker threads, each with its
// own read-only connection to the catalog, at most one lead per thread ahead of the consumer,
// which takes them in order. With one thread (or one lead) take() does the work itself on the
// caller's connection.
class LeadQueue {
public:
    LeadQueue(std::string db_path, db::Catalog& catalog, std::string site, std::vector<double> leads,
              std::vector<std::size_t> mine, const stats::StatsOptions& options, const db::StatsOptionSet& set,
              int n_threads, int share, int n_shares, bool fit, std::function<void()> on_forecast)
        : m_db_path(std::move(db_path)),
          m_catalog(catalog),
          m_site(std::move(site)),
          m_leads(std::move(leads)),
          m_mine(std::move(mine)),
          m_options(options),
          m_set(set),
          m_share(share),
          m_n_shares(n_shares),
          m_fit(fit),
          m_on_forecast(std::move(on_forecast)) {
        const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(std::max(n_threads, 1)), m_mine.size());
        // Each worker thread reads from its own read-only connection, opened on its first lead.
        if (n > 1)
            m_queue.emplace(m_mine.size(), n, n, [this] {
                auto catalog = std::make_shared<std::optional<db::Catalog>>();
                return [this, catalog](std::size_t k) {
                    if (!*catalog) catalog->emplace(m_db_path, db::OpenMode::read_only);
                    return accumulate_lead(**catalog, m_site, m_leads[m_mine[k]], m_options, m_set, m_share, m_n_shares,
                                           m_fit, m_on_forecast);
                };
            });
    }

    // The work of lead `index` (the next of `mine`), when done; rethrows what it threw.
    LeadWork take(std::size_t index) {
        const std::size_t k = m_next_to_take++;
        if (k >= m_mine.size() || m_mine[k] != index) throw DataError("the leads were taken out of order");
        if (!m_queue)
            return accumulate_lead(m_catalog, m_site, m_leads[index], m_options, m_set, m_share, m_n_shares, m_fit,
                                   m_on_forecast);
        return m_queue->take();
    }

private:
    const std::string m_db_path;
    db::Catalog& m_catalog;
    const std::string m_site;
    const std::vector<double> m_leads;
    const std::vector<std::size_t> m_mine;
    const stats::StatsOptions m_options;
    const db::StatsOptionSet m_set;
    const int m_share, m_n_shares;
    const bool m_fit;
    const std::function<void()> m_on_forecast;
    std::size_t m_next_to_take = 0;
    std::optional<OrderedQueue<LeadWork>> m_queue;  // last: its workers stop before the members they use
};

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
        m_app
            .add_option("--threads", m_threads,
                        "worker threads, each accumulating and fitting one lead at a time (1..64; default: the "
                        "machine's cores); the results do not depend on it")
            ->check(number_range(1, 64));
        add_summary_format_option(m_app, m_format, "the run summary stored in the catalog, with run and site");
        m_progress.add_options(m_app);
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
        std::vector<std::string> left_out;  // what was not stored, for the closing line
        nlohmann::json lead_summaries = nlohmann::json::array();
        const bool table = m_format == "table";
        if (table && rank == 0)  // the other ranks of an mpirun only accumulate
            fmt::print("{:>6} {:>3} {:>7} {:>12} {:>25} {:>9} {:>21} {:>6} {:>10}\n", "lead_h", "var", "estim", "r0",
                       "r0_ci", "z_m", "z_ci", "pairs", "fit_rmse");
        // Leads are independent: each is accumulated (and, in one process, summarised and fitted)
        // on a worker thread from its own read-only connection, then reported here in lead order,
        // so the output and the catalog do not depend on --threads (docs/stats.md, "Threads").
        // Under mpirun with at least as many leads as ranks, lead i belongs to rank i mod N whole;
        // with fewer leads, every rank reads every lead and accumulates its share of the pairs.
        const std::size_t n_leads = m_leads_h.size();
        const bool by_leads = n_ranks > 1 && n_leads >= static_cast<std::size_t>(n_ranks);
        const bool by_pairs = n_ranks > 1 && !by_leads;
        auto lead_owner = [&](std::size_t i) { return by_leads ? pipeline::owner_rank(i, n_ranks) : rank; };
        std::vector<std::size_t> mine;
        for (std::size_t i = 0; i < n_leads; ++i)
            if (lead_owner(i) == rank) mine.push_back(i);
        const bool fit_here = n_ranks == 1;  // else rank 0 fits after merging
        // Progress: forecasts read by every thread and leads reported (tools/progress.hpp); say()
        // erases the line before each note.
        ProgressLine line("stats", rank == 0 && m_progress.enabled());
        std::atomic<long> n_read{0};
        std::atomic<std::size_t> n_reported{0};
        const auto show = [&](bool last) {
            line.update(
                fmt::format("{} forecast(s) read; {} of {} lead(s) done", n_read.load(), n_reported.load(), n_leads),
                last);
        };
        std::function<void()> on_forecast;
        if (line.enabled())
            on_forecast = [&] {
                ++n_read;
                show(false);
            };
        LeadQueue queue(m_db, catalog, m_site, m_leads_h, mine, m_o, m_set, m_threads, by_pairs ? rank : 0,
                        by_pairs ? n_ranks : 1, fit_here, on_forecast);
        stats::TemporalAccumulator temporal(m_o);
        // Z of every lead's models, for the temporal statistic's geometry (the levels estimator's
        // where it was fitted: it is what the interpolated errors at the levels show).
        stats::AltitudeScales altitude_scales;
        for (std::size_t i = 0; i < n_leads; ++i) {
            const double lead = m_leads_h[i];
            const int owner = lead_owner(i);
            LeadWork w;
            if (owner == rank) {
                w = queue.take(i);
                temporal.merge(std::move(*w.temporal));
            }
            if (n_ranks > 1) {
                if (rank != 0) {
                    if (owner == rank) peers->send(0, w.to_bytes());
                    continue;
                }
                if (by_pairs) {
                    for (int r = 1; r < n_ranks; ++r) w.acc->merge(*LeadWork::from_bytes(m_o, peers->receive(r)).acc);
                } else if (owner != 0) {
                    w = LeadWork::from_bytes(m_o, peers->receive(owner));
                }
            }
            if (w.acc) w.take_counts();
            if (!w.stats && w.n_used > 0) w.stats = stats::lead_statistics(*w.acc, lead);
            w.acc.reset();
            const long n_forecasts = w.n_forecasts, n_without = w.n_without;
            const std::string counts = fmt::format(
                "{} forecast(s) of step {:g} h, {} without an analysis at their valid time, {} not covering "
                "{:g}..{:g} m (tolerance {:g} m), {} with another level set, {} invalid",
                n_forecasts, lead, n_without, w.n_not_covering, m_o.zmin_m, m_o.zmax_m, m_o.coverage_tolerance_m,
                w.n_level_set_differs, w.n_invalid);
            if (w.n_used > 0) say("lead {:g} h: {} pair(s) used; {}", lead, w.n_used, counts);
            if (!w.tops_below_m.empty()) say(top_hint(lead, w.n_pairs, w.tops_below_m));
            ++n_reported;
            show(i + 1 == n_leads);
            lead_summaries.push_back({{"lead_h", lead},
                                      {"forecasts", n_forecasts},
                                      {"without_analysis", n_without},
                                      {"used", w.n_used},
                                      {"not_covering", w.n_not_covering},
                                      {"level_set_differs", w.n_level_set_differs},
                                      {"invalid", w.n_invalid}});
            if (w.n_used == 0) {
                say("lead {:g} h has no forecast-analysis pairs ({}); nothing stored for it", lead, counts);
                n_left_out += static_cast<long>(estimators.size() * stats::n_variables);
                left_out.push_back(fmt::format("lead {:g} h (every variable: no pairs)", lead));
                continue;
            }
            const stats::LeadStatistics& ls = *w.stats;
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
                keep_altitude_scale(altitude_scales, lead, m);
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
                left_out.push_back(problem.substr(0, problem.find(':')));
            }
        }
        if (n_ranks > 1) {
            if (rank != 0) {
                peers->send(0, temporal.to_bytes());
                return 0;
            }
            for (int r = 1; r < n_ranks; ++r) temporal.merge_bytes(peers->receive(r));
        }
        // The correlation of a run's errors between its steps (needs the pairs of every lead), each
        // lead's fit on the worker threads (fit is const), reported in lead order.
        const std::vector<std::vector<stats::TemporalModel>> temporal_fits = for_each_lead_on_threads(
            n_leads, m_threads,
            [&](std::size_t i) { return temporal.fit(m_leads_h[i], m_o.min_pairs, altitude_scales); });
        bool temporal_header = false;
        for (std::size_t i = 0; i < n_leads; ++i)
            for (const stats::TemporalModel& t : temporal_fits[i]) {
                const double lead = m_leads_h[i];
                if (!temporal_header) {
                    if (table)
                        fmt::print(
                            "\n{:>6} {:>3} {:>9} {:>21} {:>6} {:>9}  rho at lags (h), corrected for the geometry\n",
                            "lead_h", "var", "tau_h", "tau_ci_h", "runs", "fit_rmse");
                    temporal_header = true;
                }
                std::string rho, geometry;
                for (std::size_t i = 0; i < t.lag_h.size(); ++i) {
                    rho += fmt::format("{}{:g}:{:.3f}", i ? " " : "", t.lag_h[i], t.rho[i]);
                    geometry += fmt::format("{}{:.3f}", i ? " " : "", t.geometry[i]);
                }
                rho += "  (geometry " + geometry + ")";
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
        line.finish();
        // What could be fitted is stored and is a success; only a run that stores nothing fails.
        res.exit_code = res.models.empty() ? 1 : 0;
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
            n_left_out > 0
                ? fmt::format("; {} lead/variable/estimator fit(s) left out: {}", n_left_out, fmt::join(left_out, "; "))
                : "");
        return res.exit_code;
    }

private:
    /// The sentence for pairs whose profiles stop below --zmax-m: the data's top (the lowest, median
    /// and highest of those pairs' tops) and the --zmax-m that every pair covers (docs/stats.md).
    std::string top_hint(double lead, long n_pairs, std::vector<double> tops_m) const {
        std::sort(tops_m.begin(), tops_m.end());
        // A multiple of dz within the coverage tolerance above the lowest top.
        const double suggested_m = std::floor((tops_m.front() + m_o.coverage_tolerance_m) / m_o.dz_m) * m_o.dz_m;
        return fmt::format(
            "lead {:g} h: {} of the {} pair(s) stop below --zmax-m {:g} m (their top, the lower of the forecast's "
            "and the analysis's highest level: lowest {:.0f} m, median {:.0f} m, highest {:.0f} m; coverage "
            "tolerance {:g} m); the data's top is there: --zmax-m {:g} uses them all",
            lead, tops_m.size(), n_pairs, m_o.zmax_m, tops_m.front(), tops_m[tops_m.size() / 2], tops_m.back(),
            m_o.coverage_tolerance_m, suggested_m);
    }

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
                {"ranks", peers() ? peers()->size() : 1},
                {"threads", m_threads}};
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
    ProgressFlags m_progress;
    int m_threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1U, 64U));
};

}  // namespace

std::unique_ptr<Command> make_stats_command() { return std::make_unique<StatsCommand>(); }

}  // namespace bdisp::tools
