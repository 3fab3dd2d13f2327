#include "tools/cmd_window.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/ascent_simulator.hpp"
#include "model/balloon.hpp"
#include "model/dispersion.hpp"
#include "model/ellipse.hpp"
#include "model/float_dispersion.hpp"
#include "model/float_phase.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/lincov.hpp"
#include "model/target_area.hpp"
#include "report/dispersion_output.hpp"
#include "report/geo_output.hpp"
#include "report/gnuplot.hpp"
#include "tools/atmosphere_source.hpp"
#include "tools/error_model_source.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string_view>
#include <thread>

namespace bdisp::tools {
namespace {

namespace fs = std::filesystem;

void write_text(const fs::path& p, const std::string& s) {
    std::ofstream out(p, std::ios::trunc);
    if (!out || !(out << s)) throw DataError(fmt::format("cannot write {}", p.string()));
}

/// "1h", "30min", "90m", "3600s", "2d" or a plain number of hours -> seconds.
double parse_duration_s(const std::string& text, const std::string& flag) {
    std::size_t used = 0;
    double v = 0.0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        throw UsageError(fmt::format("{} '{}' is not a duration (e.g. 1h, 30min, 900s)", flag, text));
    }
    const std::string unit = text.substr(used);
    double scale = 0.0;
    if (unit.empty() || unit == "h")
        scale = 3600.0;
    else if (unit == "min" || unit == "m")
        scale = 60.0;
    else if (unit == "s")
        scale = 1.0;
    else if (unit == "d")
        scale = 86400.0;
    else
        throw UsageError(fmt::format("{} '{}': the unit must be s, min, h or d", flag, text));
    if (!(v > 0.0) || !std::isfinite(v)) throw UsageError(fmt::format("{} '{}' must be positive", flag, text));
    return v * scale;
}

/// One evaluated moment of one launch: the drop, or one hour of float.
struct WindowRow {
    UtcSeconds launch = 0, base = 0;
    double lead_h = 0.0, models_lead_h = 0.0;
    std::string event;  // "drop" or "float+Nh"
    double time_since_launch_s = 0.0;
    double lat_deg = 0.0, lon_deg = 0.0, altitude_m = 0.0;
    double var_east_m2 = 0.0, var_north_m2 = 0.0, cov_east_north_m2 = 0.0;
    model::Ellipse ellipse;
    std::optional<model::ProbabilityEstimate> p_target;           // the default: the mixture's where there is one
    std::optional<model::ProbabilityEstimate> p_target_gaussian;  // LinCov's single Gaussian at the nominal point
    std::optional<model::MixtureEllipse> mixture;                 // the gas-mass mixture (drop or float row)
    std::string mixture_missing;  // float: why the row has no mixture (its P(target) is the single Gaussian's)
    double mixture_covariance_extrapolated_weight = 0.0;  // float: model::FloatRow::covariance_extrapolated_weight
    // Float: the e-folding times in time of the wind errors used, and where they came from.
    std::optional<double> float_tau_u_h, float_tau_v_h;
    std::string float_tau_source, float_tau_note;
    std::optional<std::pair<double, double>> sigma_zero_entry_cross_m;  // east, north
    double sigma_east_m() const { return std::sqrt(var_east_m2); }
    double sigma_north_m() const { return std::sqrt(var_north_m2); }
    double correlation() const {
        const double d = std::sqrt(var_east_m2 * var_north_m2);
        return d > 0.0 ? cov_east_north_m2 / d : 0.0;
    }
};

/// One launch of the window: its nominal track and the rows evaluated on it.
struct LaunchResult {
    UtcSeconds launch = 0;
    std::vector<model::TrajectoryPoint> track;  // ascent, then float drift
    std::vector<WindowRow> rows;
    std::string note;
    std::optional<model::FloatState> float_entry;  // cov(E, N, du, dv) at float entry
    std::string float_end;  // why it has fewer float rows than --float-hours (model::FloatDispersion::drift_end)
};

class WindowCommand final : public Command {
public:
    WindowCommand()
        : Command("window", "launch-window sweep: dispersion and target probability for every launch time") {
        m_app.description(
            "Flies the balloon from every launch time of [--from, --to] every --every through the forecast\n"
            "(each launch on the latest run issued before it), propagates the stored error models of the\n"
            "nearest stored lead by linear covariance analysis, and reports the dispersion at the drop\n"
            "altitude or at each hour of float, with the probability of being inside --target.\n"
            "See docs/planning.md.");
        m_app.add_option("--forecast", m_forecast, "forecast GRIB files or directories")->required()->expected(1, -1);
        m_app.add_option("--balloon", m_balloon, "balloon description (JSON)")->required();
        m_source.add_options(m_app, false);
        m_app.add_option("--from", m_from, "first launch time, ISO 8601 UTC")->required();
        m_app.add_option("--to", m_to, "last launch time, ISO 8601 UTC")->required();
        m_app.add_option("--every", m_every, "launch every this long: 1h, 30min, 900s, 1d")->capture_default_str();
        auto* drop = m_app
                         .add_option("--drop-altitude-m,--drop-altitude", m_drop_altitude_m,
                                     "evaluate where the ascent reaches this altitude, m above sea level")
                         ->check(number_range(100.0, 60000.0));
        auto* flt = m_app
                        .add_option("--float-hours", m_float_hours,
                                    "evaluate at every hour of this many hours of float after the ascent, h")
                        ->check(number_range(1, 240));
        drop->excludes(flt);
        m_app
            .add_option("--float-tau-h", m_float_tau_h,
                        "e-folding time of the wind error at the float altitude, h (Gauss-Markov in time); "
                        "default: the catalog's temporal statistic of the launch's models lead")
            ->check(number_range(0.1, 1e6));
        m_app.add_option("--target", m_target, "target area: GeoJSON Polygon or MultiPolygon (holes allowed)");
        m_app.add_option("--probability", m_probability, "probability the ellipses hold, in (0, 1)")
            ->check(open_number_range(0.0, 1.0))
            ->capture_default_str();
        m_app.add_option("--gas-mass-error", m_gas_error_frac, "maximum (3 sigma) relative gas-mass error, fraction")
            ->check(number_range(0.0, 0.5))
            ->capture_default_str();
        add_gas_mass_nodes_option(m_app, m_mixture.nodes, m_mixture.covariance_nodes);
        m_app.add_option("--thermal", m_thermal, "thermal model: full, adiabatic or off")
            ->check(CLI::IsMember({"full", "adiabatic", "off"}))
            ->capture_default_str();
        // The gas-mass mixture's slowest node (3.3% less gas) flies up to 1.5 times as long as the nominal at
        // night: the demo window's night nodes leave +-3 deg (what predict decodes by default), not +-6 deg, whose
        // decode costs 0.13 s CPU more for the 48 launches (docs/planning.md, "Runs and leads").
        m_area.half_width_deg = 6.0;
        m_area_option =
            m_app
                .add_option("--area-deg", m_area.half_width_deg,
                            "half-width of the forecast area decoded around the launch site, degrees of latitude; "
                            "without it, a window in which a flight leaves the area is decoded again over twice "
                            "the half-width")
                ->check(number_range(0.1, 30.0))
                ->capture_default_str();
        m_app
            .add_option("--area-spacing-deg", m_area.spacing_deg, "spacing of the decoded lattice, degrees of latitude")
            ->check(number_range(0.01, 5.0))
            ->capture_default_str();
        add_isolation_options(m_app, m_decode_timeout_s, m_no_isolation, "the command");
        add_member_option(m_app, m_member);
        m_top_fill.add_option(m_app);
        m_app
            .add_option("--threads", m_threads,
                        "launches computed at once (1..64); the results are the same on any number")
            ->check(number_range(1, 64))
            ->capture_default_str();
        m_app.add_option("--format", m_format, "stdout: table or json")
            ->check(CLI::IsMember({"table", "json"}))
            ->capture_default_str();
        m_app.add_option("--out", m_out, "output directory")->required();
        m_app.add_flag("--force", m_force, "overwrite the outputs in --out");
        m_app.add_flag("--no-plots", m_no_plots, "skip window.png");
        m_progress.add_options(m_app);
    }

protected:
    void validate() override {
        check_gas_mass_nodes(m_mixture.nodes, m_mixture.covariance_nodes);
        m_source.validate();
        m_from_s = parse_time_flag(m_from, "--from");
        m_to_s = parse_time_flag(m_to, "--to");
        if (m_to_s < m_from_s) throw UsageError("--to is before --from");
        m_every_s = parse_duration_s(m_every, "--every");
        if (!m_drop_altitude_m && !m_float_hours) throw UsageError("give --drop-altitude-m H or --float-hours N");
        if (m_float_hours && !m_float_tau_h && !m_source.from_catalog())
            throw UsageError(
                "--float-hours with --models FILE needs --float-tau-h (the e-folding time of the wind error at "
                "float): a models file holds no temporal statistic; a catalog of bdisp stats does");
        if (!(m_probability > 0.0 && m_probability < 1.0)) throw UsageError("--probability must be in (0, 1)");
        const double n = std::floor(static_cast<double>(m_to_s - m_from_s) / m_every_s) + 1.0;
        if (n > 1000.0) throw UsageError(fmt::format("the window holds {:.0f} launches; at most 1000", n));
    }

public:
    int run() override {
        const fs::path out(m_out);
        const std::vector<std::string> files{"window.csv", "window.json", "window.geojson", "window.kml", "window.png"};
        if (!m_force)
            for (const auto& f : files)
                if (fs::exists(out / f))
                    throw DataError(fmt::format("{} exists; use --force to overwrite", (out / f).string()));
        const model::Balloon balloon = model::load_balloon(m_balloon);
        std::optional<model::TargetArea> target;
        if (!m_target.empty()) target = model::read_target_area(m_target);
        const std::vector<double> stored = m_source.stored_leads();
        // Folders are walked for their GRIB files once; what else they hold is named on stderr.
        std::vector<std::string> notes;
        m_files = forecast::forecast_files(std::vector<fs::path>(m_forecast.begin(), m_forecast.end()), &notes);
        m_decoding = forecast_decoding(m_decode_timeout_s, m_no_isolation, m_member);  // one pool for every run decoded
        for (const auto& n : notes) say(n);

        std::vector<UtcSeconds> launches;
        for (double t = static_cast<double>(m_from_s); t <= static_cast<double>(m_to_s) + 1e-6; t += m_every_s)
            launches.push_back(static_cast<UtcSeconds>(std::llround(t)));
        const std::size_t n = launches.size();
        std::vector<std::optional<LaunchResult>> flown(n);
        std::vector<std::string> why(n);
        // Without --area-deg the decoded area holds every flight, the gas-mass mixture's nodes included (the
        // node with 3.3% less gas flies 1.5 times as long at night): a window in which a flight leaves it is
        // decoded again over twice the area and flown again whole (docs/planning.md, "Runs and leads").
        while (true) {
            decode_and_assemble(balloon);
            sweep(balloon, launches, target, stored, flown, why);
            const auto left = [](const std::string& s) { return s.find(leaves_area) != std::string::npos; };
            bool any = false;
            for (std::size_t i = 0; i < n; ++i) any = any || left(why[i]) || (flown[i] && left(flown[i]->note));
            if (!any || m_area_option->count() > 0 || !(m_area.half_width_deg < 30.0)) break;
            // A regional forecast whose grid ends inside the decoded area on every side holds nothing more
            // in a wider decode: flying the window again would only fail again.
            bool grows = false;
            for (const UtcSeconds run : m_set->runs())
                grows = grows || forecast::lattice_data(m_set->lattice(run)).reaches_edge();
            if (!grows) {
                say("a flight of the window leaves the forecast files' grid, which ends inside the decoded area "
                    "(+-{:g} deg around the site) on every side: a wider decode holds no more of it",
                    m_area.half_width_deg);
                break;
            }
            const double wider = std::min(30.0, 2.0 * m_area.half_width_deg);
            say("a flight of the window leaves the decoded area (+-{:g} deg around the site): decoding +-{:g} deg and "
                "flying the window again (--area-deg chooses)",
                m_area.half_width_deg, wider);
            m_area.half_width_deg = wider;
        }
        std::vector<LaunchResult> results;
        std::vector<std::string> failed;
        for (std::size_t i = 0; i < n; ++i) {
            if (flown[i])
                results.push_back(std::move(*flown[i]));
            else
                failed.push_back(fmt::format("{}: {}", format_iso8601(launches[i]), why[i]));
        }
        for (const auto& f : failed) say("launch {}", f);
        for (const auto& r : results)
            if (!r.float_end.empty()) say("launch {}: {}", format_iso8601(r.launch), r.float_end);
        if (results.empty()) throw DataError("no launch of the window could be evaluated");

        fs::create_directories(out);
        // The KML (about 5 MB for 48 launches) is formatted on a second thread beside the other files.
        const nlohmann::ordered_json summary = json(results, failed);
        const auto features = geo_features(results, target);
        std::string kml;
        std::exception_ptr kml_failed;
        const auto format_kml = [&] {
            try {
                kml = report::to_kml(features, "bdisp launch window");
            } catch (...) {
                kml_failed = std::current_exception();
            }
        };
        {
            std::jthread beside;
            if (m_threads > 1) beside = std::jthread(format_kml);
            write_text(out / "window.csv", csv(results));
            write_text(out / "window.json", summary.dump(2) + "\n");
            write_text(out / "window.geojson", report::to_geojson(features));
            if (!m_no_plots) draw(results, target, out / "window.png");
        }
        if (m_threads <= 1) format_kml();
        if (kml_failed) std::rethrow_exception(kml_failed);
        write_text(out / "window.kml", kml);
        if (m_format == "json")
            fmt::print("{}\n", summary.dump(2));
        else
            print_table(results);
        return failed.empty() ? 0 : 1;
    }

private:
    /// What AreaAtmosphereField's DataError says when a flight leaves the decoded lattice.
    static constexpr std::string_view leaves_area = "leaves the forecast area";

