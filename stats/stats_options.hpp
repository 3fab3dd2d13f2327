#pragma once
// The options of one statistics run: the altitude grid, the lag range, the bootstrap. They are
// stored with the results (catalog `runs`), and two accumulators merge only when they agree.

#include <cstdint>
#include <optional>
#include <string>

namespace bdisp::stats {

struct StatsOptions {
    double dz_m = 100.0;         ///< grid spacing and lag-bin width, m, > 0
    double zmin_m = 0.0;         ///< bottom of the altitude range, m
    double zmax_m = 35000.0;     ///< top of the altitude range, m, > zmin_m + dz_m
    double max_lag_m = 15000.0;  ///< largest lag kept and fitted, m, >= 3 dz_m
    /// A profile "covers" the range when its lowest level is at most zmin_m + tolerance and its
    /// highest at least zmax_m - tolerance; inside the tolerance values are extrapolated linearly
    /// from the two nearest levels. 0 = strict coverage.
    double coverage_tolerance_m = 0.0;
    double block_days = 7.0;        ///< bootstrap block length over base dates, days, > 0
    int n_bootstrap = 200;          ///< bootstrap replicates, 0 disables intervals, <= 10000
    std::uint64_t seed = 20100101;  ///< bootstrap seed
    bool covariance = true;         ///< accumulate the full grid covariance C(z1, z2)
    /// Which estimators to accumulate. The levels estimator costs O(P^2) per pair for P levels in
    /// range and n_lags x P x 4 x n_bootstrap doubles: turn it off for dense model levels.
    bool levels_estimator = true;
    bool grid_estimator = true;
    long min_pairs = 30;  ///< fewest forecast-analysis pairs a fit accepts, >= 3

    /// Number of grid nodes zmin_m, zmin_m + dz_m, ..., <= zmax_m.
    int n_grid() const noexcept;
    /// Number of lag bins 0, dz, ..., max lag (bin l holds |dz| in [(l-1/2) dz, (l+1/2) dz)).
    int n_lags() const noexcept;
    /// The first option out of range: the member's name ("dz_m") and what is wrong with it, in
    /// words that fit after the name or a flag ("must be a positive number of metres, got 0").
    struct Problem {
        std::string member;
        std::string what;
    };
    std::optional<Problem> problem() const;
    /// Throws DataError naming the member when an option is out of range (tools/ turns the same
    /// problem into a usage error naming its flag).
    void validate() const;

    friend bool operator==(const StatsOptions&, const StatsOptions&) = default;
};

}  // namespace bdisp::stats
