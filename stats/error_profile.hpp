#pragma once
// Pairing a forecast profile with its verifying analysis and the forecast error e = fc - an of
// u, v, T and p (pressure at fixed altitude), on the analysis levels or on the uniform grid.

#include "core/site_profile.hpp"
#include "stats/stats_options.hpp"
#include "stats/variable.hpp"

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace bdisp::stats {

/// u, v, T, p of one profile at one altitude, indexed by index_of(Variable).
using VariableValues = std::array<double, n_variables>;

/// Why a pair was used or left out.
enum class PairStatus { used, not_covering, level_set_differs, invalid };
const char* to_string(PairStatus s) noexcept;

/// A sentence saying what is wrong with a profile (fewer than 2 levels, altitudes not strictly
/// increasing, a non-finite value, a pressure <= 0), or nullopt when it is usable.
std::optional<std::string> profile_problem(const SiteProfile& profile);

/// True when the profile's levels span [zmin_m, zmax_m] within options.coverage_tolerance_m.
bool covers_range(const SiteProfile& profile, const StatsOptions& options) noexcept;

/// Where an interpolated value comes from: the two levels around the altitude (their altitudes, m)
/// and the weight of the upper one (0 at the lower level, 1 at the upper; outside the profile the
/// two nearest levels, with a weight below 0 or above 1).
struct InterpolationStencil {
    double lower_m = 0.0, upper_m = 0.0;
    double upper_weight = 0.0;
};

/// The stencils of interpolate_profile at strictly increasing altitudes (m).
std::vector<InterpolationStencil> interpolation_stencils(const SiteProfile& profile,
                                                         std::span<const double> altitudes_m);

/// Values at strictly increasing altitudes (m): u, v, T linear in altitude, p by interpolating ln p
/// linearly in altitude (p = exp of the interpolated ln p: exact for an isothermal layer, where
/// ln p is linear in z). Outside the profile the two nearest levels are extrapolated linearly.
/// The profile must satisfy profile_problem() == nullopt.
std::vector<VariableValues> interpolate_profile(const SiteProfile& profile, std::span<const double> altitudes_m);

/// The error at the analysis levels inside [zmin_m, zmax_m] (levels estimator): the analysis
/// values as they are, the forecast interpolated to each analysis level's altitude.
struct LevelErrors {
    std::vector<int> level_index;       ///< index of the level in the analysis profile (0 = lowest)
    std::vector<double> altitude_m;     ///< the analysis level's altitude
    std::vector<VariableValues> error;  ///< fc - an per point
};
LevelErrors level_errors(const SiteProfile& forecast, const SiteProfile& analysis, const StatsOptions& options);

/// The error on the grid zmin_m + c dz_m, c = 0..n_grid()-1 (grid estimator): both profiles
/// interpolated. error[variable][node].
using GridErrors = std::array<std::vector<double>, n_variables>;
GridErrors grid_errors(const SiteProfile& forecast, const SiteProfile& analysis, const StatsOptions& options);

/// One forecast matched with the analysis valid at its base time + step.
struct PairIndex {
    std::size_t forecast = 0;
    std::size_t analysis = 0;
};
struct Pairing {
    std::vector<PairIndex> pairs;  ///< in the order of `forecasts`
    long n_without_analysis = 0;   ///< forecasts of that lead with no analysis at their valid time
};
/// Pairs each forecast of step `lead_h` (to 1 second) with the analysis whose valid time equals
/// the forecast's base time + lead (analyses: kind analysis, step 0; ensemble member ignored).
Pairing match_pairs(std::span<const SiteProfile> forecasts, std::span<const SiteProfile> analyses, double lead_h);

}  // namespace bdisp::stats
