#include "model/error_draw.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace bdisp::model;

namespace {
PropagationModels models() {
    PropagationModels m;
    m.u = {4.0, 1500.0};
    m.v = {2.0, 1000.0};
    m.t = {0.5, 1200.0};
    m.p = {100.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    return m;
}
}  // namespace

TEST(ErrorDraw, SameSeedAndRunGiveTheSameDrawAndRunsDiffer) {
    const auto a = draw_errors_along_altitude(models(), 0, 30000, 25, 11, 7);
    const auto b = draw_errors_along_altitude(models(), 0, 30000, 25, 11, 7);
    const auto c = draw_errors_along_altitude(models(), 0, 30000, 25, 11, 8);
    EXPECT_EQ(a.du_m_s, b.du_m_s);
    EXPECT_EQ(a.dm_kg, b.dm_kg);
    EXPECT_NE(a.du_m_s, c.du_m_s);
}

TEST(ErrorDraw, StatisticsOverRunsMatchTheModels) {
    const PropagationModels m = models();
    const int runs = 4000;
    double s_u0 = 0, s_u0u1 = 0, s_p = 0, s_m = 0;
    for (int r = 0; r < runs; ++r) {
        const auto d = draw_errors_along_altitude(m, 0, 3000, 25, 3, r);
        const auto a = d.at(1000.0), b = d.at(2500.0);
        s_u0 += a.du_m_s * a.du_m_s;
        s_u0u1 += a.du_m_s * b.du_m_s;
        s_p += a.dp_pa * a.dp_pa;
        s_m += d.dm_kg * d.dm_kg;
    }
    const double tol = 4.0 * std::sqrt(2.0 / runs);  // relative standard error of a variance, 4 sigma
    EXPECT_NEAR(s_u0 / runs / m.u.r0, 1.0, tol);
    EXPECT_NEAR(s_u0u1 / runs, m.u.r0 * std::exp(-1500.0 / 1500.0), 4.0 * m.u.r0 / std::sqrt(runs));
    EXPECT_NEAR(s_p / runs / m.p.r0, 1.0, tol);
    EXPECT_NEAR(s_m / runs / (5.28 * 5.28), 1.0, tol);
}

TEST(ErrorDraw, TimeFilterHasTheVarianceAndTimeConstantOfThePaper) {
    // Constant Vz = 5 m/s: tau = Z/Vz, so R(dt) = R0 exp(-dt Vz / Z), the same as in altitude.
    std::vector<double> t, vz;
    for (int i = 0; i <= 600; ++i) t.push_back(10.0 * i), vz.push_back(5.0);
    const PropagationModels m = models();
    const int runs = 4000;
    double s0 = 0, s01 = 0;
    for (int r = 0; r < runs; ++r) {
        const auto d = draw_errors_along_time(m, t, vz, 5, r);
        s0 += d.du_m_s[100] * d.du_m_s[100];
        s01 += d.du_m_s[100] * d.du_m_s[130];  // 300 s apart = 1500 m = Z
    }
    EXPECT_NEAR(s0 / runs / m.u.r0, 1.0, 4.0 * std::sqrt(2.0 / runs));
    EXPECT_NEAR(s01 / runs, m.u.r0 * std::exp(-1.0), 4.0 * m.u.r0 / std::sqrt(runs));
}

// ErrorDraw::at finds the sample below x from a guess and a walk: the same interpolation, bit for bit, as
// the binary search (std::upper_bound) on even, uneven and repeated coordinates, at and between them.
TEST(ErrorDraw, AtInterpolatesBetweenTheSamplesAsTheBinarySearchDoes) {
    for (const std::vector<double>& c : std::vector<std::vector<double>>{{-100.0, -50.0, 0.0, 50.0, 100.0, 150.0},
                                                                         {0.0, 1.0, 1.5, 10.0, 10.5, 400.0, 401.0},
                                                                         {0.0, 2.0, 2.0, 2.0, 3.0, 9.0},
                                                                         {5.0, 6.0}}) {
        ErrorDraw d;
        d.coordinate = c;
        for (std::size_t i = 0; i < c.size(); ++i) {
            d.du_m_s.push_back(std::sin(static_cast<double>(i)));
            d.dv_m_s.push_back(0.5 * static_cast<double>(i));
            d.dt_k.push_back(-static_cast<double>(i * i));
            d.dp_pa.push_back(std::cos(static_cast<double>(i)));
        }
        std::vector<double> xs = c;
        for (int k = 0; k <= 1000; ++k) xs.push_back(c.front() - 1.0 + (c.back() - c.front() + 2.0) * k / 1000.0);
        for (const double x : xs) {
            ErrorDraw::Values want{};
            if (x <= c.front()) {
                want = {d.du_m_s.front(), d.dv_m_s.front(), d.dt_k.front(), d.dp_pa.front()};
            } else if (x >= c.back()) {
                want = {d.du_m_s.back(), d.dv_m_s.back(), d.dt_k.back(), d.dp_pa.back()};
            } else {
                const std::size_t i = static_cast<std::size_t>(std::upper_bound(c.begin(), c.end(), x) - c.begin()) - 1;
                const double f = (x - c[i]) / (c[i + 1] - c[i]);
                auto lerp = [&](const std::vector<double>& v) { return v[i] + f * (v[i + 1] - v[i]); };
                want = {lerp(d.du_m_s), lerp(d.dv_m_s), lerp(d.dt_k), lerp(d.dp_pa)};
            }
            const ErrorDraw::Values got = d.at(x);
            EXPECT_EQ(got.du_m_s, want.du_m_s) << x;
            EXPECT_EQ(got.dv_m_s, want.dv_m_s) << x;
            EXPECT_EQ(got.dt_k, want.dt_k) << x;
            EXPECT_EQ(got.dp_pa, want.dp_pa) << x;
        }
    }
}
