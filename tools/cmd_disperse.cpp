#include "tools/cmd_disperse.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/files.hpp"
#include "model/balloon.hpp"
#include "model/dispersion.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/lincov.hpp"
#include "model/sensitivity.hpp"
#include "report/dispersion_output.hpp"
#include "report/trajectory_writer.hpp"
#include "tools/atmosphere_source.hpp"
#include "tools/error_model_source.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include <fmt/core.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

namespace bdisp::tools {

namespace {

namespace fs = std::filesystem;

void write_text(const fs::path& p, const std::string& s) {
    std::ofstream out(p, std::ios::trunc);
    if (!out || !(out << s)) throw DataError(fmt::format("cannot write {}", p.string()));
}

class DisperseCommand final : public Command {
public:
    DisperseCommand() : Command("disperse", "position-error standard deviations and dispersion ellipses of an ascent") {
        m_app.description(
            "Propagates the forecast errors of u, v, T, p (exponential models R0 exp(-|dz|/Z) of one lead time)\n"
            "and the gas-mass error onto the ascent, with the full east-north covariance, and draws the ellipse\n"
            "that holds the balloon with probability P. --method lincov (default): the simulator's own linear\n"
            "response (linear covariance analysis; flies --balloon from --launch on the atmosphere options).\n"
            "--method eq10: the paper's Eq. (10) on a --trajectory CSV. See docs/dispersion.md.");
        m_app
            .add_option("--method", m_method,
                        "lincov (re-flies --balloon) or eq10 (the paper's Eq. 10 on --trajectory)")
            ->check(CLI::IsMember({"lincov", "eq10"}))
            ->capture_default_str();
        m_app.add_option("--trajectory", m_trajectory,
                         "with --method eq10: trajectory CSV (bdisp predict, or your own predictor's)");
        m_app.add_option("--launch", m_launch, "with --method lincov: launch time, ISO 8601 UTC");
        m_app
            .add_option("--lincov-step-s,--lincov-step", m_lincov.step_s,
                        "LinCov covariance step along the nominal ascent, s")
            ->check(number_range(0.1, 120.0))
            ->capture_default_str();
        add_gas_mass_nodes_option(m_app, m_mixture.nodes, m_mixture.covariance_nodes);
        m_atmosphere.add_options(m_app);
        m_app
            .add_option("--thermal", m_thermal,
                        "with --method lincov: thermal model, full, adiabatic or off (T_gas = T_air)")
            ->check(CLI::IsMember({"full", "adiabatic", "off"}))
            ->capture_default_str();
        m_app
            .add_option("--band-draws", m_band_draws,
                        "with --method lincov: draws of R0 and Z within the catalog's 95% intervals for the 5-95% band "
                        "of sigma (0: none)")
            ->check(number_range(0, 10000))
            ->capture_default_str();
        m_app.add_option("--band-seed", m_band_seed, "seed of the parameter band's draws")->capture_default_str();
        m_source.add_options(m_app, true);
        m_app.add_option(
            "--balloon", m_balloon,
            "balloon description (JSON): the balloon LinCov flies; with --method eq10 it gives the analytic "
            "sensitivities (Eqs. 11-14) when the trajectory has no dvz_dp, dvz_dt, dvz_dm columns, and the gas mass");
        m_app
            .add_option("--lead-h,--lead", m_lead_opt,
                        "forecast lead time whose error models are used, hours (default with --method lincov: --launch "
                        "minus the base time of the --forecast run flown, or the nearest stored lead)")
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--probability", m_probability, "probability the ellipse holds, in (0, 1)")
            ->check(open_number_range(0.0, 1.0))
            ->capture_default_str();
        m_app
            .add_option("--sigma-multiplier", m_sigma_multiplier,
                        "semi-axes = this many standard deviations (default: none, the semi-axes follow --probability)")
            ->check(open_number_range(0.0, 100.0));
        m_app
            .add_option("--ellipse", m_ellipse,
                        "covariance (rotated, from the 2x2 covariance) or paper (axis-aligned, independent axes)")
            ->check(CLI::IsMember({"covariance", "paper"}))
            ->capture_default_str();
        m_app.add_option("--altitudes-m,--altitudes", m_altitudes,
                         "altitudes for the ellipses, metres, comma-separated (default: the top of the ascent)");
        m_app
            .add_option("--gas-mass-error", m_gas_error_frac,
                        "maximum (3 sigma) relative gas-mass error at inflation, fraction")
            ->check(number_range(0.0, 0.5))
            ->capture_default_str();
        m_app
            .add_option("--gas-mass-kg", m_gas_mass_kg,
                        "nominal gas mass, kg (default: the trajectory's gas_mass_kg at launch)")
            ->check(number_range(0.0, 1e6));
        m_app
            .add_option(
                "--cross-correlation", m_uv_correlation,
                "lag-0 correlation of the u and v errors (default: the catalog's, or 0 with --models; the paper: 0)")
            ->check(number_range(-1.0, 1.0));
        m_app.add_option("--quadrature", m_quadrature, "recursive (O(N), exponential kernel) or general (O(N^2))")
            ->check(CLI::IsMember({"recursive", "general"}))
            ->capture_default_str();
        m_app.add_option("--out", m_out, "output directory")->required();
        m_app.add_flag("--force", m_force, "overwrite the outputs in --out");
        m_progress.add_options(m_app);
        m_app.add_flag("--no-plots", m_no_plots, "skip sigma.png and dispersion.png");
        add_summary_format_option(m_app, m_format, "summary.json");
    }

