#include "core/constants.hpp"
#include "model/sensitivity.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp;
using namespace bdisp::model;

namespace {

// A DTFT1-like state in the lower stratosphere.
SteadyAscentInputs state() {
    SteadyAscentInputs in;
    in.pressure_pa = 12000.0;
    in.t_air_k = 216.65;
    in.t_gas_k = 214.0;
    in.gas_mass_kg = 792.0;
    in.gross_mass_kg = 4493.0;
    in.drag_coefficient = 0.5;
    in.geometric_factor_k = 1.2090;
    in.r_gas_j_kg_k = 2078.5;
    in.r_air_j_kg_k = constants::r_air_j_kg_k;
    in.g_m_s2 = 9.78;
    return in;
}

ThermalSteadyInputs thermal_state() {
    ThermalSteadyInputs t;
    t.base = state();
    t.h_w_k = 3.0 * 30000.0;
    t.t_film_k = 218.0;
    t.cv_gas_j_kg_k = 3121.5;
    t.gamma_gas = (3121.5 + 2078.5) / 3121.5;
    return t;
}

template <class F>
double central(F f, double x, double h) {
    return (f(x + h) - f(x - h)) / (2.0 * h);
}

void expect_rel(double a, double b, double tol) { EXPECT_LE(std::abs(a - b), tol * std::abs(b)) << a << " vs " << b; }

}  // namespace

TEST(Eq11, EqualsTheForceBalanceWithDragOnKVolTwoThirds) {
    // Independent form: 1/2 rho C_D k vol^(2/3) V^2 = (rho vol - M_gross - M_gas) g.
    const SteadyAscentInputs in = state();
    const double rho = in.pressure_pa / (in.r_air_j_kg_k * in.t_air_k);
    const double vol = in.gas_mass_kg * in.r_gas_j_kg_k * in.t_gas_k / in.pressure_pa;
    const double v2 = 2.0 * (rho * vol - in.gross_mass_kg - in.gas_mass_kg) * in.g_m_s2 /
                      (rho * in.drag_coefficient * in.geometric_factor_k * std::pow(vol, 2.0 / 3.0));
    expect_rel(eq11_vz_squared(in), v2, 1e-13);
    SteadyAscentInputs heavy = in;
    heavy.gross_mass_kg = 9000.0;
    EXPECT_LT(eq11_vz_squared(heavy), 0.0);
    EXPECT_TRUE(std::isnan(eq11_ascent_rate_m_s(heavy)));
}

// Eq. (11)'s ascent rate as a function of one of its inputs, the others as in `in`: what a central
// difference of a sensitivity is taken of.
static auto vz_of(const SteadyAscentInputs& in, double SteadyAscentInputs::*input) {
    return [in, input](double value) {
        auto x = in;
        x.*input = value;
        return eq11_ascent_rate_m_s(x);
    };
}

TEST(Eq12to14, EqualFiniteDifferencesOfEq11) {
    const SteadyAscentInputs in = state();
    const Sensitivity s = eq12_14(in);
    const auto vz_p = vz_of(in, &SteadyAscentInputs::pressure_pa);
    const auto vz_t = vz_of(in, &SteadyAscentInputs::t_air_k);
    const auto vz_m = vz_of(in, &SteadyAscentInputs::gas_mass_kg);
    expect_rel(s.dvz_dp, central(vz_p, in.pressure_pa, 1e-3 * in.pressure_pa), 1e-6);
    expect_rel(s.dvz_dt, central(vz_t, in.t_air_k, 1e-3), 1e-6);
    expect_rel(s.dvz_dm, central(vz_m, in.gas_mass_kg, 1e-3), 1e-6);
    expect_rel(s.dvz_dp, -eq11_ascent_rate_m_s(in) / (6.0 * in.pressure_pa), 1e-14);
}

