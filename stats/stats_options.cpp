#include "stats/stats_options.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp::stats {

int StatsOptions::n_grid() const noexcept { return static_cast<int>(std::floor((zmax_m - zmin_m) / dz_m + 1e-9)) + 1; }

int StatsOptions::n_lags() const noexcept {
    const int by_lag = static_cast<int>(std::floor(max_lag_m / dz_m + 1e-9)) + 1;
    return by_lag < n_grid() ? by_lag : n_grid();
}

std::optional<StatsOptions::Problem> StatsOptions::problem() const {
    if (!(dz_m > 0.0) || !std::isfinite(dz_m))
        return Problem{"dz_m", fmt::format("must be a positive number of metres, got {}", dz_m)};
    if (!std::isfinite(zmin_m) || !std::isfinite(zmax_m) || !(zmax_m >= zmin_m + 2.0 * dz_m))
        return Problem{"zmax_m", fmt::format("({} m) must exceed the bottom of the range ({} m) by at least two grid "
                                             "steps of {} m",
                                             zmax_m, zmin_m, dz_m)};
    if (!(max_lag_m >= 3.0 * dz_m) || !std::isfinite(max_lag_m))
        return Problem{"max_lag_m", fmt::format("must be at least 3 grid steps (3 x {} m), got {} m", dz_m, max_lag_m)};
    if (!(coverage_tolerance_m >= 0.0) || !std::isfinite(coverage_tolerance_m))
        return Problem{"coverage_tolerance_m", fmt::format("must be >= 0 m, got {} m", coverage_tolerance_m)};
    if (!(block_days > 0.0) || !std::isfinite(block_days))
        return Problem{"block_days", fmt::format("must be > 0 days, got {}", block_days)};
    if (n_bootstrap < 0 || n_bootstrap > 10000)
        return Problem{"n_bootstrap", fmt::format("must be in 0..10000, got {}", n_bootstrap)};
    if (!levels_estimator && !grid_estimator)
        return Problem{"levels_estimator", ": at least one estimator (levels or grid) must be chosen"};
    if (min_pairs < 3) return Problem{"min_pairs", fmt::format("must be >= 3, got {}", min_pairs)};
    return std::nullopt;
}

void StatsOptions::validate() const {
    if (const auto p = problem()) throw DataError(fmt::format("the statistics option {} {}", p->member, p->what));
}

}  // namespace bdisp::stats
