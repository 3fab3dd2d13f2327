#pragma once
// Streaming, mergeable accumulator of the forecast-error statistics of one site and lead time:
// for u, v, T, p and for both estimators (levels, grid) it keeps sums of errors, of squares and of
// lag products, from which the bias and standard deviation by altitude, the autocorrelation R(dz)
// with the per-altitude mean removed exactly, the grid covariance C(z1, z2), the lag-0
// cross-correlations u-v and T-p and block-bootstrap replicates of R(dz) follow at the end.
// Memory depends on the options and the number of levels, never on the number of profiles.
// Formulas: docs/stats.md.

#include "core/site_profile.hpp"
#include "stats/block_bootstrap.hpp"
#include "stats/error_profile.hpp"
#include "stats/lag_products.hpp"
#include "stats/stats_options.hpp"
#include "stats/variable.hpp"

#include <Eigen/Dense>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace bdisp::stats {

/// An empirical autocorrelation curve R(dz).
struct AcfCurve {
    std::vector<double> lag_m;       ///< levels: mean |dz| of the products in the bin; grid: l dz
    std::vector<double> r;           ///< R(lag) in the variable's unit squared; NaN where n_products == 0
    std::vector<double> n_products;  ///< number of error products in the bin (the fit's weight)
};

/// Mean error (bias) and standard deviation by altitude.
struct AltitudeStats {
    std::vector<double> altitude_m;  ///< levels: mean altitude of the level; grid: the node
    std::vector<long> n;             ///< number of errors
    std::vector<double> mean;        ///< bias, fc - an, variable's unit
    std::vector<double> sd;          ///< standard deviation (n - 1 in the denominator); NaN if n < 2
};

/// What one estimator gives for one site and lead.
struct EstimatorSummary {
    Estimator estimator = Estimator::levels;
    long n_pairs = 0;
    std::array<AcfCurve, n_variables> acf;
    std::array<AltitudeStats, n_variables> by_altitude;
    /// Lag-0 correlation of the u and v errors (and of T and p), pooled over altitudes:
    /// sum_k cov_k(u, v) / sqrt(sum_k var_k(u) sum_k var_k(v)), k over levels or grid nodes.
    double corr_uv = std::numeric_limits<double>::quiet_NaN();
    double corr_tp = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> corr_uv_by_altitude, corr_tp_by_altitude;  ///< same altitudes as by_altitude
};

class ErrorAccumulator {
public:
    /// Throws DataError when the options are out of range.
    explicit ErrorAccumulator(const StatsOptions& options);

    /// Adds the error of `forecast` against `analysis` (the analysis valid at the forecast's base
    /// time + step: see match_pairs). Returns why the pair was left out, or PairStatus::used.
    /// The first used analysis fixes the level set (pressures of isobaric levels, else the level
    /// count); analyses with other levels are left out (PairStatus::level_set_differs).
    PairStatus add(const SiteProfile& forecast, const SiteProfile& analysis);

    /// Adds the sums of an accumulator over other pairs: the result equals one accumulator over all
    /// pairs, to rounding. Throws DataError when the options or level sets differ.
    void merge(const ErrorAccumulator& other);

    /// The sums as bytes (core/wire.hpp), for merge_bytes in another process of the same binary
    /// (the ranks of `mpirun bdisp stats`).
    std::string to_bytes() const;
    /// merge() of the accumulator whose to_bytes() gave `bytes` (built with the same options).
    /// Throws DataError when they differ or the bytes are not an accumulator's.
    void merge_bytes(const std::string& bytes);
    /// The accumulator whose to_bytes() gave `bytes` (built with `options`): its sums as they were,
    /// so what follows from it equals what follows from the original, to the bit. Throws DataError
    /// when the options differ or the bytes are not an accumulator's.
    static ErrorAccumulator from_bytes(const StatsOptions& options, const std::string& bytes);

