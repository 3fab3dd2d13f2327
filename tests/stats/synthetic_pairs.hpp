#pragma once
// Forecast-analysis pairs with injected errors of known statistics, for the stats tests and the
// stats benchmark: the analysis is the US Standard Atmosphere 1976 at the 37 ERA5 pressure levels
// (1..1000 hPa), the forecast is the analysis plus, for each of u, v, T and p (at fixed altitude),
// an exact exponential process R0 exp(-|dz|/Z) drawn at the level altitudes plus a bias.

#include "core/constants.hpp"
#include "core/exponential_process.hpp"
#include "core/random.hpp"
#include "core/site_profile.hpp"
#include "model/standard_atmosphere.hpp"
#include "stats/variable.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace bdisp::stats::synthetic {

/// The 37 ERA5 pressure levels, hPa, from the top.
inline const std::vector<double>& era5_levels_hpa() {
    static const std::vector<double> levels{1,   2,   3,   5,   7,   10,  20,  30,  50,  70,  100, 125, 150,
                                            175, 200, 225, 250, 300, 350, 400, 450, 500, 550, 600, 650, 700,
                                            750, 775, 800, 825, 850, 875, 900, 925, 950, 975, 1000};
    return levels;
}

struct Level {
    double pressure_pa, altitude_m, temperature_k;
};

/// The 37 levels sorted by increasing altitude, with USSA 1976 geometric altitude and temperature.
inline std::vector<Level> era5_ussa_levels() {
    std::vector<Level> out;
    const auto& hpa = era5_levels_hpa();
    for (auto it = hpa.rbegin(); it != hpa.rend(); ++it) {
        const double p = *it * 100.0;
        const double h = geometric_from_geopotential_height_m(model::ussa1976_geopotential_of_pressure(p));
        out.push_back({p, h, model::ussa1976(h).temperature_k});
    }
    return out;
}

/// n levels every dz_m from z0_m (a dense model-level-like archive), USSA 1976 pressure and
/// temperature at each altitude.
inline std::vector<Level> uniform_levels(double z0_m, double dz_m, int n) {
    std::vector<Level> out;
    for (int k = 0; k < n; ++k) {
        const double h = z0_m + k * dz_m;
        const auto s = model::ussa1976(h);
        out.push_back({s.pressure_pa, h, s.temperature_k});
    }
    return out;
}

/// Truth of one variable's error: bias b(z) = bias0 + bias_slope * z, then the exponential process.
struct ErrorTruth {
    double r0 = 1.0;
    double z_m = 1000.0;
    double bias0 = 0.0;
    double bias_slope_per_m = 0.0;
};

/// Default truths (u, v, T, p): different R0 and Z so a mix-up of variables shows. The pressure
/// error is additive, so its standard deviation (10 Pa) must stay well below the 100 Pa of the
/// 1 hPa level for the forecast pressure to stay positive.
inline std::array<ErrorTruth, n_variables> default_truths() {
    return {ErrorTruth{4.0, 900.0}, ErrorTruth{2.25, 1200.0}, ErrorTruth{1.0, 1500.0}, ErrorTruth{100.0, 2500.0}};
}

struct SyntheticPair {
    SiteProfile forecast, analysis;
};

/// The pair of base time `base_time` and lead `lead_h`. The errors are drawn from a stream seeded by
/// (seed, base_time, variable), so a pair does not depend on the others. With jitter_m > 0 every
/// level's altitude moves by a uniform offset in [-jitter_m, jitter_m] (the same for fc and an, as
/// a pressure level's altitude moves with the weather), at most 0.4 of the gap to each neighbour
/// so the order is kept.
inline SyntheticPair make_pair(const std::vector<Level>& levels, const std::array<ErrorTruth, n_variables>& truth,
                               UtcSeconds base_time, double lead_h, std::uint64_t seed, double jitter_m = 0.0,
                               double correlation_uv = 0.0) {
    SyntheticPair out;
    out.analysis.key = {ProfileKind::analysis, base_time + static_cast<UtcSeconds>(lead_h * 3600.0), 0.0, 0};
    out.forecast.key = {ProfileKind::forecast, base_time, lead_h, 0};
    out.analysis.level_type = out.forecast.level_type = "isobaric";
    std::vector<double> z(levels.size());
    Rng jitter(derive_seed(seed, {base_time, 99}));
    for (std::size_t k = 0; k < levels.size(); ++k) {
        double room = jitter_m;
        if (k > 0) room = std::min(room, 0.4 * (levels[k].altitude_m - levels[k - 1].altitude_m));
        if (k + 1 < levels.size()) room = std::min(room, 0.4 * (levels[k + 1].altitude_m - levels[k].altitude_m));
        z[k] = levels[k].altitude_m + (jitter_m > 0.0 ? room * (2.0 * jitter.uniform() - 1.0) : 0.0);
    }
    std::array<std::vector<double>, n_variables> e;
    for (std::size_t v = 0; v < n_variables; ++v) {
        Rng rng(derive_seed(seed, {base_time, static_cast<std::int64_t>(v)}));
        e[v] = sample_exponential_process(z, truth[v].r0, truth[v].z_m, rng);
        for (std::size_t k = 0; k < z.size(); ++k) e[v][k] += truth[v].bias0 + truth[v].bias_slope_per_m * z[k];
    }
    if (correlation_uv != 0.0) {  // v error = rho u' + sqrt(1 - rho^2) v' (same R0, Z needed for stationarity)
        for (std::size_t k = 0; k < z.size(); ++k)
            e[1][k] = correlation_uv * e[0][k] + std::sqrt(1.0 - correlation_uv * correlation_uv) * e[1][k];
    }
    for (std::size_t k = 0; k < levels.size(); ++k) {
        ProfileLevel an{levels[k].pressure_pa, z[k], 10.0 + 0.001 * z[k], -3.0, levels[k].temperature_k};
        ProfileLevel fc = an;
        fc.u_m_s += e[0][k];
        fc.v_m_s += e[1][k];
        fc.temperature_k += e[2][k];
        fc.pressure_pa += e[3][k];  // the forecast's pressure at the analysis level's altitude
        out.analysis.levels.push_back(an);
        out.forecast.levels.push_back(fc);
    }
    return out;
}

}  // namespace bdisp::stats::synthetic
