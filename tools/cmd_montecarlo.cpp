#include "tools/cmd_montecarlo.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/files.hpp"
#include "model/float_dispersion.hpp"
#include "model/lincov.hpp"
#include "model/monte_carlo.hpp"
#include "model/sensitivity.hpp"
#include "model/target_area.hpp"
#include "report/dispersion_output.hpp"
#include "tools/atmosphere_source.hpp"
#include "tools/error_model_source.hpp"
#include "tools/launch_site.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <vector>

namespace bdisp::tools {

namespace {

namespace fs = std::filesystem;

/// The target fields of one coverage.json row (an altitude's or a float hour's): the runs inside, out of those
/// counted (`counted_key`: target_n_reached at an altitude, target_n_with_position at a float hour), the fraction
/// with its exact interval, and the analytic probabilities.
void add_target_fields(nlohmann::ordered_json& row, const model::TargetCoverage& t, const char* counted_key) {
    row["target_n_inside"] = t.n_inside;
    row[counted_key] = t.n_reached;
    row["target_inside_frac"] = t.inside_frac;
    row["target_inside_interval_95"] = {t.interval_95[0], t.interval_95[1]};
    row["target_probability"] = t.probability;
    row["target_probability_error"] = t.probability_error;
    row["target_probability_method"] = t.method;
    row["target_probability_gaussian"] = t.probability_gaussian;
    row["target_probability_gaussian_error"] = t.probability_gaussian_error;
}

class MonteCarloCommand final : public Command {
public:
    MonteCarloCommand()
        : Command("montecarlo", "re-simulate the ascent with drawn errors; coverage of the analytic ellipses") {
        m_app.description(
            "Simulates the nominal ascent, computes its dispersion (by default LinCov, the simulator's own\n"
            "linear response; --method eq10: the paper's Eq. 10 with the east-north covariance), then\n"
            "re-simulates it --runs times with u, v, T, p errors drawn along altitude (exact AR(1)) or time\n"
            "(the paper's first-order filter) and a gas-mass error, and counts the positions inside the\n"
            "covariance, paper and wind-only ellipses over ALL runs (a run that floats below an altitude is\n"
            "evaluated where it floats). With --target, the fraction of all runs inside the area beside\n"
            "the analytic probability of the covariance ellipse's Gaussian. Deterministic for a --seed on\n"
            "any number of --threads. With --float-hours N every run flies on to its own float and drifts\n"
            "there N hours in the forecast wind plus a wind error that is Gauss-Markov in time (tau from the\n"
            "catalog or --float-tau-h), started from the run's own ascent error at its float altitude; the\n"
            "float rows (float+1h ... float+Nh, after the nominal's float start) give the sample mean and\n"
            "sigma of the offsets beside window's analytic float rows and, with --target, the fraction\n"
            "inside beside window's P(target). See docs/dispersion.md.");
        m_source.add_options(m_app, false);
        m_app
            .add_option("--lead-h,--lead", m_lead_opt,
                        "forecast lead time whose error models are used, hours (default: --launch minus the base "
                        "time of the --forecast run flown, or the nearest stored lead)")
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--balloon", m_balloon, "balloon description (JSON, see samples/balloon-dtft1.json)")
            ->required();
        m_app.add_option("--launch", m_launch, "launch time, ISO 8601 UTC")->required();
        m_atmosphere.add_options(m_app);
        m_launch_site.add_options(m_app);
        m_app.add_option("--runs", m_runs, "number of Monte Carlo runs")
            ->check(number_range(1, 1000000))
            ->capture_default_str();
        m_app.add_option("--seed", m_seed, "random seed")->capture_default_str();
        m_app.add_option("--probability", m_probability, "probability of the ellipses, in (0, 1)")
            ->check(open_number_range(0.0, 1.0))
            ->capture_default_str();
        m_app
            .add_option("--altitudes-m,--altitudes", m_altitudes, "altitudes of the positions, metres, comma-separated")
            ->capture_default_str();
        m_app.add_option("--gas-mass-error", m_gas_error_frac, "maximum (3 sigma) relative gas-mass error, fraction")
            ->check(number_range(0.0, 0.5))
            ->capture_default_str();
        m_app
            .add_option("--error-axis", m_axis,
                        "altitude (exact AR(1) in altitude) or time (the paper's filter, tau = Z/|Vz|)")
            ->check(CLI::IsMember({"altitude", "time"}))
            ->capture_default_str();
        m_app.add_option("--method", m_method, "lincov (the simulator's linear response) or eq10 (the paper's Eq. 10)")
            ->check(CLI::IsMember({"lincov", "eq10"}))
            ->capture_default_str();
        m_app
            .add_option("--lincov-step-s,--lincov-step", m_lincov.step_s,
                        "LinCov covariance step along the nominal ascent, s")
            ->check(number_range(0.1, 120.0))
            ->capture_default_str();
        add_gas_mass_nodes_option(m_app, m_mixture.nodes, m_mixture.covariance_nodes);
        m_app
            .add_option("--sensitivity", m_sensitivity,
                        "with --method eq10: sensitivities of Eq. 10, analytic or numeric")
            ->check(CLI::IsMember({"analytic", "numeric"}))
            ->capture_default_str();
        m_app.add_option("--thermal", m_thermal, "thermal model: full, adiabatic or off (T_gas = T_air)")
            ->check(CLI::IsMember({"full", "adiabatic", "off"}))
            ->capture_default_str();
        m_app.add_option("--threads", m_threads, "worker threads")->check(number_range(1, 64))->capture_default_str();
        m_app.add_option("--target", m_target,
                         "target area (GeoJSON Polygon or MultiPolygon, holes allowed): the fraction of runs inside "
                         "beside the analytic probability");
        m_app
            .add_option("--float-hours", m_float_hours,
                        "also fly every run on through float: its positions after 1, 2, ..., N hours of float (after "
                        "the nominal's float start), h")
            ->check(number_range(1, 240));
        m_app
            .add_option("--float-tau-h", m_float_tau_h,
                        "with --float-hours: e-folding time of the wind error at the float altitude, h (Gauss-Markov "
                        "in time; default: the catalog's temporal statistic of the lead, as bdisp window takes it)")
            ->check(open_number_range(0.0, 1e6));
        m_app.add_option("--out", m_out, "output directory")->required();
        m_app.add_flag("--force", m_force, "overwrite the outputs in --out");
        m_app.add_flag("--no-plots", m_no_plots, "skip montecarlo.png");
        add_summary_format_option(m_app, m_format, "coverage.json");
        m_progress.add_options(m_app);
    }