    int run() override {
        check_output_folder(m_out);
        model::PropagationModels models;
        const auto load_models = [&](std::optional<UtcSeconds> base) {
            std::string note;
            m_lead_h = launch_models_lead(m_source, m_lead_opt, base, m_launch_s, note);
            if (!note.empty()) say("{}", note);
            models = m_source.load(m_lead_h);
            if (m_uv_correlation) models.uv_correlation = *m_uv_correlation;
        };
        model::TrajectoryTable traj;
        model::DispersionResult r;
        if (m_method == "lincov") {
            const model::Balloon balloon = model::load_balloon(m_balloon);
            const auto atmosphere = m_atmosphere.build(balloon, m_launch_s, "disperse", m_progress.enabled());
            load_models(m_atmosphere.base_time_used());
            warn_if_far(balloon.launch_lat_deg, balloon.launch_lon_deg);
            models.sigma_gas_mass_kg =
                (m_gas_mass_kg > 0.0 ? m_gas_mass_kg : balloon.gas_mass_kg) * m_gas_error_frac / 3.0;
            model::Balloon flown = balloon;
            if (m_gas_mass_kg > 0.0) flown.gas_mass_kg = m_gas_mass_kg;
            model::SimulationOptions so;
            so.thermal = model::parse_thermal_mode(m_thermal);
            const model::AscentSimulator simulator(flown, so);
            const model::LinCovPlan plan(simulator, *atmosphere, static_cast<double>(m_launch_s), m_lincov);
            model::LinCovResult l = plan.propagate(models);
            if (!l.nominal.complete && !l.nominal.points.empty()) {
                const model::TrajectoryPoint& last = l.nominal.points.back();
                if (const std::string hint = m_atmosphere.widen_area_hint(last.lat_deg, last.lon_deg); !hint.empty())
                    say(hint);
                // LinCov's nominal ascent is written every step: its last point is up to a step's climb
                // below where the flight stopped.
                if (const std::string hint = m_atmosphere.fill_top_hint(last.altitude_m, 1000.0); !hint.empty())
                    say(hint);
            }
            traj = model::to_table(l.nominal.points, {});
            m_nominal_points = l.nominal.points;
            model::ParameterUncertainty pu = m_source.uncertainty();
            const bool any = pu.u || pu.v || pu.t || pu.p;
            if (m_band_draws > 0 && any) {
                pu.draws = m_band_draws;
                pu.seed = m_band_seed;
                const model::SigmaBand band = model::lincov_sigma_band(plan, models, pu);
                for (std::size_t i = 0; i < l.rows.size(); ++i)
                    l.rows[i].sigma_band_m = std::array<double, 4>{band.east_p05_m[i], band.east_p95_m[i],
                                                                   band.north_p05_m[i], band.north_p95_m[i]};
                m_band_note = fmt::format(
                    "5-95% band of sigma from {} draws of R0 and Z within the catalog's 95% "
                    "bootstrap intervals (seed {})",
                    band.draws, pu.seed);
            } else if (m_band_draws > 0) {
                m_band_note = "no parameter band: the error models carry no bootstrap intervals";
            }
            r = model::dispersion_from_rows(std::move(l.rows), m_options, std::move(l.note));
            r.method = "LinCov";
            model::add_gas_mass_mixture(r, simulator, *atmosphere, static_cast<double>(m_launch_s), models, m_lincov,
                                        m_mixture, &plan);
        } else {
            load_models(std::nullopt);
            traj = eq10_trajectory(models);
            if (traj.size() > 0) warn_if_far(traj.lat_deg.front(), traj.lon_deg.front());
            r = model::compute_dispersion(traj, models, m_options);  // kernels -> O(N^2)
        }
        return write_outputs(traj, models, r);
    }

private:
    void warn_if_far(double lat_deg, double lon_deg) const {
        if (const std::string w = m_source.far_site_warning(lat_deg, lon_deg); !w.empty()) say("warning: {}", w);
    }

