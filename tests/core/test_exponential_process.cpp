#include "core/error.hpp"
#include "core/exponential_process.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace bdisp;

// Over many independent draws, the sample covariance of every pair of points on an irregular
// grid matches R0 exp(-|dz|/Z), within 4 standard errors of a covariance estimate.
TEST(ExponentialProcess, SampleCovarianceMatchesKernelOnIrregularGrid) {
    const std::vector<double> z{0.0, 37.0, 500.0, 650.0, 1500.0, 2900.0, 3000.0, 6100.0};
    const double r0 = 4.0, length_m = 900.0;
    const int n = 40000;
    Rng rng(2024);
    std::vector<double> sum(z.size() * z.size(), 0.0);
    for (int k = 0; k < n; ++k) {
        const auto x = sample_exponential_process(z, r0, length_m, rng);
        for (std::size_t i = 0; i < z.size(); ++i)
            for (std::size_t j = 0; j < z.size(); ++j) sum[i * z.size() + j] += x[i] * x[j];
    }
    for (std::size_t i = 0; i < z.size(); ++i)
        for (std::size_t j = 0; j < z.size(); ++j) {
            const double truth = r0 * std::exp(-std::abs(z[i] - z[j]) / length_m);
            const double se = std::sqrt((r0 * r0 + truth * truth) / n);  // var of x_i x_j for Gaussians
            EXPECT_NEAR(sum[i * z.size() + j] / n, truth, 4.0 * se) << i << "," << j;
        }
}

TEST(ExponentialProcess, RejectsNonIncreasingAltitudes) {
    Rng rng(1);
    const std::vector<double> z{0.0, 10.0, 10.0};
    EXPECT_THROW(sample_exponential_process(z, 1.0, 100.0, rng), DataError);
    const std::vector<double> one{0.0};
    EXPECT_THROW(sample_exponential_process(one, 1.0, 0.0, rng), DataError);
}
