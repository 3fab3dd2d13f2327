#pragma once
// Verification of the dispersion ellipses against what forecasts actually did (`bdisp verify`,
// docs/verification.md): per case the squared Mahalanobis distance d^2 = D^T S^-1 D of the
// position error D (truth - forecast, east and north, m) under the predicted 2x2 covariance S;
// per altitude the coverage at nominal probabilities with exact binomial intervals, the PIT
// histogram of the chi^2_2 CDF 1 - exp(-d^2/2) with a chi^2 uniformity test, and mean d^2/2.

#include <array>
#include <string>
#include <vector>

namespace bdisp::model {

/// A predicted 2x2 position covariance, m^2.
struct Covariance2 {
    double var_east_m2 = 0.0, var_north_m2 = 0.0, cov_m2 = 0.0;
};

/// d^2 = D^T S^-1 D for D = (east_m, north_m). Returns +inf when S is not positive definite.
double mahalanobis2(double east_m, double north_m, const Covariance2& s) noexcept;

/// The chi^2 (2 degrees of freedom) CDF of d^2: 1 - exp(-d^2/2), the probability of the smallest
/// ellipse holding the point (the probability integral transform, uniform when calibrated).
double pit_chi2_2(double d2) noexcept;

/// Exact (Clopper-Pearson) two-sided interval of a binomial proportion k/n at confidence `level`.
std::array<double, 2> binomial_interval(long k, long n, double level = 0.95);

/// Upper-tail probability of the chi^2 distribution with `dof` degrees of freedom at x.
double chi2_upper_tail(double x, double dof);

struct CoverageAtProbability {
    double nominal = 0.0;
    long n_inside = 0;
    double observed = 0.0;             ///< n_inside / n
    std::array<double, 2> interval{};  ///< 95% Clopper-Pearson of observed
    double standard_error = 0.0;       ///< binomial SE at the nominal: sqrt(P (1 - P) / n)
    double z = 0.0;                    ///< (observed - nominal) / standard_error
};

struct VerificationSummary {
    long n = 0;
    std::vector<CoverageAtProbability> coverage;    ///< one per nominal probability
    double mean_half_d2 = 0.0;                      ///< mean of d^2/2; 1 when calibrated
    std::array<double, 2> mean_half_d2_interval{};  ///< +-1.96 SE of that mean (the sample SD of d^2/2)
    std::vector<long> pit_counts;                   ///< PIT histogram, equal bins on [0, 1]
    double pit_chi2 = 0.0;                          ///< sum (O - E)^2 / E over the bins
    double pit_p_value = 0.0;                       ///< chi^2 with bins - 1 degrees of freedom
};

/// The summary of d^2 values (finite ones; an infinite d^2 counts as outside every ellipse).
/// Throws DataError for an empty sample, probabilities outside (0, 1), or fewer than 2 bins.
VerificationSummary summarize_d2(const std::vector<double>& d2, const std::vector<double>& probabilities,
                                 int pit_bins = 10);

}  // namespace bdisp::model
