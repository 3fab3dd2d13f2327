#include "core/error.hpp"
#include "core/random.hpp"
#include "model/ellipse.hpp"
#include "model/error_propagation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

using namespace bdisp;
using namespace bdisp::model;

namespace {

// ∫0^H ∫0^H exp(-|z1 - z2|/Z) dz1 dz2 = 2 Z H − 2 Z² (1 − exp(−H/Z)).
double exponential_double_integral(double h, double z) { return 2 * z * h - 2 * z * z * (1 - std::exp(-h / z)); }

AscentSamples uniform_ascent(double top_m, double dz_m, double v_east, double v_north, double v_up) {
    AscentSamples a;
    for (double z = 0; z <= top_m + 1e-9; z += dz_m) {
        a.altitude_m.push_back(z);
        a.v_east_m_s.push_back(v_east);
        a.v_north_m_s.push_back(v_north);
        a.v_up_m_s.push_back(v_up);
        a.dvz_dp.push_back(-v_up / (6 * 1000.0));  // Eq. (13) at p = 1000 Pa: -Vz/(6p)
        a.dvz_dt.push_back(0.01);
        a.dvz_dm.push_back(0.004);
    }
    return a;
}

// n samples 5-45 m apart, a jet of `jet_m_s` and noisy winds, rates and sensitivities.
AscentSamples irregular_ascent(std::uint64_t seed, int n, double jet_m_s) {
    Rng rng(seed);
    AscentSamples a;
    double z = 0;
    for (int i = 0; i < n; ++i) {
        z += 5.0 + 40.0 * rng.uniform();
        a.altitude_m.push_back(z);
        a.v_east_m_s.push_back(jet_m_s * std::sin(z / 7000.0) + 3.0 * rng.normal());
        a.v_north_m_s.push_back(5.0 * rng.normal());
        a.v_up_m_s.push_back(4.0 + rng.uniform());
        a.dvz_dp.push_back(-1e-4 * (1 + rng.uniform()));
        a.dvz_dt.push_back(0.02 * rng.normal());
        a.dvz_dm.push_back(0.003 + 0.001 * rng.uniform());
    }
    return a;
}

}  // namespace

TEST(ErrorPropagation, WindTermMatchesClosedFormForConstantAscent) {
    const double vz = 5.0, r0 = 4.0, zl = 1500.0, top = 30000.0;
    const AscentSamples a = uniform_ascent(top, 10.0, 20.0, 5.0, vz);
    PropagationModels m;
    m.u = {r0, zl};
    m.v = {2 * r0, 2 * zl};
    for (auto q : {Quadrature::recursive, Quadrature::general}) {
        const auto terms = propagate_errors(a, m, q);
        for (std::size_t i : {std::size_t{100}, std::size_t{1000}, a.altitude_m.size() - 1}) {
            const double h = a.altitude_m[i];
            EXPECT_NEAR(terms[i].east_wind / (r0 / (vz * vz) * exponential_double_integral(h, zl)), 1.0, 1e-5) << h;
            EXPECT_NEAR(terms[i].north_wind / (2 * r0 / (vz * vz) * exponential_double_integral(h, 2 * zl)), 1.0, 1e-5);
        }
    }
}

TEST(ErrorPropagation, PressureTermMatchesClosedForm) {
    const double vz = 5.0, ve = 20.0, r0 = 100.0, zl = 3000.0;
    const AscentSamples a = uniform_ascent(20000.0, 5.0, ve, 0.0, vz);
    PropagationModels m;
    m.p = {r0, zl};
    const auto terms = propagate_errors(a, m, Quadrature::recursive);
    const double g = -ve / (vz * vz) * a.dvz_dp[0];
    EXPECT_NEAR(terms.back().east_p / (g * g * r0 * exponential_double_integral(20000.0, zl)), 1.0, 1e-6);
    EXPECT_DOUBLE_EQ(terms.back().north_p, 0.0);
}