    /// Flies every launch on the decoded window m_set: `flown[i]` its result, or nullopt and `why[i]` the
    /// reason.
    void sweep(const model::Balloon& balloon, const std::vector<UtcSeconds>& launches,
               const std::optional<model::TargetArea>& target, const std::vector<double>& stored,
               std::vector<std::optional<LaunchResult>>& flown, std::vector<std::string>& why) {
        // What each launch flies on (run, field, lead, error models, tau), in order on this thread (the
        // catalog's reads and the fields' construction); then the ascents, LinCov and the gas-mass mixture
        // of the launches on --threads workers, each launch computed whole by one of them, so the results
        // are the same on any number of threads.
        const std::size_t n = launches.size();
        std::vector<std::optional<LaunchInputs>> inputs(n);
        std::fill(flown.begin(), flown.end(), std::nullopt);
        std::fill(why.begin(), why.end(), std::string());
        for (std::size_t i = 0; i < n; ++i) {
            try {
                inputs[i] = prepare(balloon, launches[i], stored);
            } catch (const DataError& e) {
                why[i] = e.what();
            }
        }
        ProgressLine line("window", m_progress.enabled());
        std::vector<double> top_m(n, 0.0);  // the top of each launch's ascent, for TopFill::hint
        std::vector<std::exception_ptr> crashed(n);
        std::atomic<std::size_t> next{0}, done{0};
        const auto worker = [&] {
            for (std::size_t i = next++; i < n; i = next++) {
                if (!inputs[i]) continue;
                try {
                    flown[i] = fly(balloon, *inputs[i], target, top_m[i]);
                } catch (const DataError& e) {
                    why[i] = e.what();
                    if (const std::string hint = m_top_fill.hint(top_m[i], 1000.0); !hint.empty())
                        why[i] += ": " + hint;
                } catch (...) {
                    crashed[i] = std::current_exception();
                }
                if (line.enabled()) line.count(static_cast<long>(++done), static_cast<long>(n), "launches");
            }
        };
        {
            std::vector<std::jthread> pool;
            for (int t = 1; t < std::min<int>(m_threads, static_cast<int>(n)); ++t) pool.emplace_back(worker);
            worker();
        }
        line.finish();
        for (const auto& c : crashed)
            if (c) std::rethrow_exception(c);
    }

