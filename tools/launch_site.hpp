#pragma once
// --launch-lat, --launch-lon, --launch-altitude-m: the launch site on the command line, overriding
// the balloon description's (shared by `bdisp predict` and `bdisp montecarlo`).

#include "model/balloon.hpp"

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace bdisp::tools {

class LaunchSite {
public:
    void add_options(CLI::App& app);
    /// Puts the given coordinates into `balloon`; returns a note for stderr naming what was
    /// overridden ("" when nothing was).
    std::string apply(model::Balloon& balloon) const;

private:
    std::optional<double> m_lat_deg, m_lon_deg, m_altitude_m;
};

}  // namespace bdisp::tools
