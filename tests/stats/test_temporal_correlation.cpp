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

// 200 bootstrap replicates in blocks of a week: what the tests' intervals are drawn with.
StatsOptions weekly_bootstrap() {
    StatsOptions o;
    o.n_bootstrap = 200;
    o.block_days = 7.0;
    return o;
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
    TemporalAccumulator acc(weekly_bootstrap());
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

// The forecast carries its errors at levels whose altitudes move between its steps (as pressure
// levels do with the weather). The error field is separable, exp(-|dz|/Z) exp(-dt/tau), so the
// error interpolated to a fixed altitude from levels that moved decorrelates faster than the field:
// uncorrected, tau comes out low and its interval misses; with the altitude scale Z the geometry's
// own correlation is divided out and tau is recovered with intervals that hold it.
TEST(TemporalAccumulator, DividesOutTheCorrelationThatMovingLevelsTakeAway) {
    TemporalAccumulator acc(weekly_bootstrap());
    const std::vector<double> steps{6, 12, 18, 24, 30};
    const double tau_h = 24.0, z_m = 800.0, grid_m = 10.0, spacing_m = 1000.0;
    const std::size_t n_grid = 4101;  // -2..39 km every 10 m
    Rng rng(2024);
    // One exponential process on the fine grid: an exact AR(1) in altitude.
    auto draw = [&](std::vector<double>& x) {
        const double phi = std::exp(-grid_m / z_m);
        x[0] = rng.normal();
        for (std::size_t j = 1; j < n_grid; ++j) x[j] = phi * x[j - 1] + std::sqrt(1.0 - phi * phi) * rng.normal();
    };
    std::vector<std::vector<double>> e(3, std::vector<double>(n_grid)), fresh(3, std::vector<double>(n_grid));
    const double sigma[3] = {2.0, 2.0, 0.8};
    for (int day = 0; day < 300; ++day) {
        const UtcSeconds base = 1167609600 + day * seconds_per_day;
        const auto an = column(base, 0.0, ProfileKind::analysis);
        for (auto& x : e) draw(x);
        for (std::size_t s = 0; s < steps.size(); ++s) {
            if (s > 0) {
                const double a = std::exp(-(steps[s] - steps[s - 1]) / tau_h);
                for (std::size_t var = 0; var < 3; ++var) {
                    draw(fresh[var]);
                    for (std::size_t j = 0; j < n_grid; ++j)
                        e[var][j] = a * e[var][j] + std::sqrt(1.0 - a * a) * fresh[var][j];
                }
            }
            // Levels every 1 km, all moved by one offset of this step, a multiple of the grid in -400..400 m.
            const double shift_m = grid_m * std::floor(rng.uniform() * 81.0) - 400.0;
            SiteProfile fc = column(base, steps[s], ProfileKind::forecast);
            fc.levels.clear();
            for (double z0 = -1000.0; z0 <= 37000.0; z0 += spacing_m) {
                const double z = z0 + shift_m;
                const auto j = static_cast<std::size_t>(std::lround((z + 2000.0) / grid_m));
                fc.levels.push_back({101325.0 * std::exp(-z / 7000.0), z, 10.0 + sigma[0] * e[0][j], sigma[1] * e[1][j],
                                     250.0 + sigma[2] * e[2][j]});
            }
            ASSERT_TRUE(acc.add(fc, an));
        }
    }
    AltitudeScales scales, uncertain;
    Rng spread(99);
    for (double s : steps) {
        scales[s].z_m = {z_m, z_m, z_m, std::numeric_limits<double>::quiet_NaN()};
        // The same Z with bootstrap replicates scattered by 10 %: tau's interval carries that too.
        uncertain[s] = scales[s];
        for (int r = 0; r < weekly_bootstrap().n_bootstrap; ++r) {
            const double z = z_m * (1.0 + 0.1 * spread.normal());
            uncertain[s].replicates_m.push_back({z, z, z, std::numeric_limits<double>::quiet_NaN()});
        }
    }
    int n_hold = 0, n_hold_uncorrected = 0, n = 0;
    for (double lead : {6.0, 18.0}) {
        const auto corrected = acc.fit(lead, 10, scales), uncorrected = acc.fit(lead, 10),
                   wider = acc.fit(lead, 10, uncertain);
        ASSERT_EQ(wider.size(), corrected.size());
        ASSERT_EQ(corrected.size(), uncorrected.size());
        for (std::size_t i = 0; i < corrected.size(); ++i) {
            const TemporalModel &c = corrected[i], &u = uncorrected[i];
            if (c.variable == Variable::p) continue;  // no pressure error injected
            ++n;
            std::cerr << to_string(c.variable) << " lead " << lead << ": tau " << c.tau_h << " [" << c.tau_ci_h[0]
                      << ", " << c.tau_ci_h[1] << "], uncorrected " << u.tau_h << " [" << u.tau_ci_h[0] << ", "
                      << u.tau_ci_h[1] << "], with Z's spread [" << wider[i].tau_ci_h[0] << ", " << wider[i].tau_ci_h[1]
                      << "], geometry at 6 h " << c.geometry[0] << "\n";
            EXPECT_NEAR(c.tau_h, tau_h, 0.1 * tau_h);
            EXPECT_EQ(wider[i].tau_h, c.tau_h);  // the replicates' Z moves the interval only
            EXPECT_GT(wider[i].tau_ci_h[1] - wider[i].tau_ci_h[0], 1.2 * (c.tau_ci_h[1] - c.tau_ci_h[0]));
            n_hold += c.tau_ci_h[0] <= tau_h && c.tau_ci_h[1] >= tau_h;
            n_hold_uncorrected += u.tau_ci_h[0] <= tau_h && u.tau_ci_h[1] >= tau_h;
            EXPECT_LT(u.tau_h, 0.9 * tau_h);  // the effect is there to be corrected
            for (double g : c.geometry) EXPECT_LT(g, 0.99);
            for (double g : u.geometry) EXPECT_EQ(g, 1.0);
        }
    }
    EXPECT_EQ(n, 6);
    EXPECT_GE(n_hold, 4);
    EXPECT_EQ(n_hold_uncorrected, 0);
}

// The pooled correlation and the geometry's G at each lag against a direct evaluation of the formulas of
// docs/stats.md ("Correlation in time") from the profiles: two-pass means per altitude, g_LL' summed over the
// two stencils' levels, no block sums. Levels every 700 m moved by a different offset at each step.
TEST(TemporalAccumulator, CorrelationAndGeometryEqualADirectEvaluationOfTheFormulas) {
    StatsOptions o;
    o.n_bootstrap = 0;
    o.block_days = 3.0;
    TemporalAccumulator acc(o);
    const std::vector<double> steps{6, 12, 24};
    const double z_m = 900.0;
    const std::vector<double>& alt = acc.altitudes_m();
    Rng rng(7);
    // errors[run][step][k][v] at the fixed altitudes and the forecast's stencils there, kept for the check.
    std::vector<std::vector<std::vector<VariableValues>>> errors;
    std::vector<std::vector<std::vector<InterpolationStencil>>> stencils;
    for (int day = 0; day < 40; ++day) {
        const UtcSeconds base = 1167609600 + day * seconds_per_day;
        const auto an = column(base, 0.0, ProfileKind::analysis);
        const auto an_values = interpolate_profile(an, alt);
        errors.emplace_back();
        stencils.emplace_back();
        double common = rng.normal();
        for (double step : steps) {
            SiteProfile fc = column(base, step, ProfileKind::forecast);
            fc.levels.clear();
            const double shift_m = 300.0 * (rng.uniform() - 0.5);
            common = 0.8 * common + 0.6 * rng.normal();
            for (double z0 = -1400.0; z0 <= 37000.0; z0 += 700.0) {
                const double z = z0 + shift_m;
                fc.levels.push_back({101325.0 * std::exp(-z / 7000.0), z, 10.0 + common + rng.normal(),
                                     common - 0.5 * rng.normal(), 250.0 + 0.3 * common + 0.2 * rng.normal()});
            }
            ASSERT_TRUE(acc.add(fc, an));
            const auto f = interpolate_profile(fc, alt);
            errors.back().emplace_back(f.size());
            for (std::size_t k = 0; k < f.size(); ++k)
                for (std::size_t v = 0; v < n_variables; ++v) errors.back().back()[k][v] = f[k][v] - an_values[k][v];
            stencils.back().push_back(interpolation_stencils(fc, alt));
        }
    }
    AltitudeScales scales;
    for (double s : steps) scales[s].z_m = {z_m, z_m, z_m, std::numeric_limits<double>::quiet_NaN()};
    auto g = [&](const InterpolationStencil& a, const InterpolationStencil& b) {
        const double wa[2] = {1.0 - a.upper_weight, a.upper_weight}, za[2] = {a.lower_m, a.upper_m};
        const double wb[2] = {1.0 - b.upper_weight, b.upper_weight}, zb[2] = {b.lower_m, b.upper_m};
        double c = 0.0;
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) c += wa[i] * wb[j] * std::exp(-std::abs(za[i] - zb[j]) / z_m);
        return c;
    };
    const std::size_t n_runs = errors.size();
    int n_checked = 0;
    for (std::size_t x = 0; x < steps.size(); ++x) {
        const auto models = acc.fit(steps[x], 10, scales);
        ASSERT_EQ(models.size(), n_variables);
        for (const TemporalModel& m : models) {
            const std::size_t v = index_of(m.variable);
            const bool corrected = m.variable != Variable::p;
            ASSERT_EQ(m.lag_h.size(), 2u);
            for (std::size_t l = 0; l < m.lag_h.size(); ++l) {
                std::size_t y = 0;
                while (y == x || std::abs(steps[y] - steps[x]) != m.lag_h[l]) ++y;
                double cov = 0.0, scale = 0.0, scale_g = 0.0;
                for (std::size_t k = 0; k < alt.size(); ++k) {
                    double mx = 0.0, my = 0.0;
                    for (std::size_t r = 0; r < n_runs; ++r) {
                        mx += errors[r][x][k][v] / static_cast<double>(n_runs);
                        my += errors[r][y][k][v] / static_cast<double>(n_runs);
                    }
                    double cxy = 0.0, vx = 0.0, vy = 0.0, gxy = 0.0, gxx = 0.0, gyy = 0.0;
                    for (std::size_t r = 0; r < n_runs; ++r) {
                        const double a = errors[r][x][k][v] - mx, b = errors[r][y][k][v] - my;
                        cxy += a * b;
                        vx += a * a;
                        vy += b * b;
                        gxy += g(stencils[r][x][k], stencils[r][y][k]);
                        gxx += g(stencils[r][x][k], stencils[r][x][k]);
                        gyy += g(stencils[r][y][k], stencils[r][y][k]);
                    }
                    const double g_k = corrected ? gxy / std::sqrt(gxx * gyy) : 1.0;
                    cov += cxy;
                    scale += std::sqrt(vx * vy);
                    scale_g += g_k * std::sqrt(vx * vy);
                }
                EXPECT_NEAR(m.rho[l], cov / scale_g, 1e-12 * std::abs(cov / scale_g))
                    << to_string(m.variable) << " lead " << steps[x] << " lag " << m.lag_h[l];
                EXPECT_NEAR(m.geometry[l], scale_g / scale, 1e-12 * (scale_g / scale));
                if (corrected) {
                    EXPECT_LT(m.geometry[l], 0.999);
                }
                EXPECT_EQ(m.n_pairs[l], 40);
                ++n_checked;
            }
        }
    }
    EXPECT_EQ(n_checked, 3 * 4 * 2);
}