    /// The forecast runs of the whole window, decoded once (forecast::decode_forecast_lattices: the latest
    /// run issued at or before the first launch and every later one up to the last). A run issued at the
    /// first launch has no step 0 in a forecast archive, so that floor run may not cover it: then the
    /// window is decoded again from the run before it (docs/planning.md, "Runs and leads").
    void decode_window(const model::Balloon& balloon) {
        const auto decode = [&](UtcSeconds first) {
            return std::make_unique<forecast::ForecastLatticeSet>(forecast::decode_forecast_lattices(
                m_files, balloon.launch_lat_deg, balloon.launch_lon_deg, first, m_to_s, balloon.launch_altitude_m,
                std::nullopt, m_area, m_decoding));
        };
        m_fields.clear();  // the fields of an earlier, narrower decode
        m_set = decode(m_from_s);
        const std::vector<UtcSeconds> runs = m_set->runs();
        if (runs.empty() || covers(m_set->lattice(runs.front()), m_from_s)) return;
        const std::vector<UtcSeconds>& others = m_set->lattice(runs.front()).other_runs;
        const auto before = std::lower_bound(others.begin(), others.end(), runs.front());
        if (before != others.begin()) m_set = decode(*std::prev(before));
    }

    /// decode_window's runs with their profiles assembled, each by one of --threads threads.
    void decode_and_assemble(const model::Balloon& balloon) {
        decode_window(balloon);
        m_set->assemble_all(m_threads);
    }

