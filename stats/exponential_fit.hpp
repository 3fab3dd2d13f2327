#pragma once
// Weighted nonlinear least-squares fit of R(dz) = R0 exp(-|dz|/Z) (the paper's Sec. IV model of
// Figs. 3-4) to an empirical autocorrelation curve, by Levenberg-Marquardt with the analytic
// Jacobian, and the 95% block-bootstrap intervals of R0 and Z.

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "stats/error_accumulator.hpp"
#include "stats/variable.hpp"

#include <array>
#include <limits>
#include <optional>

namespace bdisp::stats {

/// Why a fit was refused. The message says it in one sentence, with the numbers.
class FitError : public DataError {
public:
    enum class Reason { too_few_pairs, too_few_lags, nonpositive_variance, no_convergence, length_out_of_range };
    FitError(Reason reason, const std::string& what) : DataError(what), m_reason(reason) {}
    Reason reason() const noexcept { return m_reason; }

private:
    Reason m_reason;
};

/// R0 exp(-|lag|/Z); r0 in the variable's unit squared, lag and Z in m.
double exponential_acf(double lag_m, double r0, double z_m) noexcept;
/// (dR/dR0, dR/dZ) = (exp(-|lag|/Z), R0 |lag| exp(-|lag|/Z) / Z^2).
std::array<double, 2> exponential_acf_jacobian(double lag_m, double r0, double z_m) noexcept;

struct ExponentialFit {
    double r0 = 0.0;    ///< variable's unit squared
    double z_m = 0.0;   ///< correlation length, m
    double rmse = 0.0;  ///< sqrt(sum w (R - fit)^2 / sum w), variable's unit squared
    int iterations = 0;
    int n_lags_used = 0;  ///< bins with products and lag <= max_lag_m
};

/// Minimises sum_l w_l (R_l - R0 exp(-lag_l/Z))^2 with w_l = n_products_l, over the bins with
/// products, a finite R and lag <= max_lag_m. `start` (R0, Z) seeds the iteration; without it R0
/// starts at the first bin's R and Z where R first falls below R0/e. Throws FitError: fewer than
/// 3 bins (too_few_lags), R of the first bin <= 0 (nonpositive_variance), no convergence in 200
/// iterations (no_convergence), Z outside [smallest positive lag, max_lag_m] (length_out_of_range).
ExponentialFit fit_exponential(const AcfCurve& curve, double max_lag_m,
                               std::optional<std::array<double, 2>> start = std::nullopt);

/// A fitted error model as the catalog stores it.
struct ErrorModel {
    Variable variable = Variable::u;
    Estimator estimator = Estimator::levels;
    double r0 = 0.0, z_m = 0.0, fit_rmse = 0.0;
    /// 95% percentile intervals from the block bootstrap; NaN when n_bootstrap is 0 or fewer than
    /// 20 replicates could be fitted.
    std::array<double, 2> r0_ci{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
    std::array<double, 2> z_ci_m{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
    long n_pairs = 0;
    int n_bootstrap = 0;          ///< replicates drawn
    int n_bootstrap_failed = 0;   ///< replicates whose fit failed (left out of the intervals)
    UtcSeconds from = 0, to = 0;  ///< first and last base time of the pairs
    AcfCurve empirical;           ///< the curve that was fitted (all bins, also those beyond max lag)
    /// Z of each bootstrap replicate r = 0..n_bootstrap-1 (NaN where its fit failed): replicate r
    /// weights the blocks as replicate r of the temporal statistic does (the same seed and blocks).
    std::vector<double> z_replicates_m;
};

/// Fits the model of one variable and estimator from an accumulator, with bootstrap intervals.
/// FitError messages do not name the variable, estimator or lead: the caller adds them
/// (lead_statistics does).
/// Throws FitError (too_few_pairs) when acc.n_used() < options.min_pairs, and as fit_exponential.
ErrorModel fit_error_model(const ErrorAccumulator& acc, Variable variable, Estimator estimator);

/// The q-quantile (0..1) of values by linear interpolation between order statistics (type 7).
double quantile(std::vector<double> values, double q);

}  // namespace bdisp::stats
