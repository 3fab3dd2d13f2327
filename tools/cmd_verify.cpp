// bdisp verify: hindcast verification of the dispersion ellipses (docs/verification.md).
// For every test date and launch hour, the balloon flown through the forecast issued --lead hours
// before launch and through the analyses valid during the flight; their difference against the
// covariance the statistics predict, the statistics fitted without the test dates (week-block
// folds or explicit train/test ranges). The numerics are model/hindcast and model/verification.

#include "tools/cmd_verify.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "model/balloon.hpp"
#include "model/hindcast.hpp"
#include "model/verification.hpp"
#include "report/gnuplot.hpp"
#include "stats/error_accumulator.hpp"
#include "stats/exponential_fit.hpp"
#include "tools/options.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>

namespace bdisp::tools {
namespace {

namespace fs = std::filesystem;

// Weeks start on Monday 00 UTC (1970-01-05 was a Monday).
constexpr UtcSeconds first_monday = 4 * seconds_per_day;
std::int64_t week_of(UtcSeconds t) {
    const UtcSeconds d = t - first_monday;
    return d >= 0 ? d / (7 * seconds_per_day) : -((-d + 7 * seconds_per_day - 1) / (7 * seconds_per_day));
}
UtcSeconds day_of(UtcSeconds t) {
    return t >= 0 ? t - t % seconds_per_day : t - (seconds_per_day + t % seconds_per_day) % seconds_per_day;
}

const char* const kinds[] = {"covariance", "paper", "wind_only"};

struct CaseRow {
    UtcSeconds launch = 0, base = 0;
    int fold = 0;
    model::HindcastAltitude a;
    std::array<double, 3> d2{};
};

class VerifyCommand final : public Command {
public:
    VerifyCommand()
        : Command("verify",
                  "hindcasts: forecast-flown against analysis-flown balloons, coverage and PIT of the ellipses") {
        m_app.description(
            "For every test date and launch hour: the balloon flown through the site profiles of the forecast run\n"
            "issued --lead-h hours before launch (interpolated in time between its steps) and through the analyses\n"
            "valid during the flight (interpolated in time), with the same gas; D(h) = truth - forecast position.\n"
            "The covariance S(h) comes from statistics fitted without the test dates (--folds K: blocks of whole\n"
            "weeks; or --train-from/--train-to/--test-from/--test-to) by --method (LinCov along the forecast\n"
            "flight, or Eq. 10); the gas-mass term is left out (both flights carry the same gas). Per altitude: "
            "coverage at\n"
            "--probabilities with exact binomial intervals, the PIT histogram of 1 - exp(-d2/2) with a chi2 test,\n"
            "mean d2/2 (1 when calibrated); the same for the paper's and the wind-only ellipses.\n"
            "Writes DIR/verify.csv, verify.json, reliability.png, pit.png; a table on stdout. docs/verification.md.");
        m_app.add_option("--db", m_db, "catalog file (SQLite) with the site's forecast and analysis profiles")
            ->required();
        m_app.add_option("--site", m_site, "launch site name")->required();
        m_app.add_option("--lead-h,--lead", m_lead_h, "lead time of the forecast at launch, hours (0..10000)")
            ->required()
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--balloon", m_balloon, "balloon description (JSON), flown in both atmospheres")->required();
        m_app.add_option("--launch-hours", m_launch_hours, "launch hours of every test date, UTC, comma-separated")
            ->capture_default_str();
        m_app.add_option("--from", m_from, "first test date (YYYY-MM-DD, UTC); default the first analysis");
        m_app.add_option("--to", m_to, "last test date, inclusive; default the last analysis");
        m_app.add_option("--folds", m_folds, "cross-validation folds of whole weeks (2..100)")
            ->check(number_range(2, 100))
            ->capture_default_str();
        m_app.add_option("--train-from", m_train_from, "first valid time of the training pairs (instead of --folds)");
        m_app.add_option("--train-to", m_train_to, "last valid time of the training pairs, inclusive");
        m_app.add_option("--test-from", m_test_from, "first test date (with --train-from/--train-to)");
        m_app.add_option("--test-to", m_test_to, "last test date, inclusive");
        m_app.add_option("--altitudes-m,--altitudes", m_altitudes,
                         "altitudes of the verification, m, comma-separated; default "
                         "every 5 km up to --zmax-m");
        m_app.add_option("--probabilities", m_probabilities, "nominal probabilities of the coverage, in (0, 1)")
            ->capture_default_str();
        m_app.add_option("--pit-bins", m_pit_bins, "bins of the PIT histogram (2..100)")
            ->check(number_range(2, 100))
            ->capture_default_str();
        m_app
            .add_option("--flight-window-h", m_window_h,
                        "a case needs forecast steps and analyses from the launch to this many hours after it "
                        "(0.5..48)")
            ->check(number_range(0.5, 48.0))
            ->capture_default_str();
        m_app.add_option("--zmax-m", m_stats.zmax_m, "top of the statistics' altitude range, m (1000..100000)")
            ->check(number_range(1000.0, 100000.0))
            ->capture_default_str();
        m_app
            .add_option("--coverage-tolerance-m", m_stats.coverage_tolerance_m,
                        "a training pair is used when both profiles reach within this of 0 m and --zmax-m, m")
            ->check(number_range(0.0, 5000.0))
            ->capture_default_str();
        m_app
            .add_option("--method", m_method,
                        "the predicted covariance: lincov (the simulator's linear response along the forecast "
                        "flight) or eq10 (the paper's Eq. 10, with --sensitivity)")
            ->check(CLI::IsMember({"lincov", "eq10"}))
            ->capture_default_str();
        m_app
            .add_option("--sensitivity", m_sensitivity,
                        "with --method eq10: dVz/dp, dVz/dT numeric (simulator differences) or analytic "
                        "(the paper's Eqs. 12-18)")
            ->check(CLI::IsMember({"numeric", "analytic"}))
            ->capture_default_str();
        m_app.add_option("--min-pairs", m_stats.min_pairs, "fewest training pairs a fold's fit accepts (3..1000000)")
            ->check(number_range(3L, 1000000L))
            ->capture_default_str();
        m_app
            .add_option("--r0-scale", m_r0_scale,
                        "multiply every fitted R0 by this (0.01..100): a wrong catalog, to show the test can fail")
            ->check(number_range(0.01, 100.0))
            ->capture_default_str();
        m_app.add_option("--z-scale", m_z_scale, "multiply every fitted Z by this (0.01..100), likewise")
            ->check(number_range(0.01, 100.0))
            ->capture_default_str();
        m_app.add_option("--out", m_out, "output directory (created)")->required();
        m_app.add_flag("--no-plots", m_no_plots, "skip reliability.png and pit.png");
        m_app.add_flag("--force", m_force, "overwrite existing outputs in --out");
    }

protected:
    void validate() override {
        if (m_method == "lincov" && m_app.count("--sensitivity") > 0)
            throw UsageError("--sensitivity chooses the sensitivities of --method eq10; LinCov needs none");
        for (long h : parse_integer_list(m_launch_hours, "--launch-hours", 0, 23, "an hour of the day"))
            m_launch_hours_h.push_back(h);
        m_probs = parse_number_list(m_probabilities, "--probabilities", 1e-9, 1.0 - 1e-9, "a probability in (0, 1)");
        if (!m_altitudes.empty())
            m_altitudes_m = parse_number_list(m_altitudes, "--altitudes-m", 1.0, 100000.0, "an altitude in m");
        else
            for (double z = 5000.0; z <= m_stats.zmax_m + 1e-6; z += 5000.0) m_altitudes_m.push_back(z);
        std::sort(m_altitudes_m.begin(), m_altitudes_m.end());
        const bool ranges = !m_train_from.empty() || !m_train_to.empty() || !m_test_from.empty() || !m_test_to.empty();
        if (ranges && (m_train_from.empty() || m_train_to.empty() || m_test_from.empty() || m_test_to.empty()))
            throw UsageError("--train-from, --train-to, --test-from and --test-to go together");
        if (ranges && m_app.count("--folds") > 0)
            throw UsageError("--folds and the --train/--test ranges exclude each other");
        if (ranges && (!m_from.empty() || !m_to.empty()))
            throw UsageError("--from/--to and --test-from/--test-to exclude each other");
        auto date = [](const std::string& s, const char* flag) { return parse_time_flag(s, flag); };
        m_ranges = ranges;
        if (ranges) {
            m_train = {date(m_train_from, "--train-from"), date(m_train_to, "--train-to")};
            m_test_from_t = date(m_test_from, "--test-from");
            m_test_to_t = date(m_test_to, "--test-to");
            if (m_train.first > m_train.second) throw UsageError("--train-from is after --train-to");
            if (*m_test_from_t > *m_test_to_t) throw UsageError("--test-from is after --test-to");
            // The training range must not touch a test day.
            if (m_train.first <= *m_test_to_t + seconds_per_day - 1 && m_train.second >= *m_test_from_t)
                throw UsageError("the --train-from/--train-to range overlaps the test dates --test-from/--test-to");
        } else {
            if (!m_from.empty()) m_test_from_t = date(m_from, "--from");
            if (!m_to.empty()) m_test_to_t = date(m_to, "--to");
            if (m_test_from_t && m_test_to_t && *m_test_from_t > *m_test_to_t) throw UsageError("--from is after --to");
        }
        m_stats.levels_estimator = true;
        m_stats.grid_estimator = false;
        m_stats.covariance = false;
        m_stats.n_bootstrap = 0;
        check_stats_flags(m_stats);
    }

public:
    int run() override {
        const fs::path out(m_out);
        for (const char* f : {"verify.csv", "verify.json", "reliability.png", "pit.png"})
            if (!m_force && fs::exists(out / f))
                throw DataError(fmt::format("{} exists; use --force to overwrite", (out / f).string()));
        const model::Balloon balloon = model::load_balloon(m_balloon);
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        catalog.require_site(m_site);

        // Every analysis and forecast of the site, indexed by time.
        std::map<UtcSeconds, SiteProfile> analyses;
        std::map<UtcSeconds, std::map<double, SiteProfile>> runs;
        db::ProfileQuery all;
        all.site = m_site;
        catalog.for_each_profile(all, [&](const SiteProfile& p) {
            if (p.key.ensemble_number != 0) return;
            if (p.key.kind == ProfileKind::analysis)
                analyses.emplace(p.key.valid_time(), p);
            else
                runs[p.key.base_time].emplace(p.key.step_h, p);
        });
        if (analyses.empty() || runs.empty())
            throw DataError(fmt::format("the catalog {} has no {} of site '{}': run bdisp ingest first", m_db,
                                        analyses.empty() ? "analyses" : "forecasts", m_site));

        // Test dates and their folds.
        const UtcSeconds first_day = m_test_from_t ? day_of(*m_test_from_t) : day_of(analyses.begin()->first);
        const UtcSeconds last_day = m_test_to_t ? day_of(*m_test_to_t) : day_of(analyses.rbegin()->first);
        std::vector<UtcSeconds> days;
        for (UtcSeconds d = first_day; d <= last_day; d += seconds_per_day) days.push_back(d);
        if (days.empty()) throw DataError("no test dates between --from and --to");
        std::map<std::int64_t, int> fold_of_week;
        const int n_folds = m_ranges ? 1 : m_folds;
        {
            std::vector<std::int64_t> weeks;
            for (UtcSeconds d : days)
                if (weeks.empty() || weeks.back() != week_of(d)) weeks.push_back(week_of(d));
            if (!m_ranges && static_cast<int>(weeks.size()) < n_folds)
                throw DataError(
                    fmt::format("the test dates span {} week(s), fewer than --folds {}", weeks.size(), n_folds));
            // Contiguous blocks of whole weeks: fold k holds weeks [k W / K, (k + 1) W / K).
            for (std::size_t i = 0; i < weeks.size(); ++i)
                fold_of_week[weeks[i]] = m_ranges ? 0 : static_cast<int>(i * n_folds / weeks.size());
        }

        // Training: one accumulator per fold, each pair in every fold but the one of its week.
        std::vector<std::unique_ptr<stats::ErrorAccumulator>> acc;
        acc.reserve(static_cast<std::size_t>(n_folds));
        for (int k = 0; k < n_folds; ++k) acc.push_back(std::make_unique<stats::ErrorAccumulator>(m_stats));
        db::for_each_forecast_pair(catalog, m_site, m_lead_h, std::nullopt, std::nullopt, {},
                                   [&](const db::ForecastPair& p) {
                                       if (!p.analysis || p.forecast.key.ensemble_number != 0) return;
                                       const UtcSeconds valid = p.forecast.key.valid_time();
                                       if (m_ranges) {
                                           if (valid >= m_train.first && valid <= m_train.second)
                                               acc[0]->add(p.forecast, *p.analysis);
                                           return;
                                       }
                                       const auto it = fold_of_week.find(week_of(valid));
                                       for (int k = 0; k < n_folds; ++k)
                                           if (it == fold_of_week.end() || it->second != k)
                                               acc[static_cast<std::size_t>(k)]->add(p.forecast, *p.analysis);
                                   });
        std::vector<model::PropagationModels> models(static_cast<std::size_t>(n_folds));
        nlohmann::ordered_json fold_json = nlohmann::ordered_json::array();
        for (int k = 0; k < n_folds; ++k) {
            auto& m = models[static_cast<std::size_t>(k)];
            nlohmann::ordered_json fj;
            fj["fold"] = k;
            fj["training_pairs"] = acc[static_cast<std::size_t>(k)]->n_used();
            for (stats::Variable v : stats::all_variables) {
                stats::ErrorModel e;
                try {
                    e = stats::fit_error_model(*acc[static_cast<std::size_t>(k)], v, stats::Estimator::levels);
                } catch (const stats::FitError& err) {
                    throw DataError(
                        fmt::format("fold {}: the {} model of lead {:g} h cannot be fitted from the training "
                                    "pairs: {}",
                                    k, to_string(v), m_lead_h, err.what()));
                }
                const model::ExponentialModel em{e.r0 * m_r0_scale, e.z_m * m_z_scale};
                (v == stats::Variable::u   ? m.u
                 : v == stats::Variable::v ? m.v
                 : v == stats::Variable::t ? m.t
                                           : m.p) = em;
                fj[to_string(v)] = {{"r0", em.r0}, {"z_m", em.z_m}};
            }
            fold_json.push_back(fj);
        }
        long min_pairs = acc[0]->n_used(), max_pairs = acc[0]->n_used();
        for (const auto& a : acc) {
            min_pairs = std::min(min_pairs, a->n_used());
            max_pairs = std::max(max_pairs, a->n_used());
        }
        say("the gas-mass term is left out (both balloons carry the same gas); {}, training pairs "
            "{}..{}",
            m_ranges ? std::string("training and test ranges") : fmt::format("{} folds of whole weeks", n_folds),
            min_pairs, max_pairs);

        // The cases.
        const UtcSeconds lead_s = static_cast<UtcSeconds>(std::llround(m_lead_h * 3600.0));
        const UtcSeconds window_s = static_cast<UtcSeconds>(std::llround(m_window_h * 3600.0));
        std::vector<CaseRow> rows;
        std::vector<std::string> missing;
        long n_cases = 0, n_missing = 0, n_failed = 0;
        std::set<std::string> notes;
        std::map<std::pair<double, std::string>, long> left_out;  // (altitude, reason): cases
        for (UtcSeconds day : days)
            for (long hour : m_launch_hours_h) {
                const UtcSeconds t0 = day + hour * seconds_per_hour;
                const UtcSeconds base = t0 - lead_s;
                std::vector<SiteProfile> fc, an;
                const auto run = runs.find(base);
                bool fc_before = false, fc_after = false;
                if (run != runs.end())
                    for (const auto& [step, p] : run->second) {
                        const UtcSeconds v = p.key.valid_time();
                        if (v <= t0) fc_before = true;
                        if (v >= t0 + window_s) fc_after = true;
                        if (v >= t0 - 6 * seconds_per_hour && v <= t0 + window_s + 6 * seconds_per_hour)
                            fc.push_back(p);
                    }
                auto lo = analyses.upper_bound(t0);
                const bool an_before = lo != analyses.begin();
                const bool an_after = analyses.lower_bound(t0 + window_s) != analyses.end();
                if (an_before) --lo;
                for (auto it = lo; it != analyses.end() && it->first <= t0 + window_s + 6 * seconds_per_hour; ++it)
                    an.push_back(it->second);
                if (!(fc_before && fc_after && an_before && an_after)) {
                    ++n_missing;
                    missing.push_back(fmt::format("{}{}", format_iso8601(t0).substr(0, 13),
                                                  !(fc_before && fc_after) ? " (forecast)" : " (analyses)"));
                    continue;
                }
                ++n_cases;
                const int fold = fold_of_week.count(week_of(day)) ? fold_of_week[week_of(day)] : 0;
                model::HindcastResult h;
                try {
                    h = model::fly_hindcast(balloon, fc, an, t0, models[static_cast<std::size_t>(fold)], m_altitudes_m,
                                            method());
                } catch (const DataError& e) {
                    ++n_failed;
                    notes.insert(fmt::format("{}: {}", format_iso8601(t0), e.what()));
                    continue;
                }
                for (const model::LeftOutAltitude& l : h.left_out) ++left_out[{l.altitude_m, l.reason}];
                for (const auto& a : h.rows) {
                    CaseRow r;
                    r.launch = t0;
                    r.base = base;
                    r.fold = fold;
                    r.a = a;
                    r.d2 = {model::mahalanobis2(a.east_m, a.north_m, a.covariance),
                            model::mahalanobis2(a.east_m, a.north_m, a.paper),
                            model::mahalanobis2(a.east_m, a.north_m, a.wind_only)};
                    rows.push_back(r);
                }
            }
        if (n_missing > 0) {
            std::string list;
            for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
            say("{} case(s) lack the profiles they need (of {} asked): {}", n_missing, n_missing + n_cases, list);
        }
        if (!left_out.empty()) {
            // One line for every case: "35000 m in 14 of 14 cases (not reached by both ascents); ...".
            std::string list;
            for (const auto& [key, count] : left_out)
                list += fmt::format("{}{:g} m in {} of {} case(s) ({})", list.empty() ? "" : "; ", key.first, count,
                                    n_cases, key.second);
            say("asked altitudes left out: {}", list);
        }
        for (const auto& n : notes) say(n);
        if (rows.empty()) throw DataError("no case could be verified (no test date has the profiles it needs)");

        // Per altitude and ellipse kind.
        std::map<double, std::array<std::vector<double>, 3>> by_alt;
        for (const auto& r : rows)
            for (int k = 0; k < 3; ++k)
                by_alt[r.a.altitude_m][static_cast<std::size_t>(k)].push_back(r.d2[static_cast<std::size_t>(k)]);
        std::map<double, std::array<model::VerificationSummary, 3>> summaries;
        for (const auto& [z, d2s] : by_alt)
            for (int k = 0; k < 3; ++k)
                summaries[z][static_cast<std::size_t>(k)] =
                    model::summarize_d2(d2s[static_cast<std::size_t>(k)], m_probs, m_pit_bins);

        fs::create_directories(out);
        write_csv(out / "verify.csv", rows);
        nlohmann::ordered_json left_out_json = nlohmann::ordered_json::array();
        for (const auto& [key, count] : left_out)
            left_out_json.push_back({{"altitude_m", key.first}, {"reason", key.second}, {"cases", count}});
        write_json(out / "verify.json", summaries, fold_json, n_cases, n_missing, n_failed, missing, left_out_json);
        print_table(summaries);
        if (!m_no_plots) draw(out, summaries);
        return 0;
    }

private:
    void write_csv(const fs::path& path, const std::vector<CaseRow>& rows) const {
        std::string csv =
            "launch_utc,base_utc,fold,altitude_m,east_m,north_m,time_forecast_s,time_truth_s,var_east_m2,var_north_"
            "m2,"
            "cov_east_north_m2,wind_var_east_m2,wind_var_north_m2,d2,d2_paper,d2_wind_only,pit\n";
        for (const auto& r : rows)
            csv += fmt::format(
                "{},{},{},{:g},{:.3f},{:.3f},{:.1f},{:.1f},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:."
                "6f}\n",
                format_iso8601(r.launch), format_iso8601(r.base), r.fold, r.a.altitude_m, r.a.east_m, r.a.north_m,
                r.a.time_forecast_s, r.a.time_truth_s, r.a.covariance.var_east_m2, r.a.covariance.var_north_m2,
                r.a.covariance.cov_m2, r.a.wind_only.var_east_m2, r.a.wind_only.var_north_m2, r.d2[0], r.d2[1], r.d2[2],
                model::pit_chi2_2(r.d2[0]));
        write_text(path, csv);
    }

