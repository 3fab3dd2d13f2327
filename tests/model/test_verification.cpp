// The verification statistics of bdisp verify against closed forms, published binomial
// intervals and injected Gaussian samples (docs/verification.md).

#include "core/error.hpp"
#include "core/random.hpp"
#include "model/verification.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace bdisp;
using namespace bdisp::model;

TEST(Mahalanobis2, MatchesTheInverseOfA2x2Covariance) {
    // S = [[4, 1], [1, 9]]: S^-1 = [[9, -1], [-1, 4]] / 35.
    const Covariance2 s{4.0, 9.0, 1.0};
    const double e = 3.0, n = -2.0;
    const double expected = (9.0 * e * e - 2.0 * 1.0 * e * n + 4.0 * n * n) / 35.0;
    EXPECT_NEAR(mahalanobis2(e, n, s), expected, 1e-12);
    EXPECT_NEAR(mahalanobis2(2.0, 0.0, {4.0, 1.0, 0.0}), 1.0, 1e-12);
    EXPECT_TRUE(std::isinf(mahalanobis2(1.0, 1.0, {1.0, 1.0, 1.0})));  // singular
}

TEST(PitChi2, IsOneMinusExpOfHalfD2) {
    EXPECT_NEAR(pit_chi2_2(0.0), 0.0, 1e-15);
    EXPECT_NEAR(pit_chi2_2(-2.0 * std::log(1.0 - 0.9)), 0.9, 1e-12);
    EXPECT_NEAR(pit_chi2_2(11.618), 0.997, 1e-4);  // the paper's 3.41 sigma ellipse
}

TEST(BinomialInterval, MatchesPublishedClopperPearsonValues) {
    // Clopper & Pearson (1934), as tabulated e.g. by R's binom.test: 0/10 -> [0, 0.3085],
    // 5/10 -> [0.1871, 0.8129], 95/100 -> [0.8872, 0.9836].
    auto a = binomial_interval(0, 10);
    EXPECT_NEAR(a[0], 0.0, 1e-12);
    EXPECT_NEAR(a[1], 0.30850, 1e-4);
    a = binomial_interval(5, 10);
    EXPECT_NEAR(a[0], 0.18709, 1e-4);
    EXPECT_NEAR(a[1], 0.81291, 1e-4);
    a = binomial_interval(95, 100);
    EXPECT_NEAR(a[0], 0.88716, 1e-4);
    EXPECT_NEAR(a[1], 0.98357, 1e-4);
}

TEST(Chi2UpperTail, MatchesTableValues) {
    EXPECT_NEAR(chi2_upper_tail(3.841459, 1), 0.05, 1e-6);
    EXPECT_NEAR(chi2_upper_tail(16.918978, 9), 0.05, 1e-6);
    EXPECT_NEAR(chi2_upper_tail(2.0 * 1.0, 2), std::exp(-1.0), 1e-12);  // chi2_2 tail is exp(-x/2)
}

namespace {

// d2 of n points drawn from N(0, S_true) measured under S_used.
std::vector<double> draw_d2(int n, const Covariance2& truth, const Covariance2& used, std::uint64_t seed) {
    Rng rng(seed);
    const double a = std::sqrt(truth.var_east_m2);
    const double b = truth.cov_m2 / a;
    const double c = std::sqrt(truth.var_north_m2 - b * b);
    std::vector<double> d2;
    for (int i = 0; i < n; ++i) {
        const double w1 = rng.normal(), w2 = rng.normal();
        d2.push_back(mahalanobis2(a * w1, b * w1 + c * w2, used));
    }
    return d2;
}

}  // namespace

TEST(SummarizeD2, CalibratedSamplesHoldTheirNominalCoverageAndAFlatPit) {
    const Covariance2 s{2.0e6, 5.0e5, -4.0e5};
    const auto d2 = draw_d2(20000, s, s, 5);
    const auto r = summarize_d2(d2, {0.5, 0.9, 0.99, 0.997}, 10);
    ASSERT_EQ(r.coverage.size(), 4u);
    for (const auto& c : r.coverage) {
        EXPECT_LT(std::abs(c.z), 3.5) << c.nominal << ": " << c.observed;
        EXPECT_LE(c.interval[0], c.observed);
        EXPECT_GE(c.interval[1], c.observed);
    }
    EXPECT_NEAR(r.mean_half_d2, 1.0, 0.03);
    EXPECT_GT(r.pit_p_value, 0.001);
    long total = 0;
    for (long k : r.pit_counts) total += k;
    EXPECT_EQ(total, 20000);
}

TEST(SummarizeD2, AnEllipseTooSmallUndercoversAndItsPitPilesUpAtOne) {
    const Covariance2 truth{2.0e6, 5.0e5, -4.0e5};
    const Covariance2 half{1.0e6, 2.5e5, -2.0e5};
    const auto r = summarize_d2(draw_d2(5000, truth, half, 6), {0.9, 0.997}, 10);
    // Under S/2, d2 is 2 chi2_2: P(inside at 0.9) = 1 - exp(-k2/4) = 1 - sqrt(0.1) = 0.684.
    EXPECT_NEAR(r.coverage[0].observed, 1.0 - std::sqrt(0.1), 0.02);
    EXPECT_LT(r.coverage[0].z, -10.0);
    EXPECT_NEAR(r.mean_half_d2, 2.0, 0.1);
    EXPECT_LT(r.pit_p_value, 1e-6);
    EXPECT_GT(r.pit_counts.back(), 2 * r.pit_counts.front());
}

TEST(SummarizeD2, RefusesEmptySamplesAndBadProbabilities) {
    EXPECT_THROW(summarize_d2({}, {0.9}), DataError);
    EXPECT_THROW(summarize_d2({1.0}, {1.0}), DataError);
    EXPECT_THROW(summarize_d2({1.0}, {0.5}, 1), DataError);
}