    int run() override {
        check_output_folder(m_out);
        std::optional<model::TargetArea> target;
        if (!m_target.empty()) {
            try {
                target = model::read_target_area(m_target);
            } catch (const DataError& e) {
                throw DataError(fmt::format("--target: {}", e.what()));
            }
        }
        model::Balloon balloon = model::load_balloon(m_balloon);
        if (const std::string note = m_launch_site.apply(balloon); !note.empty())
            say("launch site from the command line: {}", note);
        if (m_float_hours) m_atmosphere.set_float_duration_s(*m_float_hours * 3600.0);
        const auto atmosphere = m_atmosphere.build(balloon, m_launch_s, "montecarlo", m_progress.enabled());
        std::string lead_note;
        m_lead_h = launch_models_lead(m_source, m_lead_opt, m_atmosphere.base_time_used(), m_launch_s, lead_note);
        if (!lead_note.empty()) say("{}", lead_note);
        model::PropagationModels models = m_source.load(m_lead_h);
        if (const std::string w = m_source.far_site_warning(balloon.launch_lat_deg, balloon.launch_lon_deg); !w.empty())
            say("warning: {}", w);
        models.sigma_gas_mass_kg = balloon.gas_mass_kg * m_gas_error_frac / 3.0;

        const fs::path out(m_out);
        for (const char* f : {"points.csv", "coverage.json", "montecarlo.png"})
            if (!m_force && fs::exists(out / f))
                throw DataError(fmt::format("{} exists; use --force to overwrite", (out / f).string()));

        // The nominal ascent and its analytic dispersion.
        const auto t0 = std::chrono::steady_clock::now();
        model::SimulationOptions sim_options;
        sim_options.thermal = model::parse_thermal_mode(m_thermal);
        const model::AscentSimulator simulator(balloon, sim_options);
        const double launch_s = static_cast<double>(m_launch_s);
        model::DispersionOptions dopt;
        dopt.probability = m_probability;
        dopt.altitudes_m = m_altitudes_m;
        // The analytic dispersion, on the calling thread while the other threads already fly runs. Its
        // notes are said once the runs are done, below the progress line's final count: in the same
        // order whichever finishes first.
        ErrorModelSource::WindTau tau;
        std::optional<model::MonteCarloFloatOptions> float_options;
        if (m_float_hours) {
            tau = m_source.float_tau(m_float_tau_h, m_lead_h);
            float_options.emplace();
            float_options->model = float_error_model(models, tau);
            for (int h = 1; h <= *m_float_hours; ++h) float_options->after_float_s.push_back(3600.0 * h);
        }
        std::vector<std::string> analytic_notes;
        // With --float-hours also the float rows' analytic, window's (model::float_dispersion: LinCov's single
        // Gaussian and the gas-mass mixture through float), computed in the same call.
        std::optional<model::FloatDispersion> float_analytic_result;
        auto compute_analytic = [&]() {
            model::DispersionResult result =
                analytic_dispersion(simulator, *atmosphere, launch_s, models, dopt, balloon);
            if (!result.note.empty()) analytic_notes.push_back(result.note);
            if (result.note.find("leaves the forecast area") != std::string::npos)
                if (std::string advice = m_atmosphere.widen_area_advice(); !advice.empty())
                    analytic_notes.push_back(std::move(advice));
            if (!result.mixture_note.empty()) analytic_notes.push_back(result.mixture_note);
            if (float_options) {
                model::FloatDispersionOptions fo;
                fo.float_hours = *m_float_hours;
                fo.probability = m_probability;
                fo.lincov = m_lincov;
                fo.mixture = m_mixture;
                float_analytic_result =
                    model::float_dispersion(simulator, *atmosphere, launch_s, models, float_options->model, fo);
                if (!float_analytic_result->mixture_note.empty())
                    analytic_notes.push_back("float: " + float_analytic_result->mixture_note);
            }
            return result;
        };

        model::MonteCarloOptions mo;
        mo.runs = m_runs;
        mo.seed = m_seed;
        mo.axis = m_axis == "time" ? model::ErrorAxis::time : model::ErrorAxis::altitude;
        mo.altitudes_m = m_altitudes_m;
        mo.threads = m_threads;
        if (float_options) mo.float_phase = *float_options;
        ProgressLine line("montecarlo", m_progress.enabled());
        if (line.enabled()) mo.on_progress = [&line](int done, int total) { line.count(done, total, "runs"); };
        model::DispersionResult analytic;
        model::MonteCarloResult mc;
        try {
            mc = model::run_monte_carlo(simulator, *atmosphere, launch_s, models, compute_analytic, analytic, mo);
        } catch (const DataError& e) {
            for (const std::string& note : analytic_notes) say("{}", note);
            // An asked altitude above the profiles' top (the nominal ascent or the analytic dispersion
            // stops there): say how to fly above it.
            const double highest_m =
                m_altitudes_m.empty() ? -INFINITY : *std::max_element(m_altitudes_m.begin(), m_altitudes_m.end());
            if (const std::string hint = m_atmosphere.fill_top_hint(highest_m); !hint.empty())
                throw DataError(fmt::format("{}: {}", e.what(), hint));
            throw;
        }
        line.finish();
        for (const std::string& note : analytic_notes) say("{}", note);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::vector<model::TargetCoverage> in_target, in_target_float;
        if (target) in_target = model::target_coverage(mc, analytic, *target);
        std::vector<model::FloatAnalyticRow> float_analytic;  // per float row, window's analytic
        if (float_analytic_result) {
            if (float_analytic_result->rows.size() != mc.float_rows.size())
                throw DataError(fmt::format("the float analytic has {} rows, the Monte Carlo {}{}",
                                            float_analytic_result->rows.size(), mc.float_rows.size(),
                                            float_analytic_result->drift_end.empty()
                                                ? std::string()
                                                : ": " + float_analytic_result->drift_end));
            for (const model::FloatRow& r : float_analytic_result->rows)
                float_analytic.push_back({r.point.lat_deg, r.point.lon_deg, r.point.altitude_m, r.cov_m2(0, 0),
                                          r.cov_m2(1, 1), r.cov_m2(0, 1), r.mixture});
        }
        if (target && m_float_hours) in_target_float = model::float_target_coverage(mc, float_analytic, *target);

        create_output_folder(out);
        {
            std::ofstream f(out / "points.csv", std::ios::trunc);
            f << report::monte_carlo_points_csv(mc, m_altitudes_m);
            if (!f) throw DataError(fmt::format("cannot write {}", (out / "points.csv").string()));
        }
        nlohmann::ordered_json j;
        j["runs"] = m_runs;
        j["seed"] = m_seed;
        j["probability"] = analytic.probability;
        j["k"] = analytic.k;
        j["lead_h"] = m_lead_h;
        j["error_axis"] = m_axis;
        j["method"] = m_method;
        j["thermal"] = m_thermal;
        if (m_method == "eq10") j["sensitivity"] = m_sensitivity;
        if (m_method == "lincov") j["lincov_step_s"] = m_lincov.step_s;
        j["coverage_rule"] =
            "every run counts: a run that stops below an altitude is evaluated where it stopped, against the "
            "ellipse of that altitude; a run without any position counts outside";
        if (target) {
            j["target"] = m_target;
            j["target_rule"] =
                "target_inside_frac: the runs that reached the altitude inside the area over all runs (a run that "
                "floated or stopped below the altitude counts outside; target_n_reached counts those that reached it); "
                "target_probability: the analytic distribution integrated over the area (target_probability_method "
                "'mixture': the gas-mass mixture's nodes, weight x each node's Gaussian; 'gaussian': the covariance "
                "ellipse's Gaussian centred at the nominal position), target_probability_error its numerical error "
                "bound; target_probability_gaussian: the single Gaussian's, always";
        }
        j["atmosphere"] = m_atmosphere.description();
        j["sigma_gas_mass_kg"] = models.sigma_gas_mass_kg;
        j["models"] = m_source.provenance();
        int failed = 0;
        for (const auto& r : mc.runs) failed += r.failure.empty() ? 0 : 1;
        j["failed_runs"] = failed;
        j["rows"] = nlohmann::ordered_json::array();
        for (const auto& r : mc.rows) {
            const auto& el = analytic.ellipses[static_cast<std::size_t>(&r - mc.rows.data())];
            nlohmann::ordered_json mixture;  // null without a mixture
            if (el.mixture && r.inside_frac_mixture) {
                mixture = report::mixture_json(*el.mixture);
                mixture["inside_frac"] = *r.inside_frac_mixture;
            }
            j["rows"].push_back(
                {{"altitude_m", r.altitude_m},
                 {"nominal_lat_deg", el.row.lat_deg},
                 {"nominal_lon_deg", el.row.lon_deg},
                 {"n_runs", r.n_runs},
                 {"n_reached", r.n_reached},
                 {"n_short", r.n_short},
                 {"n_failed", r.n_failed},
                 {"inside_frac", r.inside_frac},
                 {"inside_frac_binomial_se",
                  std::sqrt(analytic.probability * (1.0 - analytic.probability) / std::max(r.n_runs, 1))},
                 {"inside_frac_3sigma", r.inside_frac_3sigma},
                 {"inside_frac_paper_3sigma", r.inside_frac_paper_3sigma},
                 {"inside_frac_paper", r.inside_frac_paper},
                 {"inside_frac_wind_only", r.inside_frac_wind_only},
                 {"sigma_ratio_east", r.sigma_ratio_east()},
                 {"sigma_ratio_north", r.sigma_ratio_north()},
                 {"sample_sigma_east_m", r.sample_sigma_east_m},
                 {"sample_sigma_north_m", r.sample_sigma_north_m},
                 {"analytic_sigma_east_m", r.analytic_sigma_east_m},
                 {"analytic_sigma_north_m", r.analytic_sigma_north_m},
                 {"sample_correlation", r.sample_correlation},
                 {"analytic_correlation", r.analytic_correlation},
                 {"sample_mean_east_m", r.sample_mean_east_m},
                 {"sample_mean_north_m", r.sample_mean_north_m},
                 {"gas_mass_mixture", mixture}});
            if (target) {
                add_target_fields(j["rows"].back(), in_target[static_cast<std::size_t>(&r - mc.rows.data())],
                                  "target_n_reached");
            }
        }
        if (m_float_hours) {
            j["float_hours"] = *m_float_hours;
            if (m_float_tau_h) j["float_tau_h"] = *m_float_tau_h;
            j["float_tau_u_h"] = tau.tau_u_h;
            j["float_tau_v_h"] = tau.tau_v_h;
            j["float_tau_source"] = tau.source;
            j["float_rule"] =
                "every run flies its ascent to its own float, then drifts at its float altitude in the forecast wind "
                "plus a wind error Gauss-Markov in time (R0 and the u-v correlation of the lead's u and v models, "
                "tau float_tau_u_h/float_tau_v_h), started from the run's own drawn ascent error at its float "
                "altitude (exact AR(1) steps of 60 s); the T and p errors do not move a balloon at a fixed altitude "
                "and are not drawn at float. A float row is at the nominal's float start + N h (time_since_launch_s); "
                "a run still ascending then is taken at its ascent position (n_ascending), one that never floated or "
                "whose drift left the forecast counts as failed (n_failed). Offsets from the nominal's drift "
                "position; sample_sigma about the nominal, sample_std about the sample mean. analytic_*, "
                "gas_mass_mixture and "
                "target_probability*: bdisp window's float rows (model::float_dispersion: LinCov's entry state carried "
                "by the float model, and the gas-mass mixture carried through float; LinCov's whatever --method), "
                "target_probability the mixture's where the row has one (target_probability_method)";
            j["nominal_float_start_time_s"] = mc.nominal_float_start->time_s;
            j["nominal_float_altitude_m"] = mc.nominal_float_start->altitude_m;
            j["float_rows"] = nlohmann::ordered_json::array();
            for (std::size_t k = 0; k < mc.float_rows.size(); ++k) {
                const model::FloatCoverageRow& r = mc.float_rows[k];
                const model::TrajectoryPoint& n = mc.nominal_float[k];
                nlohmann::ordered_json row = {{"event", report::float_event_name(r.after_float_s)},
                                              {"time_since_launch_s", r.time_s},
                                              {"after_float_s", r.after_float_s},
                                              {"nominal_lat_deg", n.lat_deg},
                                              {"nominal_lon_deg", n.lon_deg},
                                              {"nominal_altitude_m", n.altitude_m},
                                              {"n_runs", r.n_runs},
                                              {"n_floating", r.n_floating},
                                              {"n_ascending", r.n_ascending},
                                              {"n_failed", r.n_failed},
                                              {"sample_mean_east_m", r.sample_mean_east_m},
                                              {"sample_mean_north_m", r.sample_mean_north_m},
                                              {"sample_sigma_east_m", r.sample_sigma_east_m},
                                              {"sample_sigma_north_m", r.sample_sigma_north_m},
                                              {"sample_std_east_m", r.sample_std_east_m},
                                              {"sample_std_north_m", r.sample_std_north_m},
                                              {"sample_correlation", r.sample_correlation}};
                const model::FloatAnalyticRow& a = float_analytic[k];
                const double ase = std::sqrt(a.var_east_m2), asn = std::sqrt(a.var_north_m2);
                row["analytic_sigma_east_m"] = ase;
                row["analytic_sigma_north_m"] = asn;
                row["analytic_correlation"] = ase > 0.0 && asn > 0.0 ? a.cov_east_north_m2 / (ase * asn) : 0.0;
                row["sigma_ratio_east"] = r.sample_sigma_east_m / ase;
                row["sigma_ratio_north"] = r.sample_sigma_north_m / asn;
                row["gas_mass_mixture"] = a.mixture ? report::mixture_json(*a.mixture) : nlohmann::ordered_json();
                row["gas_mass_mixture_missing"] = float_analytic_result->rows[k].mixture_missing;
                if (target) add_target_fields(row, in_target_float[k], "target_n_with_position");
                j["float_rows"].push_back(std::move(row));
            }
        }
        {
            std::ofstream f(out / "coverage.json", std::ios::trunc);
            f << j.dump(2) << "\n";
            if (!f) throw DataError(fmt::format("cannot write {}", (out / "coverage.json").string()));
        }
        if (!m_no_plots)
            report::draw_monte_carlo(mc, analytic,
                                     fmt::format("launch {}, lead {:g} h", format_iso8601(m_launch_s), m_lead_h),
                                     out / "montecarlo.png");
        if (m_format == "json") fmt::print("{}\n", j.dump(2));
        for (const auto& r : mc.rows)
            if (m_format == "table")
                fmt::print(
                    "{:>7.0f} m: {:.1f}% inside the covariance ellipse at P = {:.4g}, {:.1f}% at 3 sigma; {:.1f}% the "
                    "paper's, {:.1f}% the wind-only; sample/{} sigma E {:.3f} N {:.3f}; correlation {:+.2f} ({} "
                    "{:+.2f})\n",
                    r.altitude_m, 100 * r.inside_frac, analytic.probability, 100 * r.inside_frac_3sigma,
                    100 * r.inside_frac_paper, 100 * r.inside_frac_wind_only, m_method, r.sigma_ratio_east(),
                    r.sigma_ratio_north(), r.sample_correlation, m_method, r.analytic_correlation);
        for (const auto& r : mc.rows)
            if (r.inside_frac_mixture && m_format == "table")
                fmt::print("{:>7.0f} m: {:.1f}% inside the gas-mass mixture's ellipse at P = {:.4g}\n", r.altitude_m,
                           100 * *r.inside_frac_mixture, analytic.probability);
        for (const auto& t : in_target)
            if (m_format == "table")
                fmt::print(
                    "{:>7.0f} m: {}/{} runs inside the target ({:.1f}%, 95% interval {:.1f}-{:.1f}%); {} {} "
                    "P(target) = {:.4f} (+-{:.1g}), its single Gaussian's {:.4f}\n",
                    t.altitude_m, t.n_inside, t.n_runs, 100 * t.inside_frac, 100 * t.interval_95[0],
                    100 * t.interval_95[1], m_method, t.method, t.probability, t.probability_error,
                    t.probability_gaussian);
        if (m_format == "table")
            for (std::size_t k = 0; k < mc.float_rows.size(); ++k) {
                const model::FloatCoverageRow& r = mc.float_rows[k];
                fmt::print(
                    "{:>9}: {} at float, {} ascending, {} without a position; offset mean E {:+.0f} m N {:+.0f} m, "
                    "sigma about the nominal E {:.0f} m N {:.0f} m (sample/lincov {:.3f}, {:.3f}), correlation "
                    "{:+.2f}\n",
                    report::float_event_name(r.after_float_s), r.n_floating, r.n_ascending, r.n_failed,
                    r.sample_mean_east_m, r.sample_mean_north_m, r.sample_sigma_east_m, r.sample_sigma_north_m,
                    r.sample_sigma_east_m / std::sqrt(float_analytic[k].var_east_m2),
                    r.sample_sigma_north_m / std::sqrt(float_analytic[k].var_north_m2), r.sample_correlation);
                if (target) {
                    const model::TargetCoverage& t = in_target_float[k];
                    fmt::print(
                        "{:>9}: {}/{} runs inside the target ({:.1f}%, 95% interval {:.1f}-{:.1f}%); lincov {} "
                        "P(target) = {:.4f} (+-{:.1g}), its single Gaussian's {:.4f}\n",
                        report::float_event_name(r.after_float_s), t.n_inside, t.n_runs, 100 * t.inside_frac,
                        100 * t.interval_95[0], 100 * t.interval_95[1], t.method, t.probability, t.probability_error,
                        t.probability_gaussian);
                }
            }
        say("{} runs in {:.1f} s ({} failed)", m_runs, seconds, failed);
        int n_left_area = 0;
        for (const auto& r : mc.runs) n_left_area += r.failure.find("leaves the forecast area") != std::string::npos;
        if (n_left_area > 0)
            if (const std::string advice = m_atmosphere.widen_area_advice(); !advice.empty())
                say("{} run(s) stopped where they left the decoded forecast area; {}", n_left_area, advice);
        for (const auto& r : mc.rows)
            if (r.n_short > 0) {
                // Why they stop short: their gas-mass errors (either sign: the float altitude depends on
                // the gas mass and on the drawn T and p profile near the top).
                std::string masses;
                for (std::size_t i = 0, k = static_cast<std::size_t>(&r - mc.rows.data()); i < mc.runs.size(); ++i)
                    if (mc.runs[i].lat_lon_deg[k] && !mc.runs[i].reached[k])
                        masses += fmt::format("{}{:+.1f}", masses.empty() ? "" : ", ", mc.runs[i].gas_mass_error_kg);
                say("{} run(s) floated below {:.0f} m and are counted where they float (gas-mass "
                    "errors {} kg)",
                    r.n_short, r.altitude_m, masses);
            }
        return failed > 0 ? 1 : 0;
    }

protected:
    void validate() override {
        check_gas_mass_nodes(m_mixture.nodes, m_mixture.covariance_nodes);
        m_launch_s = parse_time_flag(m_launch, "--launch");
        if (!(m_probability > 0.0 && m_probability < 1.0))
            throw UsageError(fmt::format("--probability must be in (0, 1), not {}", m_probability));
        m_altitudes_m = parse_number_list(m_altitudes, "--altitudes-m", 0.0, 60000.0, "an altitude in metres");
        if (!std::is_sorted(m_altitudes_m.begin(), m_altitudes_m.end()))
            throw UsageError("--altitudes-m must increase");
        m_atmosphere.validate();
        m_source.validate();
        if (m_float_tau_h && !m_float_hours) throw UsageError("--float-tau-h needs --float-hours");
        if (m_float_hours && !m_float_tau_h && !m_source.from_catalog())
            throw UsageError(
                "--float-hours with --models FILE needs --float-tau-h (the e-folding time of the wind error at "
                "float): a models file holds no temporal statistic; a catalog of bdisp stats does");
        if (!m_lead_opt && !m_atmosphere.has_forecast())
            throw UsageError(
                "--lead-h is needed unless --forecast gives the run the launch flies on (the lead is then --launch "
                "minus its base time)");
    }

private:
    /// The dispersion the Monte Carlo is compared with: LinCov (default) or the paper's Eq. (10).
    model::DispersionResult analytic_dispersion(const model::AscentSimulator& simulator,
                                                const model::AtmosphereField& atmosphere, double launch_s,
                                                const model::PropagationModels& models,
                                                const model::DispersionOptions& dopt,
                                                const model::Balloon& balloon) const {
        if (m_method == "lincov")
            return model::compute_lincov_dispersion(simulator, atmosphere, launch_s, models, dopt, m_lincov, m_mixture);
        const model::Trajectory nominal = simulator.run(atmosphere, launch_s);
        std::vector<model::Sensitivity> sens;
        if (m_sensitivity == "numeric") {
            sens = model::numeric_sensitivities(simulator, atmosphere, launch_s, nominal.points);
        } else {
            const double tropopause =
                model::wmo_tropopause_m(atmosphere, balloon.launch_lat_deg, balloon.launch_lon_deg, launch_s,
                                        balloon.launch_altitude_m, 40000.0);
            sens =
                model::analytic_sensitivities(balloon, nominal.points, std::isnan(tropopause) ? INFINITY : tropopause);
        }
        return model::compute_dispersion(model::to_table(nominal.points, sens), models, dopt);
    }

    std::string m_balloon, m_launch, m_altitudes = "30000", m_axis = "altitude", m_sensitivity = "analytic", m_out;
    std::string m_method = "lincov", m_thermal = "full", m_target;
    model::LinCovOptions m_lincov;
    model::GasMassMixtureOptions m_mixture;
    UtcSeconds m_launch_s = 0;
    std::optional<double> m_lead_opt;
    double m_lead_h = 0.0, m_probability = 0.997, m_gas_error_frac = 0.02;
    std::vector<double> m_altitudes_m;
    int m_runs = 1000, m_threads = 2;
    std::optional<int> m_float_hours;
    std::optional<double> m_float_tau_h;
    std::uint64_t m_seed = 1;
    bool m_force = false, m_no_plots = false;
    ProgressFlags m_progress;
    std::string m_format = "table";
    AtmosphereSource m_atmosphere;
    LaunchSite m_launch_site;
    ErrorModelSource m_source;
};

}  // namespace

std::unique_ptr<Command> make_montecarlo_command() { return std::make_unique<MonteCarloCommand>(); }

}  // namespace bdisp::tools
