#pragma once
// A site profile extended down to a launch below its lowest level (1000 hPa above a low site).

#include "core/site_profile.hpp"

namespace bdisp::model {

/// Adds a level at `altitude_m` below the lowest level of `profile` when that level is higher:
/// T linear from the two lowest levels, the wind of the lowest level, pressure hydrostatic with
/// the mean temperature of the layer, p = p_1 exp(g0 (z_1 - z) / (R T_mean)). Profiles with fewer
/// than 2 levels, or reaching down to `altitude_m`, are left as they are.
void extend_profile_down(SiteProfile& profile, double altitude_m);

}  // namespace bdisp::model