    /// The field of the latest decoded run issued at or before `launch` whose steps cover it, built
    /// once per run and shared by every launch that takes it; `base` gets the run.
    const forecast::AreaAtmosphereField& field_for(UtcSeconds launch, UtcSeconds& base) {
        const std::vector<UtcSeconds> runs = m_set->runs();
        std::string why;  // of the latest run at or before the launch, when it does not cover it
        for (auto r = runs.rbegin(); r != runs.rend(); ++r) {
            if (*r > launch) continue;
            const forecast::ForecastLattice& l = m_set->lattice(*r);
            if (!covers(l, launch)) {
                if (why.empty())
                    why = fmt::format(
                        "the steps of the forecast run {} do not cover the launch (nor do those of the "
                        "runs before it)",
                        format_iso8601(*r));
                continue;
            }
            auto it = m_fields.find(*r);
            if (it == m_fields.end()) {
                forecast::ForecastLattice lattice = l;
                m_top_fill.apply(lattice, "window", m_atmosphere);
                it = m_fields.emplace(*r, std::make_unique<forecast::AreaAtmosphereField>(std::move(lattice))).first;
            }
            base = *r;
            return *it->second;
        }
        if (why.empty()) why = "no forecast run in --forecast is issued at or before the launch";
        throw DataError(why + " (runs decoded: " + runs_text(runs) + ")");
    }

    static std::string runs_text(const std::vector<UtcSeconds>& runs) {
        std::string s;
        for (const UtcSeconds r : runs) s += (s.empty() ? "" : ", ") + format_iso8601(r);
        return s.empty() ? "none" : s;
    }

    /// True when the lattice's steps reach from the launch to at least its first step (the
    /// loader's own rule: the launch within 3 h of the steps' span).
    static bool covers(const forecast::ForecastLattice& l, UtcSeconds launch) {
        for (const auto& site : l.sites) {
            if (site.empty()) continue;
            const UtcSeconds first = site.front().key.valid_time(), last = site.back().key.valid_time();
            return launch + 3 * 3600 >= first && launch <= last + 3 * 3600;
        }
        return false;
    }

    /// Everything one launch flies on, read in order before the launches are computed.
    struct LaunchInputs {
        UtcSeconds launch = 0, base = 0;
        const forecast::AreaAtmosphereField* field = nullptr;
        double lead_h = 0.0, models_lead = 0.0;
        model::PropagationModels models;
        ErrorModelSource::WindTau tau;  // float only
        std::string tau_source;
    };

    LaunchInputs prepare(const model::Balloon& balloon, UtcSeconds launch, const std::vector<double>& stored) {
        LaunchInputs in;
        in.launch = launch;
        in.field = &field_for(launch, in.base);
        in.lead_h = static_cast<double>(launch - in.base) / 3600.0;
        in.models_lead = nearest_lead(stored, in.lead_h);
        auto cached = m_models.find(in.models_lead);
        if (cached == m_models.end()) cached = m_models.emplace(in.models_lead, m_source.load(in.models_lead)).first;
        in.models = cached->second;
        if (!m_far_site_warned) {  // one launch site for the whole window: said once
            m_far_site_warned = true;
            if (const std::string w = m_source.far_site_warning(balloon.launch_lat_deg, balloon.launch_lon_deg);
                !w.empty())
                say("warning: {}", w);
        }
        in.models.sigma_gas_mass_kg = balloon.gas_mass_kg * m_gas_error_frac / 3.0;
        if (m_float_hours) {
            in.tau_source = "--float-tau-h";
            if (m_float_tau_h) {
                in.tau.tau_u_h = in.tau.tau_v_h = *m_float_tau_h;
                in.tau.source = fmt::format("--float-tau-h {:g}", *m_float_tau_h);
            } else {
                try {
                    in.tau = m_source.wind_tau(in.models_lead);
                } catch (const DataError& e) {
                    throw DataError(fmt::format("{}; give --float-tau-h", e.what()));
                }
                in.tau_source = "catalog";
            }
        }
        return in;
    }