TEST(Eq12to14, HoldAtTroposphericAndNearFloatStates) {
    for (double p : {90000.0, 30000.0, 1500.0}) {
        SteadyAscentInputs in = state();
        in.pressure_pa = p;
        in.t_air_k = 250.0;
        in.t_gas_k = 243.0;
        const Sensitivity s = eq12_14(in);
        const auto vz_t = vz_of(in, &SteadyAscentInputs::t_air_k);
        const auto vz_m = vz_of(in, &SteadyAscentInputs::gas_mass_kg);
        expect_rel(s.dvz_dt, central(vz_t, in.t_air_k, 1e-3), 1e-6);
        expect_rel(s.dvz_dm, central(vz_m, in.gas_mass_kg, 1e-3), 1e-6);
    }
}

TEST(Eq16to17, GWithEq16GasTemperatureIsEq11) {
    const ThermalSteadyInputs t = thermal_state();
    const double vz = 3.0;
    SteadyAscentInputs in = t.base;
    in.t_gas_k = eq16_t_gas_k(t, vz);
    EXPECT_GT(in.t_gas_k, 150.0);
    EXPECT_LT(in.t_gas_k, t.t_film_k);
    expect_rel(eq17_g(t, vz, t.base.gas_mass_kg), eq11_vz_squared(in), 1e-12);
}

TEST(Eq16, IsTheSteadyStateOfEq15) {
    // Q = H (T_film - T_gas) balances the adiabatic term of Eq. (15) at the Eq. (16) temperature.
    const ThermalSteadyInputs t = thermal_state();
    const double vz = 2.5;
    const double tg = eq16_t_gas_k(t, vz);
    const double q = t.h_w_k * (t.t_film_k - tg);
    const double rho_air = t.base.pressure_pa / (t.base.r_air_j_kg_k * t.base.t_air_k);
    const double rho_gas = t.base.pressure_pa / (t.base.r_gas_j_kg_k * tg);
    const double g = t.gamma_gas;
    const double dt = q / (g * t.cv_gas_j_kg_k * t.base.gas_mass_kg) -
                      (g - 1.0) / g * rho_air * t.base.g_m_s2 / (rho_gas * t.base.r_gas_j_kg_k) * vz;
    EXPECT_NEAR(dt, 0.0, 1e-12);
}

TEST(Eq17, AnalyticPartialsEqualFiniteDifferences) {
    const ThermalSteadyInputs t = thermal_state();
    const double vz = 3.0, m = t.base.gas_mass_kg;
    expect_rel(eq17_dg_dvz(t, vz, m), central([&](double v) { return eq17_g(t, v, m); }, vz, 1e-4), 1e-6);
    expect_rel(eq17_dg_dm(t, vz, m), central([&](double x) { return eq17_g(t, vz, x); }, m, 1e-3), 1e-6);
    // The paper's remark after Eq. (18): 1 - G_V / (2 V) > 0 (here G_V < 0).
    EXPECT_GT(1.0 - eq17_dg_dvz(t, vz, m) / (2.0 * vz), 1.0);
}

TEST(Eq18, IsTheImplicitDerivativeOfTheSolutionOfEq17) {
    // Solve V^2 = G(V, M) for V at M and M +- dM by Newton, difference the roots.
    ThermalSteadyInputs t = thermal_state();
    auto solve = [&](double m) {
        ThermalSteadyInputs x = t;
        x.base.gas_mass_kg = m;
        double v = 3.0;
        for (int i = 0; i < 50; ++i) {
            const double f = v * v - eq17_g(x, v, m);
            const double df = 2.0 * v - eq17_dg_dvz(x, v, m);
            v -= f / df;
        }
        return v;
    };
    const double v0 = solve(t.base.gas_mass_kg);
    ASSERT_GT(v0, 0.0);
    const double fd = central(solve, t.base.gas_mass_kg, 1e-2);
    expect_rel(eq18_dvz_dm(t, v0), fd, 1e-6);
}
