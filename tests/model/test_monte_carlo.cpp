#include "core/error.hpp"
#include "model/balloon.hpp"
#include "model/monte_carlo.hpp"
#include "model/sensitivity.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp::model;

namespace {

Balloon sample_balloon() { return load_balloon(std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json"); }

PropagationModels test_models() {
    PropagationModels m;
    m.u = {4.0, 1500.0};
    m.v = {3.0, 1500.0};
    m.t = {0.6, 1200.0};
    m.p = {150.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    return m;
}

}  // namespace

TEST(ErrorDrawField, AddsTheDrawnErrorsAndKeepsTheGasLaw) {
    const StandardAtmosphereField base(WindProfile::constant(10.0, -2.0));
    ErrorDraw d;
    d.coordinate = {0.0, 20000.0};
    d.du_m_s = {1.0, 3.0};
    d.dv_m_s = {0.5, 0.5};
    d.dt_k = {2.0, 2.0};
    d.dp_pa = {-100.0, -10.0};
    const ErrorDrawField f(base, d, 0.0);
    const auto a = base.at(40, 10, 10000, 0), b = f.at(40, 10, 10000, 0);
    EXPECT_NEAR(b.u_m_s, 12.0, 1e-12);
    EXPECT_NEAR(b.v_m_s, -1.5, 1e-12);
    EXPECT_NEAR(b.temperature_k, a.temperature_k + 2.0, 1e-12);
    EXPECT_NEAR(b.pressure_pa, a.pressure_pa - 55.0, 1e-9);
    // rho = p / (R T) for the perturbed air, as for the base.
    EXPECT_NEAR(b.density_kg_m3 / (b.pressure_pa / b.temperature_k),
                a.density_kg_m3 / (a.pressure_pa / a.temperature_k), 1e-12);
}

TEST(MonteCarlo, SameSeedGivesTheSameResultOnOneAndTwoThreads) {
    const Balloon balloon = sample_balloon();
    const StandardAtmosphereField atmosphere(WindProfile::constant(15.0, 5.0));
    const AscentSimulator sim(balloon, SimulationOptions{});
    const double launch = 1172311200.0;  // 2007-02-24T10:00Z
    const Trajectory nominal = sim.run(atmosphere, launch);
    const auto sens = analytic_sensitivities(balloon, nominal.points, 11000.0);
    DispersionOptions dopt;
    dopt.altitudes_m = {10000.0, 25000.0};
    const auto analytic = compute_dispersion(to_table(nominal.points, sens), test_models(), dopt);
    MonteCarloOptions o;
    o.runs = 12;
    o.seed = 42;
    o.altitudes_m = dopt.altitudes_m;
    o.threads = 1;
    const auto one = run_monte_carlo(sim, atmosphere, launch, test_models(), analytic, o);
    o.threads = 2;
    const auto two = run_monte_carlo(sim, atmosphere, launch, test_models(), analytic, o);
    ASSERT_EQ(one.runs.size(), two.runs.size());
    for (std::size_t i = 0; i < one.runs.size(); ++i)
        for (std::size_t k = 0; k < 2; ++k) {
            ASSERT_TRUE(one.runs[i].lat_lon_deg[k].has_value());
            EXPECT_EQ(*one.runs[i].lat_lon_deg[k], *two.runs[i].lat_lon_deg[k]);  // to the bit
        }
    EXPECT_EQ(one.rows[1].inside_frac, two.rows[1].inside_frac);
    EXPECT_NE(one.runs[0].lat_lon_deg[1], one.runs[1].lat_lon_deg[1]);
}
