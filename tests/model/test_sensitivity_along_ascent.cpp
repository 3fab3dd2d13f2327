// Analytic (Eqs. 12-14, 18) against numeric (the simulator's own response) sensitivities along
// the sample ascent. The tolerances are the measured agreement, written in docs/model.md.

#include "core/datetime.hpp"
#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace bdisp;
using namespace bdisp::model;

TEST(SensitivityAlongAscent, AnalyticAgreesWithNumeric) {
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const StandardAtmosphereField atm;
    const double t0 = static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "test"));
    SimulationOptions o;
    for (double z = 1000.0; z <= 29000.0; z += 1000.0) o.output_altitudes_m.push_back(z);
    const AscentSimulator sim(b, o);
    const Trajectory t = sim.run(atm, t0);
    ASSERT_EQ(t.points.size(), o.output_altitudes_m.size());
    const double tropopause = wmo_tropopause_m(atm, b.launch_lat_deg, b.launch_lon_deg, t0);
    const auto an = analytic_sensitivities(b, t.points, tropopause);
    const auto nu = numeric_sensitivities(sim, atm, t0, t.points);
    // Ratio analytic / numeric, per regime (extremes over the samples).
    struct Range {
        double lo = 1e300, hi = -1e300;
        void add(double x) {
            lo = std::min(lo, x);
            hi = std::max(hi, x);
        }
    };
    Range tp, tt, tm, sp, st, sm, sm14;
    for (std::size_t i = 0; i < t.points.size(); ++i) {
        const double z = t.points[i].altitude_m;
        std::printf("z=%6.0f  dVz/dp %.4g %.4g  dVz/dT %.4g %.4g  dVz/dM %.4g %.4g\n", z, an[i].dvz_dp, nu[i].dvz_dp,
                    an[i].dvz_dt, nu[i].dvz_dt, an[i].dvz_dm, nu[i].dvz_dm);
        ASSERT_TRUE(std::isfinite(an[i].dvz_dp) && std::isfinite(nu[i].dvz_dp)) << z;
        ASSERT_TRUE(std::isfinite(an[i].dvz_dt) && std::isfinite(nu[i].dvz_dt)) << z;
        ASSERT_TRUE(std::isfinite(an[i].dvz_dm) && std::isfinite(nu[i].dvz_dm)) << z;
        // Signs: more pressure or warmer air slows the ascent, more gas speeds it up.
        EXPECT_LT(nu[i].dvz_dp, 0.0);
        EXPECT_LT(nu[i].dvz_dt, 0.0);
        EXPECT_GT(nu[i].dvz_dm, 0.0);
        const bool below = z <= tropopause;
        (below ? tp : sp).add(an[i].dvz_dp / nu[i].dvz_dp);
        (below ? tt : st).add(an[i].dvz_dt / nu[i].dvz_dt);
        (below ? tm : sm).add(an[i].dvz_dm / nu[i].dvz_dm);
        if (!below) sm14.add(eq12_14(steady_inputs(b, t.points[i])).dvz_dm / nu[i].dvz_dm);
    }
    std::printf("above, Eq. (14) instead of (18): dM %.3f..%.3f\n", sm14.lo, sm14.hi);
    EXPECT_GT(sm14.lo, sm.lo);  // Eq. (18) is closer to the simulator than Eq. (14) above the tropopause
    std::printf(
        "tropopause %.0f m\nbelow: dp %.3f..%.3f dT %.3f..%.3f dM %.3f..%.3f\n"
        "above: dp %.3f..%.3f dT %.3f..%.3f dM %.3f..%.3f\n",
        tropopause, tp.lo, tp.hi, tt.lo, tt.hi, tm.lo, tm.hi, sp.lo, sp.hi, st.lo, st.hi, sm.lo, sm.hi);
    // Measured agreement (docs/model.md, "Analytic against numeric"): below the tropopause Eq. (13)
    // within 30% (within 6% up to 6 km), Eq. (12) overestimates by up to 1.8x, Eq. (14) by up to
    // 3.2x near the tropopause.
    EXPECT_GT(tp.lo, 0.70);
    EXPECT_LT(tp.hi, 1.10);
    EXPECT_GT(tt.lo, 1.00);
    EXPECT_LT(tt.hi, 1.90);
    EXPECT_GT(tm.lo, 1.00);
    EXPECT_LT(tm.hi, 3.5);
    // Above it, with the gas temperature tied to the film within ~100 s, T_gas responds to every
    // perturbation: Eq. (13) underestimates by up to 2.1x, Eq. (12) overestimates 1.7-8.7x, Eq. (18)
    // overestimates 2.3-3.2x (Eq. 14 there: 4.9-7.7x).
    EXPECT_GT(sp.lo, 0.45);
    EXPECT_LT(sp.hi, 0.70);
    EXPECT_GT(st.lo, 1.5);
    EXPECT_LT(st.hi, 9.5);
    EXPECT_GT(sm.lo, 2.0);
    EXPECT_LT(sm.hi, 3.5);
}