    model::TrajectoryTable eq10_trajectory(model::PropagationModels& models) const {
        model::TrajectoryTable traj = model::read_trajectory_csv(m_trajectory);
        double gas_mass = m_gas_mass_kg;
        if (!m_balloon.empty()) {
            const model::Balloon balloon = model::load_balloon(m_balloon);
            if (!traj.has_sensitivities()) {
                model::add_analytic_sensitivities(traj, balloon);
                say("{} has no sensitivities: the analytic Eqs. (11-14) from {} are used "
                    "(T_gas {} the trajectory)",
                    m_trajectory, m_balloon, traj.t_gas_k.empty() ? "= T_air: no t_gas_k in" : "from");
            }
            if (gas_mass <= 0.0 && traj.gas_mass_kg.empty()) gas_mass = balloon.gas_mass_kg;
        } else if (!traj.has_sensitivities()) {
            throw DataError(
                fmt::format("{} has no dvz_dp, dvz_dt, dvz_dm columns: give --balloon to compute them", m_trajectory));
        }
        if (gas_mass <= 0.0) {
            if (traj.gas_mass_kg.empty())
                throw UsageError(
                    fmt::format("{} has no gas_mass_kg column: give --gas-mass-kg or --balloon", m_trajectory));
            gas_mass = traj.gas_mass_kg.front();
        }
        models.sigma_gas_mass_kg = gas_mass * m_gas_error_frac / 3.0;
        return traj;
    }

