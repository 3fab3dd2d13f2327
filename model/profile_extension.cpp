#include "model/profile_extension.hpp"

#include "core/constants.hpp"

#include <cmath>

namespace bdisp::model {

void extend_profile_down(SiteProfile& p, double altitude_m) {
    auto& l = p.levels;
    if (l.size() < 2 || l.front().altitude_m <= altitude_m) return;
    const auto& a = l[0];
    const auto& b = l[1];
    const double lapse = (b.temperature_k - a.temperature_k) / (b.altitude_m - a.altitude_m);
    ProfileLevel g = a;
    g.altitude_m = altitude_m;
    g.temperature_k = a.temperature_k + lapse * (altitude_m - a.altitude_m);
    const double t_mean = 0.5 * (a.temperature_k + g.temperature_k);
    g.pressure_pa =
        a.pressure_pa * std::exp(constants::g0_m_s2 * (a.altitude_m - altitude_m) / (constants::r_air_j_kg_k * t_mean));
    l.insert(l.begin(), g);
}

}  // namespace bdisp::model
