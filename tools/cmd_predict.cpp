#include "tools/cmd_predict.hpp"

#include "tools/atmosphere_source.hpp"
#include "tools/launch_site.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"
#include "model/profile_csv.hpp"
#include "model/sensitivity.hpp"
#include "report/trajectory_writer.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

namespace bdisp::tools {
namespace {

class PredictCommand final : public Command {
public:
    PredictCommand()
        : Command("predict", "simulate a zero-pressure balloon ascent; write its trajectory and sensitivities") {
        m_app.add_option("--balloon", m_balloon, "balloon description (JSON, see samples/balloon-dtft1.json)")
            ->required();
        m_app.add_option("--launch", m_launch, "launch time, ISO 8601 UTC (YYYY-MM-DDTHH:MM[:SS][Z])")->required();
        m_app
            .add_option("--to-altitude-m,--to-altitude", m_to_altitude_m,
                        "stop at this altitude, m above sea level (default: float)")
            ->check(number_range(0.0, 60000.0));
        m_atmosphere.add_options(m_app);
        m_launch_site.add_options(m_app);
        m_app.add_option("--sensitivity", m_sensitivity, "dvz_dp, dvz_dt, dvz_dm columns: analytic, numeric or none")
            ->check(CLI::IsMember({"analytic", "numeric", "none"}))
            ->capture_default_str();
        m_app
            .add_option("--numeric-layer-m", m_numeric_layer_m,
                        "depth of the perturbed layer below each altitude for --sensitivity numeric, m "
                        "(docs/model.md section 8)")
            ->check(number_range(50.0, 20000.0))
            ->capture_default_str();
        m_app.add_option("--thermal", m_thermal, "thermal model: full, adiabatic or off (T_gas = T_air)")
            ->check(CLI::IsMember({"full", "adiabatic", "off"}))
            ->capture_default_str();
        auto* dt =
            m_app.add_option("--dt-s", m_dt_s, "output time step, s (default 10)")->check(number_range(0.1, 3600.0));
        m_app.add_option("--dz-m", m_dz_m, "output every this many metres of altitude instead of every --dt-s")
            ->check(number_range(1.0, 10000.0))
            ->excludes(dt);
        m_app
            .add_option("--out", m_out,
                        "output file; repeat it for several files from the one simulation. The extension "
                        "gives the format: .csv, .geojson, .kml, .json (Tawhiri's prediction response)")
            ->required()
            ->expected(1)
            ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
        m_app
            .add_option("--format", m_format,
                        "output format, whatever the extension of a single --out: csv, geojson, kml or tawhiri "
                        "(default: from the extension of --out)")
            ->check(CLI::IsMember({"csv", "geojson", "kml", "tawhiri"}));
        m_app.add_flag("--force,--overwrite", m_force, "replace an --out file that exists");
        m_progress.add_options(m_app);
    }

protected:
    void validate() override {
        m_launch_s = parse_time_flag(m_launch, "--launch");
        m_atmosphere.validate();
        m_outputs = output_formats(m_out, m_format);
    }

public:
    int run() override {
        // Every output is checked before the simulation, so that a refusal writes nothing.
        for (const auto& o : m_outputs) check_output_file(o.path, m_force);
        for (const auto& o : m_outputs)
            if (!m_format.empty() && format_of_extension(o.path) != o.format)
                say("{} is written as {}, as --format asks", o.path, o.format);
        model::Balloon balloon = model::load_balloon(m_balloon);
        if (const std::string note = m_launch_site.apply(balloon); !note.empty())
            say("launch site from the command line: {}", note);
        const std::unique_ptr<model::AtmosphereField> atmosphere =
            m_atmosphere.build(balloon, m_launch_s, "predict", m_progress.enabled());

        model::SimulationOptions options;
        options.thermal = model::parse_thermal_mode(m_thermal);
        options.output_dt_s = m_dt_s;
        if (m_dz_m) {
            for (double z = balloon.launch_altitude_m; z <= 60000.0; z += *m_dz_m)
                options.output_altitudes_m.push_back(z);
            options.output_stop_point = true;
        }
        if (m_to_altitude_m) options.to_altitude_m = *m_to_altitude_m;
        const model::AscentSimulator simulator(balloon, options);
        const double launch_s = static_cast<double>(m_launch_s);
        const model::Trajectory trajectory = simulator.run(*atmosphere, launch_s);

        std::vector<model::Sensitivity> sensitivities;
        double tropopause_m = NAN;
        if (m_sensitivity == "analytic") {
            tropopause_m = model::wmo_tropopause_m(*atmosphere, balloon.launch_lat_deg, balloon.launch_lon_deg,
                                                   launch_s, balloon.launch_altitude_m,
                                                   std::min(40000.0, trajectory.points.back().altitude_m + 2000.0));
            sensitivities = model::analytic_sensitivities(balloon, trajectory.points,
                                                          std::isnan(tropopause_m) ? INFINITY : tropopause_m);
        } else if (m_sensitivity == "numeric") {
            model::NumericSteps steps;
            steps.layer_m = m_numeric_layer_m;
            sensitivities = model::numeric_sensitivities(simulator, *atmosphere, launch_s, trajectory.points, steps);
        }

        const std::string name = balloon.name.empty() ? std::string("balloon ascent") : balloon.name;
        const std::string description =
            fmt::format("launch {} from {:.4f}N {:.4f}E; {}", format_iso8601(m_launch_s), balloon.launch_lat_deg,
                        balloon.launch_lon_deg, trajectory.stop_reason);
        std::vector<std::string> texts;
        for (const auto& o : m_outputs) {
            std::ostringstream out;
            if (o.format == "csv") {
                report::write_trajectory_csv(out, trajectory.points, sensitivities, m_launch_s);
            } else if (o.format == "geojson") {
                report::write_trajectory_geojson(out, trajectory.points, m_launch_s, name, description);
            } else if (o.format == "kml") {
                report::write_trajectory_kml(out, trajectory.points, m_launch_s, name, description);
            } else {
                report::TawhiriContext context;
                context.launch_lat_deg = balloon.launch_lat_deg;
                context.launch_lon_deg = balloon.launch_lon_deg;
                context.launch_altitude_m = balloon.launch_altitude_m;
                context.reached_float = trajectory.reached_float;
                context.complete = trajectory.complete;
                context.stop_reason = trajectory.stop_reason;
                context.balloon = name;
                context.atmosphere = m_atmosphere.description();
                out << report::trajectory_tawhiri(trajectory.points, m_launch_s, context).dump(1) << '\n';
            }
            texts.push_back(out.str());
        }
        write_all(texts);

        const auto& first = trajectory.points.front();
        const auto& last = trajectory.points.back();
        say("{}; {} points to {}; {:.0f} m in {:.0f} s ({:.2f} m/s mean), drift to {:.4f}N "
            "{:.4f}E{}",
            trajectory.stop_reason, trajectory.points.size(), out_list(), last.altitude_m - first.altitude_m,
            last.time_s, (last.altitude_m - first.altitude_m) / std::max(last.time_s, 1.0), last.lat_deg, last.lon_deg,
            std::isnan(tropopause_m) ? std::string{} : fmt::format("; WMO tropopause {:.0f} m", tropopause_m));
        if (!trajectory.complete) {
            if (const std::string hint = m_atmosphere.widen_area_hint(last.lat_deg, last.lon_deg); !hint.empty())
                say(hint);
            // The last point written is up to an output interval's (and an integrator step's) climb
            // below where the flight met the top: within 1 km of the lowest top counts, as in disperse.
            if (const std::string hint = m_atmosphere.fill_top_hint(last.altitude_m, 1000.0); !hint.empty()) say(hint);
            say("the trajectory is incomplete; what was computed has been written");
            return 1;
        }
        return 0;
    }

private:
    struct Output {
        std::string path;
        std::string format;  ///< csv, geojson, kml or tawhiri
    };

