#include "model/verification.hpp"

#include "core/error.hpp"

#include <fmt/core.h>
#include <boost/math/distributions/beta.hpp>
#include <boost/math/distributions/chi_squared.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace bdisp::model {

double mahalanobis2(double e, double n, const Covariance2& s) noexcept {
    const double det = s.var_east_m2 * s.var_north_m2 - s.cov_m2 * s.cov_m2;
    if (!(s.var_east_m2 > 0.0) || !(det > 0.0)) return std::numeric_limits<double>::infinity();
    // S^-1 = [[vN, -c], [-c, vE]] / det.
    return (s.var_north_m2 * e * e - 2.0 * s.cov_m2 * e * n + s.var_east_m2 * n * n) / det;
}

double pit_chi2_2(double d2) noexcept { return std::isfinite(d2) ? -std::expm1(-0.5 * d2) : 1.0; }

std::array<double, 2> binomial_interval(long k, long n, double level) {
    if (n <= 0 || k < 0 || k > n) throw DataError(fmt::format("binomial interval of {} out of {}", k, n));
    const double alpha = 1.0 - level;
    const double kk = static_cast<double>(k), nn = static_cast<double>(n);
    // Clopper-Pearson: the beta quantiles B(alpha/2; k, n-k+1) and B(1-alpha/2; k+1, n-k).
    const double lo =
        k == 0 ? 0.0 : boost::math::quantile(boost::math::beta_distribution<>(kk, nn - kk + 1.0), alpha / 2);
    const double hi =
        k == n ? 1.0 : boost::math::quantile(boost::math::beta_distribution<>(kk + 1.0, nn - kk), 1 - alpha / 2);
    return {lo, hi};
}

double chi2_upper_tail(double x, double dof) {
    if (!(x >= 0.0)) return 1.0;
    return boost::math::cdf(boost::math::complement(boost::math::chi_squared_distribution<>(dof), x));
}

VerificationSummary summarize_d2(const std::vector<double>& d2, const std::vector<double>& probabilities,
                                 int pit_bins) {
    if (d2.empty()) throw DataError("verification needs at least one case");
    if (pit_bins < 2) throw DataError("the PIT histogram needs at least 2 bins");
    VerificationSummary s;
    s.n = static_cast<long>(d2.size());
    const double n = static_cast<double>(s.n);
    for (double p : probabilities) {
        if (!(p > 0.0 && p < 1.0)) throw DataError(fmt::format("probability {} is not in (0, 1)", p));
        CoverageAtProbability c;
        c.nominal = p;
        const double k2 = -2.0 * std::log1p(-p);  // the ellipse d^2 <= k^2 holds P of a 2-D Gaussian
        c.n_inside = std::count_if(d2.begin(), d2.end(), [&](double x) { return x <= k2; });
        c.observed = static_cast<double>(c.n_inside) / n;
        c.interval = binomial_interval(c.n_inside, s.n);
        c.standard_error = std::sqrt(p * (1.0 - p) / n);
        c.z = (c.observed - p) / c.standard_error;
        s.coverage.push_back(c);
    }
    double sum = 0.0, sumsq = 0.0;
    long n_finite = 0;
    for (double x : d2)
        if (std::isfinite(x)) {
            sum += 0.5 * x;
            sumsq += 0.25 * x * x;
            ++n_finite;
        }
    if (n_finite < s.n) {
        s.mean_half_d2 = std::numeric_limits<double>::infinity();
        s.mean_half_d2_interval = {s.mean_half_d2, s.mean_half_d2};
    } else {
        s.mean_half_d2 = sum / n;
        const double sd =
            s.n > 1 ? std::sqrt(std::max(0.0, (sumsq - n * s.mean_half_d2 * s.mean_half_d2) / (n - 1))) : 0.0;
        s.mean_half_d2_interval = {s.mean_half_d2 - 1.96 * sd / std::sqrt(n),
                                   s.mean_half_d2 + 1.96 * sd / std::sqrt(n)};
    }
    s.pit_counts.assign(static_cast<std::size_t>(pit_bins), 0);
    for (double x : d2) {
        const double u = pit_chi2_2(x);
        const int b = std::min(pit_bins - 1, static_cast<int>(u * pit_bins));
        ++s.pit_counts[static_cast<std::size_t>(b)];
    }
    const double expected = n / pit_bins;
    for (long c : s.pit_counts)
        s.pit_chi2 += (static_cast<double>(c) - expected) * (static_cast<double>(c) - expected) / expected;
    s.pit_p_value = chi2_upper_tail(s.pit_chi2, pit_bins - 1.0);
    return s;
}

}  // namespace bdisp::model