    static void write_text(const fs::path& path, const std::string& text) {
        const fs::path tmp = path.string() + ".part";
        {
            std::ofstream f(tmp, std::ios::trunc | std::ios::binary);
            f << text;
            if (!f) throw DataError(fmt::format("cannot write {}", tmp.string()));
        }
        fs::rename(tmp, path);
    }

    static nlohmann::ordered_json summary_json(const model::VerificationSummary& s) {
        nlohmann::ordered_json j;
        j["cases"] = s.n;
        nlohmann::ordered_json cov = nlohmann::ordered_json::array();
        for (const auto& c : s.coverage)
            cov.push_back({{"nominal", c.nominal},
                           {"inside", c.n_inside},
                           {"observed", c.observed},
                           {"interval_95", {c.interval[0], c.interval[1]}},
                           {"binomial_se", c.standard_error},
                           {"z", c.z}});
        j["coverage"] = cov;
        j["mean_half_d2"] = s.mean_half_d2;
        j["mean_half_d2_interval_95"] = {s.mean_half_d2_interval[0], s.mean_half_d2_interval[1]};
        j["pit_counts"] = s.pit_counts;
        j["pit_chi2"] = s.pit_chi2;
        j["pit_dof"] = static_cast<int>(s.pit_counts.size()) - 1;
        j["pit_p_value"] = s.pit_p_value;
        return j;
    }