    /// One launch's ascent, dispersion and rows (thread-safe: reads the command's options only);
    /// `top_m` gets the top of the ascent once it is flown (for the --fill-top hint of a failure).
    LaunchResult fly(const model::Balloon& balloon, const LaunchInputs& in,
                     const std::optional<model::TargetArea>& target, double& top_m) const {
        const UtcSeconds launch = in.launch, base = in.base;
        const forecast::AreaAtmosphereField& field = *in.field;
        const double lead_h = in.lead_h, models_lead = in.models_lead;
        const model::PropagationModels& models = in.models;
        model::SimulationOptions so;
        so.thermal = model::parse_thermal_mode(m_thermal);
        const model::AscentSimulator simulator(balloon, so);
        const model::LinCovPlan plan(simulator, field, static_cast<double>(launch), m_lincov);
        // The nominal ascent is written every step_s, so its last point of a flight stopped by the
        // profiles' top is up to a step's climb below the top.
        if (const model::Trajectory& t = plan.nominal(); !t.points.empty() && !t.complete)
            top_m = t.points.back().altitude_m;

        LaunchResult res;
        res.launch = launch;
        const double k = model::ellipse_scale_for_probability(m_probability);
        const auto make_row = [&](const std::string& event, double t_s, double lat, double lon, double alt, double ve,
                                  double vn, double c) {
            WindowRow w;
            w.launch = launch;
            w.base = base;
            w.lead_h = lead_h;
            w.models_lead_h = models_lead;
            w.event = event;
            w.time_since_launch_s = t_s;
            w.lat_deg = lat;
            w.lon_deg = lon;
            w.altitude_m = alt;
            w.var_east_m2 = ve;
            w.var_north_m2 = vn;
            w.cov_east_north_m2 = c;
            w.ellipse = model::covariance_ellipse(ve, vn, c, k);
            if (target) w.p_target = w.p_target_gaussian = model::probability_inside(*target, lat, lon, alt, ve, vn, c);
            return w;
        };
        if (m_drop_altitude_m) {
            model::LinCovResult l = plan.propagate(models);
            if (l.rows.size() < 2) throw DataError("the ascent is too short for a dispersion");
            res.track = l.nominal.points;
            res.note = l.note;
            model::DispersionOptions o;
            o.probability = m_probability;
            o.altitudes_m = {*m_drop_altitude_m};
            model::DispersionResult r = model::dispersion_from_rows(std::move(l.rows), o, l.note);
            r.method = "LinCov";
            // The gas-mass mixture, as `bdisp disperse` computes it by default: P(target) of its nodes.
            model::add_gas_mass_mixture(r, simulator, field, static_cast<double>(launch), models, m_lincov, m_mixture,
                                        &plan);
            if (!r.mixture_note.empty()) res.note += (res.note.empty() ? "" : "; ") + r.mixture_note;
            const model::EllipseAtAltitude& e = r.ellipses.front();
            const model::DispersionRow& d = e.row;
            res.rows.push_back(make_row("drop", d.time_s, d.lat_deg, d.lon_deg, d.altitude_m, d.terms.var_east_m2(),
                                        d.terms.var_north_m2(), d.terms.cov_east_north_m2()));
            WindowRow& w = res.rows.back();
            w.mixture = e.mixture;
            if (target && e.mixture)
                w.p_target = model::mixture_probability_inside(*target, *e.mixture, d.lat_deg, d.lon_deg, d.altitude_m);
            return res;
        }
        // Float (docs/planning.md, "Float phase"): the single Gaussian and the gas-mass mixture carried through the
        // float at every hour (model::float_dispersion).
        const ErrorModelSource::WindTau& tau = in.tau;
        const model::FloatErrorModel fm = float_error_model(models, tau);
        model::FloatDispersionOptions fo;
        fo.float_hours = *m_float_hours;
        fo.probability = m_probability;
        fo.lincov = m_lincov;
        fo.mixture = m_mixture;
        const model::FloatDispersion f =
            model::float_dispersion(simulator, field, static_cast<double>(launch), models, fm, fo, &plan);
        res.track = f.ascent.points;
        res.note = f.note;
        if (!f.mixture_note.empty()) res.note += (res.note.empty() ? "" : "; ") + f.mixture_note;
        if (!f.drift_end.empty()) res.note += (res.note.empty() ? "" : "; ") + f.drift_end;
        res.float_end = f.drift_end;
        res.float_entry = f.entry;
        for (std::size_t h = 0; h < f.rows.size(); ++h) {
            const model::FloatRow& r = f.rows[h];
            const auto& q = r.point;
            res.rows.push_back(make_row(fmt::format("float+{}h", h + 1), q.time_s, q.lat_deg, q.lon_deg, q.altitude_m,
                                        r.cov_m2(0, 0), r.cov_m2(1, 1), r.cov_m2(0, 1)));
            WindowRow& w = res.rows.back();
            w.float_tau_u_h = tau.tau_u_h;
            w.float_tau_v_h = tau.tau_v_h;
            w.float_tau_source = in.tau_source;
            w.float_tau_note = tau.source;
            w.sigma_zero_entry_cross_m = {r.sigma_east_zero_entry_cross_m, r.sigma_north_zero_entry_cross_m};
            w.mixture = r.mixture;
            w.mixture_missing = r.mixture_missing;
            w.mixture_covariance_extrapolated_weight = r.covariance_extrapolated_weight;
            if (target && r.mixture)
                w.p_target = model::mixture_probability_inside(*target, *r.mixture, q.lat_deg, q.lon_deg, q.altitude_m);
        }
        res.track.insert(res.track.end(), f.drift.begin(), f.drift.end());
        return res;
    }

    /// True when the row's default P(target) and ellipse are the gas-mass mixture's (nodes flown, components
    /// made); else LinCov's single Gaussian at the nominal point.
    static bool has_mixture(const WindowRow& w) {
        return w.mixture && w.mixture->n_nodes > 0 && !w.mixture->components.empty();
    }

    static std::string p_target_method(const WindowRow& w) {
        if (!w.p_target) return "";
        return has_mixture(w) ? "mixture" : "gaussian";
    }

    std::string csv(const std::vector<LaunchResult>& results) const {
        std::ostringstream s;
        s << "launch_utc,base_utc,lead_h,models_lead_h,event,time_utc,lat_deg,lon_deg,altitude_m,sigma_east_m,"
             "sigma_north_m,correlation,semi_major_m,semi_minor_m,azimuth_deg,p_target,p_target_error,"
             "p_target_method,p_target_gaussian,p_target_gaussian_error,mixture_mean_east_m,mixture_mean_north_m,"
             "float_tau_u_h,float_tau_v_h,float_tau_source\n";
        for (const auto& r : results)
            for (const auto& w : r.rows)
                s << fmt::format(
                    "{},{},{:.3f},{:.3f},{},{},{:.6f},{:.6f},{:.1f},{:.1f},{:.1f},{:.4f},{:.1f},{:.1f},{:.2f},{},{},{},"
                    "{},"
                    "{},{},{},{},{},{}\n",
                    format_iso8601(w.launch), format_iso8601(w.base), w.lead_h, w.models_lead_h, w.event,
                    format_iso8601(w.launch + static_cast<UtcSeconds>(std::llround(w.time_since_launch_s))), w.lat_deg,
                    w.lon_deg, w.altitude_m, w.sigma_east_m(), w.sigma_north_m(), w.correlation(),
                    w.ellipse.semi_major_m, w.ellipse.semi_minor_m, w.ellipse.azimuth_deg,
                    w.p_target ? fmt::format("{:.6g}", w.p_target->probability) : "",
                    w.p_target ? fmt::format("{:.2g}", w.p_target->error_bound) : "", p_target_method(w),
                    w.p_target_gaussian ? fmt::format("{:.6g}", w.p_target_gaussian->probability) : "",
                    w.p_target_gaussian ? fmt::format("{:.2g}", w.p_target_gaussian->error_bound) : "",
                    w.mixture ? fmt::format("{:.1f}", w.mixture->mean_east_m) : "",
                    w.mixture ? fmt::format("{:.1f}", w.mixture->mean_north_m) : "",
                    w.float_tau_u_h ? fmt::format("{:.6g}", *w.float_tau_u_h) : "",
                    w.float_tau_v_h ? fmt::format("{:.6g}", *w.float_tau_v_h) : "", w.float_tau_source);
        return s.str();
    }

