// The temporal statistic (correlation of a run's errors between its steps, fitted exp(-dt/tau))
// on pairs whose errors are an injected AR(1) in time with a known tau (docs/stats.md).

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/site_profile.hpp"
#include "stats/temporal_correlation.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::stats;

namespace {

// An analysis column every 500 m from 0 to 36 km, isothermal (p exactly exponential in z).
SiteProfile column(UtcSeconds base, double step_h, ProfileKind kind) {
    SiteProfile p;
    p.key.kind = kind;
    p.key.base_time = base;
    p.key.step_h = step_h;
    p.level_type = "isobaric";
    for (double z = 0.0; z <= 36000.0; z += 500.0)
        p.levels.push_back({101325.0 * std::exp(-z / 7000.0), z, 10.0, 0.0, 250.0});
    return p;
}

}  // namespace

TEST(FitTemporalTau, RecoversTauFromExactExponentialPoints) {
    std::vector<double> lag{6, 12, 18, 24}, rho, w{4, 3, 2, 1};
    for (double l : lag) rho.push_back(std::exp(-l / 30.0));
    const auto [tau, rmse] = fit_temporal_tau(lag, rho, w);
    EXPECT_NEAR(tau, 30.0, 1e-4);
    EXPECT_LT(rmse, 1e-8);
    EXPECT_THROW(fit_temporal_tau(lag, rho, {0, 0, 0, 0}), DataError);
}

TEST(TemporalAccumulator, RecoversTheInjectedTauWithAnIntervalThatHoldsIt) {
    StatsOptions o;
    o.n_bootstrap = 200;
    o.block_days = 7.0;
    TemporalAccumulator acc(o);
    const std::vector<double> steps{6, 12, 18, 24, 30};
    const double tau_h = 24.0;
    Rng rng(42);
    const std::size_t n_alt = acc.altitudes_m().size();
    ASSERT_EQ(n_alt, 36u);  // 0..35 km every 1 km
    for (int day = 0; day < 300; ++day) {
        const UtcSeconds base = 1167609600 + day * seconds_per_day;
        // Per level and variable an AR(1) over the steps: e_{k+1} = a e_k + sqrt(1 - a^2) w.
        const auto an = column(base, 0.0, ProfileKind::analysis);
        std::vector<std::array<double, 3>> e(an.levels.size());
        for (auto& x : e)
            for (double& v : x) v = rng.normal();
        for (std::size_t s = 0; s < steps.size(); ++s) {
            if (s > 0) {
                const double a = std::exp(-(steps[s] - steps[s - 1]) / tau_h);
                for (auto& x : e)
                    for (double& v : x) v = a * v + std::sqrt(1.0 - a * a) * rng.normal();
            }
            auto fc = column(base, steps[s], ProfileKind::forecast);
            for (std::size_t k = 0; k < fc.levels.size(); ++k) {
                fc.levels[k].u_m_s += 2.0 * e[k][0];
                fc.levels[k].v_m_s += 2.0 * e[k][1];
                fc.levels[k].temperature_k += 0.8 * e[k][2];
            }
            ASSERT_TRUE(acc.add(fc, an));
        }
    }
    // Six nominal 95% intervals (u, v, T at two leads; p has no error): at least 4 hold the truth
    // with probability 0.998 if they were independent (binomial(6, 0.95)); all 6 with 0.74.
    int n_intervals = 0, n_hold = 0;
    for (double lead : {6.0, 18.0}) {
        const auto models = acc.fit(lead, 10);
        ASSERT_FALSE(models.empty());
        for (const auto& m : models) {
            if (m.variable == Variable::p) continue;  // no pressure error injected: rho undefined or 0
            EXPECT_NEAR(m.tau_h, tau_h, 0.1 * tau_h) << to_string(m.variable) << " lead " << lead;
            ASSERT_TRUE(std::isfinite(m.tau_ci_h[0]) && std::isfinite(m.tau_ci_h[1]));
            EXPECT_LT(m.tau_ci_h[0], m.tau_h);
            EXPECT_GT(m.tau_ci_h[1], m.tau_h);
            ++n_intervals;
            n_hold += m.tau_ci_h[0] <= tau_h && m.tau_ci_h[1] >= tau_h;
            EXPECT_EQ(m.n_runs, 300);
            ASSERT_EQ(m.lag_h.size(), 4u);
            EXPECT_NEAR(m.rho[0], std::exp(-6.0 / tau_h), 0.03);
        }
    }
    EXPECT_EQ(n_intervals, 6);
    EXPECT_GE(n_hold, 4);
    // A step no run holds gives no model.
    EXPECT_TRUE(acc.fit(42.0).empty());
}

// Two accumulators over disjoint pairs, one merged into the other from bytes (what a rank of
// `mpirun bdisp stats` sends), fit what one accumulator over all pairs fits, to the bit.
TEST(TemporalAccumulator, MergeOfBytesEqualsOneAccumulatorOverAllPairs) {
    StatsOptions o;
    o.n_bootstrap = 20;
    TemporalAccumulator all(o), even(o), odd(o);
    Rng rng(7);
    long i = 0;
    for (int day = 0; day < 40; ++day) {
        const UtcSeconds base = 1167609600 + day * seconds_per_day;
        const auto an = column(base, 0.0, ProfileKind::analysis);
        for (double step : {6.0, 12.0, 18.0}) {
            auto fc = column(base, step, ProfileKind::forecast);
            for (auto& l : fc.levels) l.u_m_s += rng.normal();
            all.add(fc, an);
            (i++ % 2 == 0 ? even : odd).add(fc, an);
        }
    }
    even.merge_bytes(odd.to_bytes());
    const auto a = all.fit(6.0, 10), b = even.fit(6.0, 10);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_FALSE(a.empty());
    for (std::size_t k = 0; k < a.size(); ++k) {
        EXPECT_EQ(b[k].tau_h, a[k].tau_h);
        EXPECT_EQ(b[k].n_runs, a[k].n_runs);
        for (std::size_t j = 0; j < 2; ++j)
            if (!std::isnan(a[k].tau_ci_h[j])) {
                EXPECT_EQ(b[k].tau_ci_h[j], a[k].tau_ci_h[j]);
            }
    }
    EXPECT_THROW(even.merge_bytes("short"), DataError);
}