    int write_outputs(const model::TrajectoryTable& traj, const model::PropagationModels& models,
                      const model::DispersionResult& r) const {
        if (!r.note.empty()) say(r.note);
        if (!r.mixture_note.empty()) say(r.mixture_note);
        if (!m_band_note.empty()) say(m_band_note);

        const fs::path out(m_out);
        std::vector<std::string> files{"sigma.csv",      "summary.json", "dispersion.geojson",
                                       "dispersion.kml", "sigma.png",    "dispersion.png"};
        if (m_method == "lincov") files.push_back("trajectory.csv");
        if (!m_force)
            for (const auto& f : files)
                if (fs::exists(out / f))
                    throw DataError(fmt::format("{} exists; use --force to overwrite", (out / f).string()));
        create_output_folder(out);
        write_text(out / "sigma.csv", report::sigma_csv(r));
        nlohmann::ordered_json context;
        context["lead_h"] = m_lead_h;
        context["method"] = m_method;
        if (m_method == "eq10") context["trajectory"] = m_trajectory;
        if (m_method == "lincov") {
            // The nominal ascent LinCov flew, as bdisp predict writes it (bdisp report reads it).
            std::ostringstream csv;
            report::write_trajectory_csv(csv, m_nominal_points, {}, m_launch_s);
            write_text(out / "trajectory.csv", csv.str());
            context["trajectory"] = (out / "trajectory.csv").string();
        }
        if (m_method == "lincov") {
            context["balloon"] = m_balloon;
            context["launch_utc"] = format_iso8601(m_launch_s);
            context["atmosphere"] = m_atmosphere.description();
            context["lincov_step_s"] = m_lincov.step_s;
            context["thermal"] = m_thermal;
        }
        context["models"] = {{"u", {{"r0", models.u.r0}, {"z_m", models.u.z_m}}},
                             {"v", {{"r0", models.v.r0}, {"z_m", models.v.z_m}}},
                             {"t", {{"r0", models.t.r0}, {"z_m", models.t.z_m}}},
                             {"p", {{"r0", models.p.r0}, {"z_m", models.p.z_m}}},
                             {"sigma_gas_mass_kg", models.sigma_gas_mass_kg},
                             {"uv_correlation", models.uv_correlation},
                             {"tp_correlation", models.tp_correlation}};
        context["source"] = m_source.provenance();
        if (!m_band_note.empty()) context["parameter_band"] = m_band_note;
        const nlohmann::ordered_json summary = report::summary_json(r, context);
        write_text(out / "summary.json", summary.dump(2) + "\n");
        // The track's points carry their UTC time (KML gx:Track, GeoJSON times): LinCov flies from
        // --launch; a trajectory CSV says its launch in its time_utc column, when it has one.
        const auto features = report::dispersion_features(
            traj, r, m_method == "lincov" ? std::optional<double>(static_cast<double>(m_launch_s)) : traj.launch_utc_s);
        write_text(out / "dispersion.geojson", report::to_geojson(features));
        write_text(out / "dispersion.kml",
                   report::to_kml(features, fmt::format("bdisp dispersion, lead {} h", m_lead_h)));
        if (!m_no_plots) {
            const std::optional<double> launch =
                m_method == "lincov" ? std::optional<double>(static_cast<double>(m_launch_s)) : traj.launch_utc_s;
            const std::string context = fmt::format(
                "{}lead {:g} h",
                launch ? fmt::format("launch {}, ", format_iso8601(static_cast<UtcSeconds>(*launch))) : "", m_lead_h);
            report::draw_sigma_figure(r, context, out / "sigma.png");
            report::draw_dispersion_map(traj, r, {}, fmt::format("{}: dispersion (P = {:.4g})", context, r.probability),
                                        out / "dispersion.png");
        }
        if (m_format == "json") {
            fmt::print("{}\n", summary.dump(2));
            return 0;
        }
        for (const auto& e : r.ellipses)
            fmt::print(
                "{:>8.0f} m  sigma_E {:>8.0f} m  sigma_N {:>8.0f} m  corr {:+.2f}  {} ellipse {:.0f} x {:.0f} m at "
                "{:.0f} deg\n",
                e.row.altitude_m, e.row.sigma_east_m(), e.row.sigma_north_m(), e.row.correlation(), r.ellipse_kind,
                e.ellipse.semi_major_m, e.ellipse.semi_minor_m, e.ellipse.azimuth_deg);
        for (const auto& e : r.ellipses)
            if (e.mixture)
                fmt::print(
                    "{:>8.0f} m  gas-mass mixture: mean {:+.0f} m east {:+.0f} m north, sigma_E {:.0f} m sigma_N "
                    "{:.0f} m corr {:+.2f}, ellipse {:.0f} x {:.0f} m at {:.0f} deg (k {:.3f}; LinCov's holds "
                    "{:.4f})\n",
                    e.row.altitude_m, e.mixture->mean_east_m, e.mixture->mean_north_m, e.mixture->sigma_east_m(),
                    e.mixture->sigma_north_m(), e.mixture->correlation(), e.mixture->ellipse.semi_major_m,
                    e.mixture->ellipse.semi_minor_m, e.mixture->ellipse.azimuth_deg, e.mixture->ellipse.k,
                    e.mixture->lincov_ellipse_probability);
        return 0;
    }

protected:
    void validate() override {
        check_gas_mass_nodes(m_mixture.nodes, m_mixture.covariance_nodes);
        m_source.validate();
        m_atmosphere.validate();
        if (m_method == "lincov") {
            if (!m_trajectory.empty())
                throw UsageError(
                    "--trajectory goes with --method eq10: --method lincov (the default) re-flies --balloon "
                    "from --launch on the atmosphere (--forecast/--base, --profile or --standard-atmosphere)");
            if (m_balloon.empty() || m_launch.empty())
                throw UsageError(
                    "--method lincov (the default) needs --balloon and --launch (or use --method eq10 with "
                    "--trajectory)");
            if (m_source.empirical())
                throw UsageError(
                    "--covariance empirical is not Gauss-Markov: it goes with --method eq10 (general "
                    "quadrature of C(z1, z2))");
            m_launch_s = parse_time_flag(m_launch, "--launch");
            if (!m_lead_opt && !m_atmosphere.has_forecast())
                throw UsageError(
                    "--lead-h is needed unless --forecast gives the run the launch flies on (the lead is then "
                    "--launch minus its base time)");
        } else if (m_trajectory.empty()) {
            throw UsageError("--method eq10 needs --trajectory");
        } else if (!m_lead_opt) {
            throw UsageError("--method eq10 needs --lead-h (the lead of the forecast the trajectory was flown on)");
        }
        if (m_sigma_multiplier > 0.0)
            m_options.sigma_multiplier = m_sigma_multiplier;
        else if (!(m_probability > 0.0 && m_probability < 1.0))
            throw UsageError(fmt::format("--probability must be in (0, 1), not {}", m_probability));
        m_options.probability = m_probability;
        m_options.ellipse = m_ellipse == "paper" ? model::EllipseKind::paper : model::EllipseKind::covariance;
        m_options.quadrature = m_quadrature == "general" ? model::Quadrature::general : model::Quadrature::recursive;
        if (!m_altitudes.empty())
            m_options.altitudes_m =
                parse_number_list(m_altitudes, "--altitudes-m", 0.0, 60000.0, "an altitude in metres");
    }

private:
    std::string m_trajectory, m_balloon, m_out, m_ellipse = "covariance", m_altitudes, m_quadrature = "recursive";
    std::string m_method = "lincov", m_launch, m_thermal = "full";
    int m_band_draws = 200;
    std::uint64_t m_band_seed = 20101;
    mutable std::string m_band_note;
    std::vector<model::TrajectoryPoint> m_nominal_points;
    UtcSeconds m_launch_s = 0;
    std::optional<double> m_lead_opt;
    double m_lead_h = 0.0, m_probability = 0.997, m_sigma_multiplier = 0.0, m_gas_error_frac = 0.02,
           m_gas_mass_kg = 0.0;
    std::optional<double> m_uv_correlation;
    model::LinCovOptions m_lincov;
    model::GasMassMixtureOptions m_mixture;
    AtmosphereSource m_atmosphere;
    bool m_force = false, m_no_plots = false;
    ProgressFlags m_progress;
    std::string m_format = "table";
    model::DispersionOptions m_options;
    ErrorModelSource m_source;
};

}  // namespace

std::unique_ptr<Command> make_disperse_command() { return std::make_unique<DisperseCommand>(); }

}  // namespace bdisp::tools