TEST(ErrorPropagation, RecursionEqualsGeneralQuadratureOnAnIrregularAscent) {
    const AscentSamples a = irregular_ascent(5, 800, 30.0);
    PropagationModels m;
    m.u = {4.0, 1200.0};
    m.v = {3.0, 900.0};
    m.t = {0.6, 1100.0};
    m.p = {200.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    m.uv_correlation = 0.3;
    const auto r = propagate_errors(a, m, Quadrature::recursive);
    const auto g = propagate_errors(a, m, Quadrature::general);
    for (std::size_t i = 0; i < r.size(); i += 37) {
        EXPECT_NEAR(r[i].var_east_m2(), g[i].var_east_m2(), 1e-10 * g[i].var_east_m2() + 1e-9);
        EXPECT_NEAR(r[i].var_north_m2(), g[i].var_north_m2(), 1e-10 * g[i].var_north_m2() + 1e-9);
        EXPECT_NEAR(r[i].cov_east_north_m2(), g[i].cov_east_north_m2(), 1e-10 * std::abs(g[i].var_east_m2()) + 1e-9);
    }
}

TEST(ErrorPropagation, GasMassTermIsSquaredIntegralTimesVariance) {
    // V_E linear in altitude and constant Vz, dVz/dM: the integrand is linear, so the trapezoid
    // rule is exact and ∫ a dz has a closed form.
    AscentSamples a = uniform_ascent(30000.0, 50.0, 0.0, 0.0, 5.0);
    for (std::size_t i = 0; i < a.altitude_m.size(); ++i) a.v_east_m_s[i] = 5.0 + 1e-3 * a.altitude_m[i];
    PropagationModels m;
    m.sigma_gas_mass_kg = 792 * 0.02 / 3;  // the paper's 5.28 kg
    const auto terms = propagate_errors(a, m, Quadrature::recursive);
    const double h = 30000.0, vz = 5.0, dvdm = a.dvz_dm[0];
    const double integral = -(dvdm / (vz * vz)) * (5.0 * h + 0.5e-3 * h * h);
    EXPECT_NEAR(terms.back().east_m / (integral * integral * m.sigma_gas_mass_kg * m.sigma_gas_mass_kg), 1.0, 1e-12);
}

TEST(ErrorPropagation, DriftDueEastGivesNoCrossCovarianceAndAnAxisAlignedEllipse) {
    const AscentSamples a = uniform_ascent(30000.0, 20.0, 25.0, 0.0, 5.0);
    PropagationModels m;
    m.u = {4, 1500};
    m.v = {4, 1500};
    m.t = {1, 1200};
    m.p = {100, 3000};
    m.sigma_gas_mass_kg = 5.28;
    const auto t = propagate_errors(a, m, Quadrature::recursive).back();
    EXPECT_EQ(t.cov_east_north_m2(), 0.0);
    const Ellipse e = covariance_ellipse(t.var_east_m2(), t.var_north_m2(), t.cov_east_north_m2(), 3.0);
    EXPECT_NEAR(e.azimuth_deg, 90.0, 1e-9);  // east: the along-drift terms add to the east variance
    EXPECT_NEAR(e.semi_major_m, 3.0 * std::sqrt(t.var_east_m2()), 1e-6);
}

TEST(ErrorPropagation, GasMassAloneOnA45DegreeDriftIsFullyCorrelated) {
    const AscentSamples a = uniform_ascent(30000.0, 20.0, 15.0, 15.0, 5.0);
    PropagationModels m;
    m.sigma_gas_mass_kg = 5.28;
    const auto t = propagate_errors(a, m, Quadrature::general).back();
    EXPECT_NEAR(t.cov_east_north_m2() / std::sqrt(t.var_east_m2() * t.var_north_m2()), 1.0, 1e-12);
    const Ellipse e = covariance_ellipse(t.var_east_m2(), t.var_north_m2(), t.cov_east_north_m2(), 3.0);
    EXPECT_NEAR(e.azimuth_deg, 45.0, 1e-6);
    EXPECT_NEAR(e.semi_minor_m, 0.0, 1e-6 * e.semi_major_m);
}

TEST(ErrorPropagation, RejectsNonPositiveAscentRate) {
    AscentSamples a = uniform_ascent(1000.0, 100.0, 1.0, 1.0, 5.0);
    a.v_up_m_s[5] = 0.0;
    PropagationModels m;
    EXPECT_THROW(propagate_errors(a, m, Quadrature::recursive), DataError);
}

TEST(Ellipse, ScaleGivesTheProbabilityOfA2DGaussian) {
    EXPECT_NEAR(ellipse_scale_for_probability(1 - std::exp(-4.5)), 3.0, 1e-12);  // k = 3 <-> P = 0.98889
    EXPECT_THROW(ellipse_scale_for_probability(1.0), DataError);
    EXPECT_THROW(ellipse_scale_for_probability(0.0), DataError);
    // Coverage of correlated Gaussian samples by the covariance ellipse: P within 4 binomial sigmas.
    const double se = 3000, sn = 1500, rho = 0.6, p = 0.9;
    const Ellipse e = covariance_ellipse(se * se, sn * sn, rho * se * sn, ellipse_scale_for_probability(p));
    Rng rng(9);
    const int n = 100000;
    int in = 0;
    for (int i = 0; i < n; ++i) {
        const double a = rng.normal(), b = rng.normal();
        const double east = se * a, north = sn * (rho * a + std::sqrt(1 - rho * rho) * b);
        in += inside(e, east, north) ? 1 : 0;
    }
    EXPECT_NEAR(static_cast<double>(in) / n, p, 4 * std::sqrt(p * (1 - p) / n));
}

TEST(Ellipse, OutlinePointsLieOnTheEllipse) {
    const Ellipse e{5000, 2000, 30, 3};
    for (const auto& [east, north] : ellipse_outline(e, 36)) {
        EXPECT_TRUE(inside(Ellipse{e.semi_major_m * 1.000001, e.semi_minor_m * 1.000001, 30, 3}, east, north));
        EXPECT_FALSE(inside(Ellipse{e.semi_major_m * 0.999, e.semi_minor_m * 0.999, 30, 3}, east, north));
    }
}

TEST(ErrorPropagation, OnePassIntoAReusedBufferEqualsEachTermIntegratedAlone) {
    const AscentSamples a = irregular_ascent(11, 500, 20.0);
    PropagationModels m;
    m.u = {4.0, 1200.0};
    m.v = {3.0, 900.0};
    m.t = {0.6, 1100.0};
    m.p = {200.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    m.uv_correlation = -0.4;
    // The integrands of Eq. (9), term by term through the public single-term recursion.
    const std::size_t n = a.altitude_m.size();
    std::vector<double> gw(n), ep(n), et(n), em(n), np(n), nt(n), nm(n);
    for (std::size_t i = 0; i < n; ++i) {
        const double vz = a.v_up_m_s[i], be = -a.v_east_m_s[i] / (vz * vz), bn = -a.v_north_m_s[i] / (vz * vz);
        gw[i] = 1.0 / vz;
        ep[i] = be * a.dvz_dp[i];
        et[i] = be * a.dvz_dt[i];
        em[i] = be * a.dvz_dm[i];
        np[i] = bn * a.dvz_dp[i];
        nt[i] = bn * a.dvz_dt[i];
        nm[i] = bn * a.dvz_dm[i];
    }
    const auto& zz = a.altitude_m;
    const double inf = std::numeric_limits<double>::infinity(), r_m = m.sigma_gas_mass_kg * m.sigma_gas_mass_kg;
    const double r_uv = m.uv_correlation * std::sqrt(m.u.r0 * m.v.r0), z_uv = 0.5 * (m.u.z_m + m.v.z_m);
    const std::vector<std::vector<double>> expect{cumulative_double_integral_exponential(zz, gw, gw, m.u.r0, m.u.z_m),
                                                  cumulative_double_integral_exponential(zz, ep, ep, m.p.r0, m.p.z_m),
                                                  cumulative_double_integral_exponential(zz, et, et, m.t.r0, m.t.z_m),
                                                  cumulative_double_integral_exponential(zz, em, em, r_m, inf),
                                                  cumulative_double_integral_exponential(zz, gw, gw, m.v.r0, m.v.z_m),
                                                  cumulative_double_integral_exponential(zz, np, np, m.p.r0, m.p.z_m),
                                                  cumulative_double_integral_exponential(zz, nt, nt, m.t.r0, m.t.z_m),
                                                  cumulative_double_integral_exponential(zz, nm, nm, r_m, inf),
                                                  cumulative_double_integral_exponential(zz, gw, gw, r_uv, z_uv),
                                                  cumulative_double_integral_exponential(zz, ep, np, m.p.r0, m.p.z_m),
                                                  cumulative_double_integral_exponential(zz, et, nt, m.t.r0, m.t.z_m),
                                                  cumulative_double_integral_exponential(zz, em, nm, r_m, inf)};
    std::vector<PositionErrorTerms> out(2 * n);  // a larger buffer from an earlier, longer ascent
    propagate_errors(a, m, Quadrature::recursive, out);
    ASSERT_EQ(out.size(), n);
    for (std::size_t i = 0; i < n; ++i) {
        const PositionErrorTerms& t = out[i];
        const double got[12] = {t.east_wind, t.east_p,  t.east_t,     t.east_m,  t.north_wind, t.north_p,
                                t.north_t,   t.north_m, t.cross_wind, t.cross_p, t.cross_t,    t.cross_m};
        for (std::size_t k = 0; k < 12; ++k)
            ASSERT_NEAR(got[k], expect[k][i], 1e-12 * std::abs(expect[k][i]) + 1e-300) << "term " << k << " at " << i;
    }
}