    void write_json(const fs::path& path, const std::map<double, std::array<model::VerificationSummary, 3>>& summaries,
                    const nlohmann::ordered_json& folds, long n_cases, long n_missing, long n_failed,
                    const std::vector<std::string>& missing, const nlohmann::ordered_json& left_out) const {
        nlohmann::ordered_json j;
        j["site"] = m_site;
        j["lead_h"] = m_lead_h;
        j["balloon"] = m_balloon;
        j["launch_hours"] = m_launch_hours_h;
        j["gas_mass_term"] = "left out: both balloons carry the same gas";
        j["training"] = m_ranges ? nlohmann::ordered_json{{"train_from", format_iso8601(m_train.first)},
                                                          {"train_to", format_iso8601(m_train.second)}}
                                 : nlohmann::ordered_json{{"folds", m_folds}, {"blocks", "whole weeks, Monday 00 UTC"}};
        j["models"] = folds;
        j["method"] = m_method;
        if (m_method == "eq10") j["sensitivity"] = m_sensitivity;
        j["paper"] = "Eq. (10) with the paper's analytic sensitivities, east and north variances, no covariance";
        j["r0_scale"] = m_r0_scale;
        j["z_scale"] = m_z_scale;
        j["cases"] = n_cases;
        j["cases_missing_profiles"] = n_missing;
        j["cases_missing"] = missing;
        j["cases_failed"] = n_failed;
        j["altitudes_left_out"] = left_out;
        nlohmann::ordered_json alts = nlohmann::ordered_json::array();
        for (const auto& [z, s] : summaries) {
            nlohmann::ordered_json a;
            a["altitude_m"] = z;
            for (int k = 0; k < 3; ++k) a[kinds[k]] = summary_json(s[static_cast<std::size_t>(k)]);
            alts.push_back(a);
        }
        j["altitudes"] = alts;
        write_text(path, j.dump(2) + "\n");
    }