    const StatsOptions& options() const noexcept { return m_options; }
    long n_used() const noexcept { return m_n_used; }
    long n_not_covering() const noexcept { return m_n_not_covering; }
    long n_level_set_differs() const noexcept { return m_n_level_set_differs; }
    long n_invalid() const noexcept { return m_n_invalid; }
    UtcSeconds first_base_time() const noexcept { return m_first_base; }  ///< of used pairs
    UtcSeconds last_base_time() const noexcept { return m_last_base; }

    /// Bytes held by the sums (the heap storage of every array): fixed by the options, the number
    /// of levels and n_bootstrap, whatever the number of pairs added.
    std::size_t state_bytes() const noexcept;

    /// The grid nodes zmin_m + c dz_m, m.
    std::vector<double> grid_altitudes_m() const;

    /// Empirical statistics of one estimator. Needs n_used() >= 2 and the estimator accumulated
    /// (StatsOptions::levels_estimator / grid_estimator), else throws DataError.
    EstimatorSummary summary(Estimator estimator) const;
    /// R(dz) of each bootstrap replicate, on the lags of summary(estimator).acf[variable]; NaN where
    /// a replicate has no products in a bin.
    std::vector<std::vector<double>> bootstrap_acf(Estimator estimator, Variable variable) const;
    /// C(z1, z2) on the grid, (sum e e^T - N m m^T)/(N - 1). Throws DataError when the covariance
    /// was not accumulated (options.covariance false) or n_used() < 2.
    Eigen::MatrixXd covariance(Variable variable) const;

private:
    // Levels estimator: classes are the analysis levels (index from the bottom).
    struct LevelPart {
        std::string level_type;
        std::vector<long> level_keys;  // empty until the first used analysis
        int n_classes = 0;
        std::vector<long> n;                                      // [c]
        std::vector<double> altitude_sum;                         // [c]
        std::array<std::vector<double>, n_variables> sum, sumsq;  // [v][c]
        std::vector<double> cross_uv, cross_tp;                   // [c]
        std::vector<double> lag_sum_m;                            // [l]
        std::array<std::vector<double>, n_variables> s;           // [v][l]
        std::array<std::vector<double>, n_variables> a;           // [v][l * C + c]
        std::vector<long> pairs;                                  // [l * C(C+1)/2 + tri(a, b)]
        std::vector<long> joint;                                  // [tri(a, b)], profiles with both levels
        detail::BlockBootstrap boot;                              // row: N*[l], S*[v][l], A*[v][l][c]
    };
    // Grid estimator: classes are the grid nodes.
    struct GridPart {
        std::array<std::vector<double>, n_variables> sum, sumsq;  // [v][c]
        std::vector<double> cross_uv, cross_tp;                   // [c]
        std::array<std::vector<double>, n_variables> s;           // [v][l]
        std::array<Eigen::MatrixXd, n_variables> products;        // sum e e^T, lower triangle
        std::array<Eigen::MatrixXd, n_variables> batch;           // errors not yet in `products`
        int n_batch = 0;
        detail::BlockBootstrap boot;  // row: N*, S*[v][l], T*[v][c]
    };

    void check_estimator(Estimator estimator) const;
    bool with_covariance() const noexcept { return m_options.covariance && m_options.grid_estimator; }
    bool accept_levels(const SiteProfile& analysis);
    void init_levels(int n_classes);
    void add_levels(const LevelErrors& e);
    void add_grid(const GridErrors& e);
    std::int64_t block_of(UtcSeconds base_time) const noexcept;
    static Eigen::MatrixXd flushed_products(const GridPart& g, std::size_t v);
    EstimatorSummary summary_levels() const;
    EstimatorSummary summary_grid() const;

    StatsOptions m_options;
    int m_n_grid = 0, m_n_lags = 0;
    long m_n_used = 0, m_n_not_covering = 0, m_n_level_set_differs = 0, m_n_invalid = 0;
    UtcSeconds m_first_base = std::numeric_limits<UtcSeconds>::max();
    UtcSeconds m_last_base = std::numeric_limits<UtcSeconds>::min();
    LevelPart m_levels;
    GridPart m_grid;
    LagProductsFft m_fft;
};

}  // namespace bdisp::stats