    nlohmann::ordered_json json(const std::vector<LaunchResult>& results,
                                const std::vector<std::string>& failed) const {
        nlohmann::ordered_json j;
        j["method"] = "LinCov";
        j["atmosphere"] = "forecast runs interpolated horizontally" + m_atmosphere;
        j["probability"] = m_probability;
        j["models_lead_rule"] =
            "the stored lead nearest to each launch's lead (launch - base); of two equally near, the longer";
        if (m_float_hours) {
            j["float_hours"] = *m_float_hours;
            if (m_float_tau_h) j["float_tau_h"] = *m_float_tau_h;
            j["float_tau_rule"] =
                m_float_tau_h ? "--float-tau-h for u and v"
                              : "the catalog's current temporal statistic (tau per variable, pooled over the stats "
                                "run's altitudes) of each launch's models lead";
            j["float_note"] =
                "wind error at the float altitude Gauss-Markov in time (docs/planning.md), started from LinCov's "
                "covariance of (E, N, du, dv) at the end of the ascent (float_entry_corr); gas_mass_mixture: the "
                "gas-mass nodes each flown to its own float, their own entry states carried to the row's time; "
                "sigma_*_zero_entry_cross_m: the same with the entry's position-wind covariance taken as 0";
        } else {
            j["drop_altitude_m"] = *m_drop_altitude_m;
        }
        if (!m_target.empty()) {
            j["target"] = m_target;
            j["p_target_rule"] =
                "p_target: the gas-mass mixture's (the sum over its components of weight x the component's "
                "Gaussian integrated over the area; p_target_method 'mixture'), at the drop and at each hour of "
                "float (the mixture carried through the float); where a row has none (gas_mass_mixture_missing says "
                "why) LinCov's single Gaussian ('gaussian'); p_target_gaussian: LinCov's single Gaussian centred at "
                "the nominal point";
        }
        nlohmann::ordered_json launches = nlohmann::ordered_json::array();
        for (const auto& r : results)
            for (const auto& w : r.rows) {
                nlohmann::ordered_json e;
                e["launch_utc"] = format_iso8601(w.launch);
                e["base_utc"] = format_iso8601(w.base);
                e["lead_h"] = w.lead_h;
                e["models_lead_h"] = w.models_lead_h;
                e["event"] = w.event;
                e["time_utc"] = format_iso8601(w.launch + static_cast<UtcSeconds>(std::llround(w.time_since_launch_s)));
                e["lat_deg"] = w.lat_deg;
                e["lon_deg"] = w.lon_deg;
                e["altitude_m"] = w.altitude_m;
                e["sigma_east_m"] = w.sigma_east_m();
                e["sigma_north_m"] = w.sigma_north_m();
                e["correlation"] = w.correlation();
                e["ellipse"] = {{"semi_major_m", w.ellipse.semi_major_m},
                                {"semi_minor_m", w.ellipse.semi_minor_m},
                                {"azimuth_deg", w.ellipse.azimuth_deg}};
                if (w.p_target) {
                    e["p_target"] = w.p_target->probability;
                    e["p_target_error_bound"] = w.p_target->error_bound;
                    e["p_target_method"] = p_target_method(w);
                    e["p_target_gaussian"] = w.p_target_gaussian->probability;
                    e["p_target_gaussian_error_bound"] = w.p_target_gaussian->error_bound;
                }
                if (w.mixture) e["gas_mass_mixture"] = report::mixture_json(*w.mixture);
                if (!w.mixture_missing.empty()) e["gas_mass_mixture_missing"] = w.mixture_missing;
                if (w.mixture_covariance_extrapolated_weight > 0.0)
                    e["gas_mass_mixture_covariance_extrapolated_weight"] = w.mixture_covariance_extrapolated_weight;
                if (w.float_tau_u_h) {
                    e["float_tau_u_h"] = *w.float_tau_u_h;
                    e["float_tau_v_h"] = *w.float_tau_v_h;
                    e["float_tau_source"] = w.float_tau_source;
                    e["float_tau_note"] = w.float_tau_note;
                }
                if (w.sigma_zero_entry_cross_m) {
                    e["sigma_east_zero_entry_cross_m"] = w.sigma_zero_entry_cross_m->first;
                    e["sigma_north_zero_entry_cross_m"] = w.sigma_zero_entry_cross_m->second;
                }
                if (r.float_entry) {
                    const model::FloatState& f = *r.float_entry;
                    const auto corr = [&](int i, int k) {
                        const double d = std::sqrt(f(i, i) * f(k, k));
                        return d > 0.0 ? f(i, k) / d : 0.0;
                    };
                    e["float_entry_corr"] = {{"east_du", corr(0, 2)},
                                             {"east_dv", corr(0, 3)},
                                             {"north_du", corr(1, 2)},
                                             {"north_dv", corr(1, 3)}};
                }
                if (!r.note.empty()) e["note"] = r.note;
                launches.push_back(e);
            }
        j["launches"] = launches;
        j["failed"] = failed;
        return j;
    }

