#include "tools/cmd_predict.hpp"

#include "tools/atmosphere_source.hpp"
#include "tools/launch_site.hpp"
#include "tools/options.hpp"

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

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>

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
        m_app.add_option("--out", m_out, "output file")->required();
        m_app.add_option("--format", m_format, "output format: csv, geojson or kml")
            ->check(CLI::IsMember({"csv", "geojson", "kml"}))
            ->capture_default_str();
        m_app.add_flag("--force,--overwrite", m_force, "replace --out if it exists");
    }

protected:
    void validate() override {
        m_launch_s = parse_time_flag(m_launch, "--launch");
        m_atmosphere.validate();
    }

public:
    int run() override {
        if (std::filesystem::exists(m_out) && !m_force)
            throw DataError(fmt::format("the output file '{}' exists; use --force to replace it", m_out));
        model::Balloon balloon = model::load_balloon(m_balloon);
        if (const std::string note = m_launch_site.apply(balloon); !note.empty())
            say("launch site from the command line: {}", note);
        const std::unique_ptr<model::AtmosphereField> atmosphere = m_atmosphere.build(balloon, m_launch_s, "predict");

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

        {
            std::ofstream out(m_out, std::ios::binary | std::ios::trunc);
            if (!out) throw DataError(fmt::format("cannot write the output file '{}'", m_out));
            const std::string name = balloon.name.empty() ? std::string("balloon ascent") : balloon.name;
            const std::string description =
                fmt::format("launch {} from {:.4f}N {:.4f}E; {}", format_iso8601(m_launch_s), balloon.launch_lat_deg,
                            balloon.launch_lon_deg, trajectory.stop_reason);
            if (m_format == "csv")
                report::write_trajectory_csv(out, trajectory.points, sensitivities);
            else if (m_format == "geojson")
                report::write_trajectory_geojson(out, trajectory.points, name, description);
            else
                report::write_trajectory_kml(out, trajectory.points, name, description);
            if (!out) throw DataError(fmt::format("writing the output file '{}' failed", m_out));
        }

        const auto& first = trajectory.points.front();
        const auto& last = trajectory.points.back();
        say("{}; {} points to {}; {:.0f} m in {:.0f} s ({:.2f} m/s mean), drift to {:.4f}N "
            "{:.4f}E{}",
            trajectory.stop_reason, trajectory.points.size(), m_out, last.altitude_m - first.altitude_m, last.time_s,
            (last.altitude_m - first.altitude_m) / std::max(last.time_s, 1.0), last.lat_deg, last.lon_deg,
            std::isnan(tropopause_m) ? std::string{} : fmt::format("; WMO tropopause {:.0f} m", tropopause_m));
        if (!trajectory.complete) {
            say("the trajectory is incomplete; what was computed has been written");
            return 1;
        }
        return 0;
    }

private:
    std::string m_balloon;
    std::string m_launch;
    UtcSeconds m_launch_s = 0;
    std::optional<double> m_to_altitude_m;
    std::string m_sensitivity = "analytic";
    std::string m_thermal = "full";
    double m_dt_s = 10.0;
    double m_numeric_layer_m = 600.0;
    std::optional<double> m_dz_m;
    std::string m_out;
    std::string m_format = "csv";
    bool m_force = false;
    AtmosphereSource m_atmosphere;
    LaunchSite m_launch_site;
};

}  // namespace

std::unique_ptr<Command> make_predict_command() { return std::make_unique<PredictCommand>(); }

}  // namespace bdisp::tools