TEST(SensitivityAlongAscent, NumericEqualsEq11WhenTheGasIsAtAirTemperature) {
    // Thermal off (T_gas = T_air at every instant): the simulator is Eq. (11) plus a small inertia
    // term, so its numeric derivatives must equal those of Eq. (11) - Eqs. (13) and (14) for p and
    // M, and for T the total derivative with T_gas moving with T_air.
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const StandardAtmosphereField atm;
    const double t0 = static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "test"));
    SimulationOptions o;
    o.thermal = ThermalMode::air;
    for (double z = 2000.0; z <= 28000.0; z += 2000.0) o.output_altitudes_m.push_back(z);
    const AscentSimulator sim(b, o);
    const Trajectory t = sim.run(atm, t0);
    const auto nu = numeric_sensitivities(sim, atm, t0, t.points);
    ASSERT_EQ(nu.size(), 14u);
    for (std::size_t i = 0; i < t.points.size(); ++i) {
        const SteadyAscentInputs in = steady_inputs(b, t.points[i]);
        const Sensitivity an = eq12_14(in);
        auto vz_t = [&](double dt) {
            SteadyAscentInputs x = in;
            x.t_air_k += dt;
            x.t_gas_k += dt;
            return eq11_ascent_rate_m_s(x);
        };
        const double dvz_dt_total = (vz_t(0.01) - vz_t(-0.01)) / 0.02;
        EXPECT_NEAR(nu[i].dvz_dp / an.dvz_dp, 1.0, 0.03) << t.points[i].altitude_m;
        EXPECT_NEAR(nu[i].dvz_dm / an.dvz_dm, 1.0, 0.01) << t.points[i].altitude_m;
        EXPECT_NEAR(nu[i].dvz_dt / dvz_dt_total, 1.0, 0.03) << t.points[i].altitude_m;
    }
}

TEST(SensitivityAlongAscent, NumericTemperatureAndPressureDerivativesApproachEq12And13InThinLayers) {
    // The gas temperature answers a perturbation within M c_p / H ~ 100-150 s: the thinner the
    // perturbed layer, the closer the simulator's response to the fixed-T_gas Eqs. (12)-(13).
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const StandardAtmosphereField atm;
    const double t0 = static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "test"));
    SimulationOptions o;
    o.output_altitudes_m = {6000.0, 20000.0};
    const AscentSimulator sim(b, o);
    const Trajectory t = sim.run(atm, t0);
    const auto an = analytic_sensitivities(b, t.points, 11019.0);
    double previous_dp = 0.0, previous_dt = 0.0;
    for (double layer_m : {300.0, 600.0, 1000.0, 2000.0}) {
        NumericSteps steps;
        steps.layer_m = layer_m;
        const auto nu = numeric_sensitivities(sim, atm, t0, t.points, steps);
        const double dp = std::abs(an[1].dvz_dp / nu[1].dvz_dp - 1.0);
        const double dt = std::abs(an[1].dvz_dt / nu[1].dvz_dt - 1.0);
        std::printf("layer %5.0f m: at 20 km analytic/numeric dp %.3f dT %.3f; at 6 km dp %.3f dT %.3f\n", layer_m,
                    an[1].dvz_dp / nu[1].dvz_dp, an[1].dvz_dt / nu[1].dvz_dt, an[0].dvz_dp / nu[0].dvz_dp,
                    an[0].dvz_dt / nu[0].dvz_dt);
        EXPECT_GT(dp, previous_dp) << layer_m;
        EXPECT_GT(dt, previous_dt) << layer_m;
        previous_dp = dp;
        previous_dt = dt;
    }
}