    std::vector<report::GeoFeature> geo_features(const std::vector<LaunchResult>& results,
                                                 const std::optional<model::TargetArea>& target) const {
        std::vector<report::GeoFeature> f;
        if (target)
            for (const auto& poly : target->polygons)
                for (std::size_t r = 0; r < poly.rings.size(); ++r) {
                    report::GeoFeature g;
                    g.kind = report::GeoFeature::Kind::polygon;
                    g.name = r == 0 ? "target" : "target hole";
                    for (std::size_t i = 0; i + 1 < poly.rings[r].size(); ++i)
                        g.points.push_back({poly.rings[r][i].lat_deg, poly.rings[r][i].lon_deg, 0.0});
                    f.push_back(std::move(g));
                }
        for (const auto& r : results) {
            const std::string when = format_iso8601(r.launch);
            report::GeoFeature track;
            track.name = "track " + when;
            for (const auto& p : r.track) {
                track.points.push_back({p.lat_deg, p.lon_deg, p.altitude_m});
                track.times_utc_s.push_back(static_cast<double>(r.launch) + p.time_s);  // GeoJSON times, KML gx:Track
            }
            track.properties["launch_utc"] = when;
            f.push_back(std::move(track));
            for (const auto& w : r.rows) {
                report::GeoFeature pt;
                pt.kind = report::GeoFeature::Kind::point;
                pt.name = fmt::format("{} {}", w.event, when);
                pt.points.push_back({w.lat_deg, w.lon_deg, w.altitude_m});
                pt.properties["launch_utc"] = when;
                pt.properties["event"] = w.event;
                if (w.p_target) pt.properties["p_target"] = w.p_target->probability;
                f.push_back(pt);
                // LinCov's single Gaussian at the nominal point; then, where the row has one, the gas-mass mixture's
                // ellipse about its mean: the one whose P(target) the row reports (docs/planning.md).
                report::GeoFeature e;
                e.kind = report::GeoFeature::Kind::polygon;
                e.name =
                    fmt::format("single Gaussian (LinCov) ellipse {} {} (P = {:.4g})", w.event, when, m_probability);
                e.points = report::ellipse_ring(w.ellipse, w.lat_deg, w.lon_deg, w.altitude_m);
                // p_target only where this is the row's default (no mixture); p_target_gaussian always.
                e.properties = {{"launch_utc", when}, {"event", w.event}};
                if (w.p_target && !has_mixture(w)) e.properties["p_target"] = w.p_target->probability;
                if (w.p_target_gaussian) e.properties["p_target_gaussian"] = w.p_target_gaussian->probability;
                e.properties["ellipse_kind"] = "single Gaussian (LinCov)";
                e.properties["probability"] = m_probability;
                e.properties["semi_major_m"] = w.ellipse.semi_major_m;
                e.properties["semi_minor_m"] = w.ellipse.semi_minor_m;
                e.properties["azimuth_deg"] = w.ellipse.azimuth_deg;
                f.push_back(std::move(e));
                if (!has_mixture(w)) continue;
                report::GeoFeature mix = report::mixture_ellipse_feature(
                    *w.mixture, w.lat_deg, w.lon_deg, w.altitude_m,
                    fmt::format("gas-mass mixture ellipse {} {} (P = {:.4g})", w.event, when, w.mixture->probability));
                mix.properties["launch_utc"] = when;
                mix.properties["event"] = w.event;
                if (w.p_target) mix.properties["p_target"] = w.p_target->probability;
                f.push_back(std::move(mix));
            }
        }
        return f;
    }