    void print_table(const std::map<double, std::array<model::VerificationSummary, 3>>& summaries) const {
        std::string head = fmt::format("{:>10} {:>10} {:>5}", "altitude_m", "ellipse", "n");
        for (double p : m_probs) head += fmt::format(" {:>14}", fmt::format("cov@{:g}", p));
        head += fmt::format(" {:>9} {:>8} {:>8}", "mean_d2/2", "pit_chi2", "pit_p");
        fmt::print("{}\n", head);
        for (const auto& [z, s3] : summaries)
            for (int k = 0; k < 3; ++k) {
                const auto& s = s3[static_cast<std::size_t>(k)];
                std::string line = fmt::format("{:>10g} {:>10} {:>5}", z, kinds[k], s.n);
                for (const auto& c : s.coverage)
                    line += fmt::format(" {:>14}", fmt::format("{:.3f} ({:+.1f})", c.observed, c.z));
                line += fmt::format(" {:>9.3f} {:>8.2f} {:>8.3f}", s.mean_half_d2, s.pit_chi2, s.pit_p_value);
                fmt::print("{}\n", line);
            }
        fmt::print(
            "coverage: observed fraction inside the ellipse of nominal probability P (in brackets: (observed - P) "
            "/ binomial SE)\n");
    }

    void draw(const fs::path& out, const std::map<double, std::array<model::VerificationSummary, 3>>& summaries) const {
        report::Figure rel;
        rel.title =
            fmt::format("Reliability of the ellipses, lead {:g} h (covariance ellipse; bars: 95% binomial)", m_lead_h);
        rel.x_label = "nominal probability P";
        rel.y_label = "observed coverage";
        rel.series.push_back({"perfect", {0.0, 1.0}, {0.0, 1.0}, "lines", "dt 2 lc rgb 'gray'"});
        for (const auto& [z, s3] : summaries) {
            report::Series s;
            s.title = fmt::format("{:g} km", z / 1000.0);
            s.style = "linespoints";
            s.extra = "pt 7";
            for (const auto& c : s3[0].coverage) {
                s.x.push_back(c.nominal);
                s.y.push_back(c.observed);
            }
            rel.series.push_back(s);
        }
        rel.extra_commands = {"set key bottom right", "set xrange [0:1]", "set yrange [0:1]"};
        report::draw(rel, out / "reliability.png");

        std::vector<report::Figure> figs;
        for (const auto& [z, s3] : summaries) {
            report::Figure f;
            const auto& s = s3[0];
            f.title = fmt::format("{:g} km: chi2 {:.1f} (p {:.2f}), mean d2/2 {:.2f}", z / 1000.0, s.pit_chi2,
                                  s.pit_p_value, s.mean_half_d2);
            f.x_label = "PIT = 1 - exp(-d2/2)";
            f.y_label = "cases per bin / expected";
            report::Series h;
            h.title = "";
            h.style = "boxes";
            h.extra = "fs solid 0.5";
            const double expected = static_cast<double>(s.n) / static_cast<double>(s.pit_counts.size());
            for (std::size_t b = 0; b < s.pit_counts.size(); ++b) {
                h.x.push_back((static_cast<double>(b) + 0.5) / static_cast<double>(s.pit_counts.size()));
                h.y.push_back(static_cast<double>(s.pit_counts[b]) / expected);
            }
            f.series.push_back(h);
            f.series.push_back({"uniform", {0.0, 1.0}, {1.0, 1.0}, "lines", "dt 2 lc rgb 'black'"});
            f.extra_commands = {"set xrange [0:1]", "set yrange [0:*]", "set boxwidth 0.9 relative"};
            figs.push_back(f);
        }
        report::Layout layout;
        layout.columns = std::min<int>(3, static_cast<int>(figs.size()));
        layout.rows = (static_cast<int>(figs.size()) + layout.columns - 1) / layout.columns;
        layout.width_px = 420 * layout.columns;
        layout.height_px = 330 * layout.rows;
        layout.title = fmt::format("PIT of the covariance ellipse, lead {:g} h", m_lead_h);
        report::draw(figs, layout, out / "pit.png");
    }