    /// The format an extension names, or "" (docs/cli.md, Outputs).
    static std::string format_of_extension(const std::string& path) {
        std::string ext = std::filesystem::path(path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
        if (ext == ".csv") return "csv";
        if (ext == ".geojson") return "geojson";
        if (ext == ".kml") return "kml";
        if (ext == ".json") return "tawhiri";
        return {};
    }

    /// Each --out with its format; UsageError for an extension that names none (without --format),
    /// --format with several --out, or one file named twice.
    static std::vector<Output> output_formats(const std::vector<std::string>& outs, const std::string& format) {
        if (!format.empty() && outs.size() > 1)
            throw UsageError(
                "--format sets the format of a single --out; with several --out each file's format comes from its "
                "extension (.csv, .geojson, .kml, .json)");
        std::vector<Output> result;
        std::set<std::filesystem::path> seen;
        for (const auto& path : outs) {
            if (path.empty()) throw UsageError("--out: the file name is empty");
            if (!seen.insert(std::filesystem::absolute(path).lexically_normal()).second)
                throw UsageError(fmt::format("--out: {} is given twice", path));
            std::string f = format.empty() ? format_of_extension(path) : format;
            // A device (/dev/null, /dev/stdout) has no extension: CSV, the format a pipe reads.
            if (f.empty() && path.rfind("/dev/", 0) == 0) f = "csv";
            if (f.empty())
                throw UsageError(fmt::format(
                    "--out {}: the extension '{}' names no format; use .csv, .geojson, .kml or .json (Tawhiri), "
                    "or give --format",
                    path, std::filesystem::path(path).extension().string()));
            result.push_back({path, f});
        }
        return result;
    }

    /// The refusals every output gets before anything is computed or written.
    static void check_output_file(const std::string& path, bool force) {
        namespace fs = std::filesystem;
        std::error_code ec;
        if (fs::is_directory(path, ec)) throw DataError(fmt::format("the output file {} is a folder", path));
        // A file is replaced only with --force; a device or FIFO (/dev/null, /dev/stdout) is written to.
        if (fs::is_regular_file(path, ec) && !force)
            throw DataError(fmt::format("the output file {} exists; use --force to replace it", path));
        const fs::path parent = fs::path(path).parent_path();
        if (!parent.empty() && !fs::is_directory(parent, ec))
            throw DataError(
                fmt::format("cannot write the output file {}: the folder {} does not exist", path, parent.string()));
    }

    /// A target that is written in place rather than replaced: a device or FIFO (/dev/null,
    /// /dev/stdout) or a symbolic link, as before several outputs were possible.
    static bool written_in_place(const std::filesystem::path& target) {
        std::error_code ec;
        const auto st = std::filesystem::symlink_status(target, ec);
        return std::filesystem::exists(st) && !std::filesystem::is_regular_file(st);
    }

    /// Each text to its --out: the files written to temporary files beside their targets first,
    /// then renamed, so that a failure (a full disk) leaves no output half-written; devices and
    /// links written in place after the temporaries succeeded.
    void write_all(const std::vector<std::string>& texts) const {
        namespace fs = std::filesystem;
        std::vector<std::pair<fs::path, fs::path>> renames;  // temporary, target
        auto discard = [&renames] {
            std::error_code ec;
            for (const auto& r : renames) fs::remove(r.first, ec);
        };
        auto write = [](const fs::path& path, const std::string& text) {
            std::ofstream out(path, std::ios::binary | std::ios::trunc);
            out << text;
            out.close();
            return static_cast<bool>(out);
        };
        for (std::size_t i = 0; i < m_outputs.size(); ++i) {
            const fs::path target(m_outputs[i].path);
            if (written_in_place(target)) continue;
            fs::path tmp = target;
            tmp += ".part";
            renames.emplace_back(tmp, target);
            if (!write(tmp, texts[i])) {
                discard();
                throw DataError(fmt::format("writing the output file {} failed", m_outputs[i].path));
            }
        }
        for (std::size_t i = 0; i < m_outputs.size(); ++i)
            if (written_in_place(m_outputs[i].path) && !write(m_outputs[i].path, texts[i])) {
                discard();
                throw DataError(fmt::format("writing the output file {} failed", m_outputs[i].path));
            }
        for (const auto& [tmp, target] : renames) {
            std::error_code ec;
            fs::rename(tmp, target, ec);
            if (ec) {
                discard();
                throw DataError(fmt::format("cannot write the output file {}: {}", target.string(), ec.message()));
            }
        }
    }

    std::string out_list() const {
        std::string s;
        for (const auto& o : m_outputs) s += (s.empty() ? "" : ", ") + o.path;
        return s;
    }

    std::string m_balloon;
    std::string m_launch;
    UtcSeconds m_launch_s = 0;
    std::optional<double> m_to_altitude_m;
    std::string m_sensitivity = "analytic";
    std::string m_thermal = "full";
    double m_dt_s = 10.0;
    double m_numeric_layer_m = 600.0;
    std::optional<double> m_dz_m;
    std::vector<std::string> m_out;
    std::string m_format;  ///< empty: from each --out's extension
    std::vector<Output> m_outputs;
    bool m_force = false;
    ProgressFlags m_progress;
    AtmosphereSource m_atmosphere;
    LaunchSite m_launch_site;
};

}  // namespace

std::unique_ptr<Command> make_predict_command() { return std::make_unique<PredictCommand>(); }

}  // namespace bdisp::tools
