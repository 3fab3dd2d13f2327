// The time-correlated error drivers of bdisp synth against their closed-form correlations
// (docs/synth.md, "Errors correlated in time"), and the altitude process built from drivers against
// R0 exp(-|dz|/Z). Sample sizes make the standard error of each correlation below 0.01-0.02.

#include "core/error.hpp"
#include "core/random.hpp"
#include "synth/correlated_errors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

using namespace bdisp;
using namespace bdisp::synth;

namespace {

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    const double n = static_cast<double>(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        sa += a[i];
        sb += b[i];
        saa += a[i] * a[i];
        sbb += b[i] * b[i];
        sab += a[i] * b[i];
    }
    const double ca = saa / n - (sa / n) * (sa / n), cb = sbb / n - (sb / n) * (sb / n);
    return (sab / n - sa * sb / (n * n)) / std::sqrt(ca * cb);
}

}  // namespace

TEST(ValidTimeLattice, IsTheGcdOfStepsBaseHoursAnd24h) {
    EXPECT_EQ(valid_time_lattice_h({6, 18, 30, 42, 54, 66}, {0, 12}), 6);
    EXPECT_EQ(valid_time_lattice_h({12, 24}, {0, 12}), 12);
    EXPECT_EQ(valid_time_lattice_h({12, 24}, {0}), 12);
    EXPECT_EQ(valid_time_lattice_h({6, 9}, {0, 12}), 3);
}

TEST(SeparableTimeDrivers, CorrelationsAlongARunAndAtOneValidTimeAreTheSeparableExponentials) {
    const std::vector<long> steps{6, 18, 30, 42, 54, 66};
    TimeCorrelation tc;
    tc.tau_h = 36.0;
    tc.tau_base_h = 48.0;
    SeparableTimeDrivers d(3, steps, 6, tc, 7);
    const int n_runs = 20000;
    std::map<long, std::vector<double>> by_step;  // driver 1 of run i at each step
    for (int i = 0; i < n_runs; ++i) {
        d.next_run(static_cast<UtcSeconds>(i) * 12 * seconds_per_hour);
        for (long s : steps) by_step[s].push_back(d.at_step(s)[1]);
    }
    // Unit variance at every step.
    for (long s : steps) {
        double ss = 0;
        for (double x : by_step[s]) ss += x * x;
        EXPECT_NEAR(ss / n_runs, 1.0, 0.04) << "step " << s;
    }
    // Along a run: exp(-dt/tau_h).
    for (long s : {18L, 30L, 66L})
        EXPECT_NEAR(correlation(by_step[6], by_step[s]), std::exp(-(s - 6) / 36.0), 0.03) << "lag " << s - 6;
    // Runs 12 h apart at the same valid time: run i step 18 vs run i+1 step 6: exp(-12/tau_base).
    std::vector<double> a, b, c;
    for (int i = 0; i + 1 < n_runs; ++i) {
        a.push_back(by_step[18][i]);
        b.push_back(by_step[6][i + 1]);
        c.push_back(by_step[6][i]);
    }
    EXPECT_NEAR(correlation(a, b), std::exp(-12.0 / 48.0), 0.03);
    // Same step, runs 12 h apart (dv = db = 12 h): the product.
    EXPECT_NEAR(correlation(c, b), std::exp(-12.0 / 36.0) * std::exp(-12.0 / 48.0), 0.03);
    // Two drivers are independent.
    std::vector<double> other;
    SeparableTimeDrivers d2(3, steps, 6, tc, 7);
    for (int i = 0; i < 4000; ++i) {
        d2.next_run(static_cast<UtcSeconds>(i) * 12 * seconds_per_hour);
        other.push_back(d2.at_step(30)[2]);
    }
    std::vector<double> first(by_step[30].begin(), by_step[30].begin() + 4000);
    EXPECT_NEAR(correlation(first, other), 0.0, 0.06);
}

TEST(SeparableTimeDrivers, ZeroTausGiveIndependentDrawsAndBadStepsAreRefused) {
    TimeCorrelation tc;
    tc.tau_h = 0.0;
    tc.tau_base_h = 0.0;
    SeparableTimeDrivers d(1, {6, 12}, 6, tc, 3);
    std::vector<double> x6, x12;
    for (int i = 0; i < 8000; ++i) {
        d.next_run(static_cast<UtcSeconds>(i) * 6 * seconds_per_hour);
        x6.push_back(d.at_step(6)[0]);
        x12.push_back(d.at_step(12)[0]);
    }
    EXPECT_NEAR(correlation(x6, x12), 0.0, 0.05);
    std::vector<double> a(x12.begin(), x12.end() - 1), b(x6.begin() + 1, x6.end());
    EXPECT_NEAR(correlation(a, b), 0.0, 0.05);
    EXPECT_THROW(d.at_step(9), DataError);
    EXPECT_THROW(d.next_run(0), DataError);
}

TEST(ExponentialProcessFromDrivers, CovarianceIsR0ExpMinusDzOverZOnAnIrregularGrid) {
    const FineGrid grid;
    // Altitudes on nodes, between nodes, two in one 50 m interval, and far apart.
    const std::vector<double> z{-1200.0, 100.0, 112.0, 137.5, 1234.5, 3000.0, 5170.0, 31000.3};
    const double r0 = 4.0, length_m = 1500.0;
    const int n = 30000;
    Rng rng(11);
    std::vector<std::vector<double>> x(z.size());
    std::vector<double> drivers(grid.n + z.size());
    for (int i = 0; i < n; ++i) {
        for (double& w : drivers) w = rng.normal();
        const auto v = exponential_process_from_drivers(z, r0, length_m, grid, drivers);
        for (std::size_t k = 0; k < z.size(); ++k) x[k].push_back(v[k]);
    }
    for (std::size_t a = 0; a < z.size(); ++a)
        for (std::size_t b = a; b < z.size(); ++b) {
            double s = 0;
            for (int i = 0; i < n; ++i) s += x[a][i] * x[b][i];
            const double expected = r0 * std::exp(-std::abs(z[a] - z[b]) / length_m);
            EXPECT_NEAR(s / n, expected, 0.025 * r0 * 1.5) << z[a] << " m, " << z[b] << " m";
        }
    EXPECT_THROW(exponential_process_from_drivers(std::vector<double>{70000.0}, r0, length_m, grid, drivers),
                 DataError);
}
