#pragma once
// A site profile extended down to a launch below its lowest level (1000 hPa above a low site), and
// up above its top with the standard atmosphere (a forecast that stops at 50 hPa, below the float).

#include "core/site_profile.hpp"

namespace bdisp::model {

/// Adds a level at `altitude_m` below the lowest level of `profile` when that level is higher:
/// T linear from the two lowest levels, the wind of the lowest level, pressure hydrostatic with
/// the mean temperature of the layer, p = p_1 exp(g0 (z_1 - z) / (R T_mean)). Profiles with fewer
/// than 2 levels, or reaching down to `altitude_m`, are left as they are.
void extend_profile_down(SiteProfile& profile, double altitude_m);

/// How a profile is continued above its top (docs/model.md, "Above the forecast's top").
struct FillTopOptions {
    double blend_depth_m = 5000.0;   ///< e-folding depth of the temperature offset and of the wind
    double to_altitude_m = 60000.0;  ///< the highest level added (the altitude range of predict)
    double step_m = 500.0;           ///< spacing of the levels added
};

/// Adds levels above the top level (z_t, T_t, p_t, u_t, v_t) of `profile` every `step_m` up to
/// `to_altitude_m`, the US Standard Atmosphere 1976 blended into the top:
///   T(z) = T_std(z) + (T_t - T_std(z_t)) exp(-(z - z_t)/D),
///   u(z) = u_t exp(-(z - z_t)/D),  v likewise,
///   ln p by hydrostatic integration from p_t, d ln p/dH = -g0/(R T) in geopotential height H
///   (trapezoidal in 1/T over steps of at most 100 m),
/// D = `blend_depth_m`. A profile with fewer than 2 levels, or whose top is at or above
/// `to_altitude_m`, is left as it is. Returns the altitude of the original top, m.
double extend_profile_up_standard(SiteProfile& profile, const FillTopOptions& options = {});

}  // namespace bdisp::model
