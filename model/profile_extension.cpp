#include "model/profile_extension.hpp"

#include "core/constants.hpp"
#include "model/standard_atmosphere.hpp"

#include <algorithm>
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

double extend_profile_up_standard(SiteProfile& p, const FillTopOptions& o) {
    auto& l = p.levels;
    if (l.empty()) return 0.0;
    const ProfileLevel top = l.back();
    if (l.size() < 2 || top.altitude_m >= o.to_altitude_m) return top.altitude_m;
    const double offset_k = top.temperature_k - ussa1976(top.altitude_m).temperature_k;
    const auto temperature = [&](double z) {
        return ussa1976(z).temperature_k + offset_k * std::exp(-(z - top.altitude_m) / o.blend_depth_m);
    };
    double ln_p = std::log(top.pressure_pa);
    double z = top.altitude_m;
    for (double next = top.altitude_m + o.step_m; z < o.to_altitude_m - 1e-9; next += o.step_m) {
        const double z_end = std::min(next, o.to_altitude_m);
        // Hydrostatic from z to z_end in sub-steps of at most 100 m: d ln p = -g0 dH / (R T).
        const int n = std::max(1, static_cast<int>(std::ceil((z_end - z) / 100.0)));
        for (int k = 0; k < n; ++k) {
            const double a = z + (z_end - z) * k / n, b = z + (z_end - z) * (k + 1) / n;
            const double dh = geopotential_height_from_geometric_m(b) - geopotential_height_from_geometric_m(a);
            ln_p -=
                constants::g0_m_s2 * dh / constants::r_air_j_kg_k * 0.5 * (1.0 / temperature(a) + 1.0 / temperature(b));
        }
        z = z_end;
        const double decay = std::exp(-(z - top.altitude_m) / o.blend_depth_m);
        l.push_back({std::exp(ln_p), z, top.u_m_s * decay, top.v_m_s * decay, temperature(z)});
    }
    return top.altitude_m;
}

}  // namespace bdisp::model
