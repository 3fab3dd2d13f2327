#include "tools/launch_site.hpp"
#include "tools/options.hpp"

#include <fmt/core.h>

namespace bdisp::tools {

void LaunchSite::add_options(CLI::App& app) {
    app.add_option("--launch-lat-deg,--launch-lat", m_lat_deg,
                   "launch latitude, degrees north (overrides the balloon file)")
        ->check(number_range(-90.0, 90.0));
    app.add_option("--launch-lon-deg,--launch-lon", m_lon_deg,
                   "launch longitude, degrees east (overrides the balloon file)")
        ->check(number_range(-180.0, 360.0));
    app.add_option("--launch-altitude-m", m_altitude_m,
                   "launch altitude, m above mean sea level (overrides the balloon file)")
        ->check(number_range(-500.0, 9000.0));
}

std::string LaunchSite::apply(model::Balloon& balloon) const {
    std::string note;
    auto set = [&](const std::optional<double>& v, double& field, const char* flag) {
        if (!v) return;
        note += fmt::format("{}{} {:g} (the balloon file says {:g})", note.empty() ? "" : ", ", flag, *v, field);
        field = *v;
    };
    set(m_lat_deg, balloon.launch_lat_deg, "--launch-lat-deg");
    set(m_lon_deg, balloon.launch_lon_deg, "--launch-lon-deg");
    set(m_altitude_m, balloon.launch_altitude_m, "--launch-altitude-m");
    return note;
}

}  // namespace bdisp::tools