    void draw(const std::vector<LaunchResult>& results, const std::optional<model::TargetArea>& target,
              const fs::path& out) const {
        // Panel 1: sigma (and P(target)) against launch time; panel 2: every ellipse on one map
        // in km from the target's first vertex (or the launch site).
        report::Figure sig;
        sig.title = "dispersion against launch time";
        sig.x_label = fmt::format("launch time (h after {})", m_from);
        sig.y_label = target ? "sigma (km); P(target) x 100" : "sigma (km)";
        report::Series se{"sigma east", {}, {}, "linespoints", "pt 7 ps 0.6"};
        report::Series sn{"sigma north", {}, {}, "linespoints", "pt 5 ps 0.6"};
        report::Series pt{"P(target) x 100", {}, {}, "linespoints", "pt 9 ps 0.8 lw 2"};
        const bool per_hour = m_float_hours.has_value();
        // The drop, or the last hour of float: of the launches that have every hour asked (a launch whose drift
        // left the forecast earlier has fewer rows and is left off the charts, as the title says), or, where none
        // has, of each launch's last hour.
        const auto full = [&](const LaunchResult& r) {
            return !per_hour || r.rows.size() >= static_cast<std::size_t>(*m_float_hours);
        };
        const long n_full = std::count_if(results.begin(), results.end(), full);
        const auto shown = [&](const LaunchResult& r) { return n_full == 0 || full(r); };
        for (const auto& r : results) {
            if (!shown(r)) continue;
            const WindowRow& w = r.rows.back();
            const double x = static_cast<double>(r.launch - m_from_s) / 3600.0;
            se.x.push_back(x);
            se.y.push_back(w.sigma_east_m() / 1000.0);
            sn.x.push_back(x);
            sn.y.push_back(w.sigma_north_m() / 1000.0);
            if (w.p_target) {
                pt.x.push_back(x);
                pt.y.push_back(100.0 * w.p_target->probability);
            }
        }
        if (per_hour && n_full > 0) sig.title += fmt::format(" (after {} h of float)", *m_float_hours);
        if (per_hour && n_full == 0) sig.title += " (after the last hour of float each launch has)";
        if (const auto n_short = static_cast<long>(results.size()) - n_full; per_hour && n_full > 0 && n_short > 0)
            sig.title += fmt::format("; {} launch(es) whose drift left the forecast earlier not shown", n_short);
        if (se.x.size() == 1) sig.extra_commands.push_back(fmt::format("set xrange [{}:{}]", se.x[0] - 1, se.x[0] + 1));
        sig.series = {se, sn};
        if (!pt.x.empty()) sig.series.push_back(pt);

        report::Figure map;
        map.title = fmt::format("ellipses (P = {:.4g}) of every launch", m_probability);
        map.x_label = "east (km)";
        map.y_label = "north (km)";
        map.equal_axes = true;
        double lat0 = results.front().track.front().lat_deg, lon0 = results.front().track.front().lon_deg;
        if (target) {
            lat0 = target->polygons.front().rings.front().front().lat_deg;
            lon0 = target->polygons.front().rings.front().front().lon_deg;
        }
        const double kx = metres_per_degree_lon(lat0), ky = metres_per_degree_lat(lat0);
        const auto en = [&](double lat, double lon) {
            return std::pair<double, double>{std::remainder(lon - lon0, 360.0) * kx / 1000.0,
                                             (lat - lat0) * ky / 1000.0};
        };
        if (target)
            for (const auto& poly : target->polygons)
                for (const auto& ring : poly.rings) {
                    report::Series s{map.series.empty() ? "target" : "", {}, {}, "lines", "lw 2 lc rgb 'black'"};
                    for (const auto& v : ring) {
                        const auto [x, y] = en(v.lat_deg, v.lon_deg);
                        s.x.push_back(x);
                        s.y.push_back(y);
                    }
                    map.series.push_back(std::move(s));
                }
        // Each shown launch's default ellipse, the one whose P(target) the window reports: the gas-mass mixture's
        // about its mean, or LinCov's single Gaussian at the nominal point where the row has no mixture. The legend
        // names each kind once.
        bool named_mixture = false, named_gaussian = false;
        for (const auto& r : results) {
            if (!shown(r)) continue;
            const WindowRow& w = r.rows.back();
            const bool mixture = has_mixture(w);
            bool& named = mixture ? named_mixture : named_gaussian;
            report::Series s{
                named ? "" : (mixture ? "ellipses (gas-mass mixture)" : "ellipses (single Gaussian, LinCov)"),
                {},
                {},
                "lines",
                mixture ? "lc rgb '#1f77b4'" : "dt 2 lc rgb '#d62728'"};
            named = true;
            const auto [cx, cy] =
                mixture ? en(w.mixture->centre_lat_deg, w.mixture->centre_lon_deg) : en(w.lat_deg, w.lon_deg);
            auto outline = model::ellipse_outline(mixture ? w.mixture->ellipse : w.ellipse, 72);
            outline.push_back(outline.front());
            for (const auto& [east, north] : outline) {
                s.x.push_back(cx + east / 1000.0);
                s.y.push_back(cy + north / 1000.0);
            }
            map.series.push_back(std::move(s));
        }
        report::Layout layout;
        layout.columns = 2;
        layout.width_px = 1500;
        layout.height_px = 650;
        layout.title = "bdisp window";
        report::draw({sig, map}, layout, out);
    }

    void print_table(const std::vector<LaunchResult>& results) const {
        fmt::print("{:<22} {:<22} {:>6} {:>6} {:<10} {:>9} {:>9} {:>6} {:>10}\n", "launch", "base", "lead_h", "model",
                   "event", "sigma_E_m", "sigma_N_m", "corr", "P(target)");
        for (const auto& r : results)
            for (const auto& w : r.rows)
                fmt::print("{:<22} {:<22} {:>6.1f} {:>6.0f} {:<10} {:>9.0f} {:>9.0f} {:>+6.2f} {:>10}\n",
                           format_iso8601(w.launch), format_iso8601(w.base), w.lead_h, w.models_lead_h, w.event,
                           w.sigma_east_m(), w.sigma_north_m(), w.correlation(),
                           w.p_target ? fmt::format("{:.4f}", w.p_target->probability) : "-");
    }

    std::vector<std::string> m_forecast;
    std::vector<fs::path> m_files;  // m_forecast's GRIB files (folders walked)
    bool m_far_site_warned = false;
    double m_decode_timeout_s = 60.0;
    bool m_no_isolation = false;
    long m_member = 0;
    forecast::ForecastDecoding m_decoding;
    TopFill m_top_fill;
    std::string m_atmosphere;  ///< what TopFill::apply adds to the description of the air flown
    std::string m_balloon, m_from, m_to, m_every = "1h", m_target, m_thermal = "full", m_format = "table", m_out;
    UtcSeconds m_from_s = 0, m_to_s = 0;
    double m_every_s = 3600.0;
    std::optional<double> m_drop_altitude_m;
    std::optional<int> m_float_hours;
    std::optional<double> m_float_tau_h;
    double m_probability = 0.997;
    double m_gas_error_frac = 0.02;
    bool m_force = false, m_no_plots = false;
    ProgressFlags m_progress;
    forecast::ForecastArea m_area;
    CLI::Option* m_area_option = nullptr;
    ErrorModelSource m_source;
    std::map<double, model::PropagationModels> m_models;  // by models lead, loaded once
    int m_threads = 2;
    model::LinCovOptions m_lincov;
    model::GasMassMixtureOptions m_mixture;
    std::unique_ptr<forecast::ForecastLatticeSet> m_set;  // every run of the window, decoded once
    std::map<UtcSeconds, std::unique_ptr<forecast::AreaAtmosphereField>> m_fields;
};

}  // namespace

std::unique_ptr<Command> make_window_command() { return std::make_unique<WindowCommand>(); }

}  // namespace bdisp::tools