    std::string m_db, m_site, m_balloon, m_out;
    double m_lead_h = 0.0;
    std::string m_launch_hours = "0,6,12,18";
    std::vector<long> m_launch_hours_h;
    std::string m_from, m_to, m_train_from, m_train_to, m_test_from, m_test_to;
    int m_folds = 5;
    bool m_ranges = false;
    std::pair<UtcSeconds, UtcSeconds> m_train{0, 0};
    std::optional<UtcSeconds> m_test_from_t, m_test_to_t;
    std::string m_altitudes;
    std::vector<double> m_altitudes_m;
    std::string m_probabilities = "0.5,0.9,0.99,0.997";
    std::vector<double> m_probs;
    int m_pit_bins = 10;
    double m_window_h = 6.0;
    double m_r0_scale = 1.0, m_z_scale = 1.0;
    std::string m_sensitivity = "numeric";
    std::string m_method = "lincov";
    model::HindcastMethod method() const {
        if (m_method == "lincov") return model::HindcastMethod::lincov;
        return m_sensitivity == "analytic" ? model::HindcastMethod::eq10_analytic : model::HindcastMethod::eq10_numeric;
    }
    stats::StatsOptions m_stats = [] {
        stats::StatsOptions o;
        o.coverage_tolerance_m = 500.0;  // as bdisp stats
        return o;
    }();
    bool m_no_plots = false, m_force = false;
};

}  // namespace

std::unique_ptr<Command> make_verify_command() { return std::make_unique<VerifyCommand>(); }

}  // namespace bdisp::tools
