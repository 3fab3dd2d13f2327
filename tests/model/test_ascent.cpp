#include "core/constants.hpp"
#include "core/datetime.hpp"
#include "core/error.hpp"
#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"
#include "model/standard_atmosphere.hpp"
#include "model/thermal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace bdisp;
using namespace bdisp::model;

namespace {

Balloon sample() { return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json"); }

double launch_time() { return static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "test")); }

Trajectory fly(ThermalMode mode, const AtmosphereField& atm, double dt_s = 10.0, Balloon b = sample()) {
    SimulationOptions o;
    o.thermal = mode;
    o.output_dt_s = dt_s;
    return AscentSimulator(b, o).run(atm, launch_time());
}

// USSA altitude (m) where f(z) changes sign, by bisection between lo and hi.
template <class F>
double root(F f, double lo, double hi) {
    for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        (f(lo) < 0.0) == (f(mid) < 0.0) ? lo = mid : hi = mid;
    }
    return 0.5 * (lo + hi);
}

}  // namespace

TEST(AscentSimulator, ThermalOffAscentRateEqualsEq11) {
    const StandardAtmosphereField atm;
    const Balloon b = sample();
    const Trajectory t = fly(ThermalMode::air, atm);
    ASSERT_TRUE(t.reached_float) << t.stop_reason;
    int n = 0;
    for (const auto& p : t.points) {
        if (p.time_s < 120.0 || p.volume_m3 >= b.design_volume_m3) continue;
        // Away from lift-off the acceleration is small: Eq. (11) (zero acceleration) holds to
        // m_eff a / net lift, below 0.5% here.
        const double vz11 = eq11_ascent_rate_m_s(steady_inputs(b, p));
        EXPECT_NEAR(p.v_up_m_s / vz11, 1.0, 5e-3) << "at " << p.altitude_m << " m";
        ++n;
    }
    EXPECT_GT(n, 100);
}

TEST(AscentSimulator, VentingKeepsTheDesignVolumeAndStartsWhereVolMaxPEqualsMRT) {
    const StandardAtmosphereField atm;
    const Balloon b = sample();
    const Trajectory t = fly(ThermalMode::air, atm, 2.0);
    ASSERT_TRUE(t.reached_float) << t.stop_reason;
    // Thermal off: T_gas = T_air, so venting starts where vol_max p(z) = M_gas R_gas T_air(z).
    const double z_vent = root(
        [&](double z) {
            const AtmosphereState s = ussa1976(z);
            return b.design_volume_m3 * s.pressure_pa - b.gas_mass_kg * b.gas.r_j_kg_k * s.temperature_k;
        },
        20000.0, 40000.0);
    EXPECT_NEAR(t.venting_start_altitude_m, z_vent, 0.5);
    int vented = 0;
    for (const auto& p : t.points) {
        EXPECT_NEAR(p.gas_mass_kg + p.vented_kg, b.gas_mass_kg, 1e-6 * b.gas_mass_kg);  // mass bookkeeping
        EXPECT_LE(p.volume_m3, b.design_volume_m3 * (1.0 + 1e-12));
        if (p.altitude_m > z_vent + 1.0) {
            ++vented;
            EXPECT_DOUBLE_EQ(p.volume_m3, b.design_volume_m3);
            EXPECT_NEAR(b.design_volume_m3 * p.p_air_pa / (p.gas_mass_kg * b.gas.r_j_kg_k * p.t_gas_k), 1.0, 1e-6);
        }
    }
    EXPECT_GT(vented, 10);
    // Float: the balloon stops climbing a little above the neutral altitude where
    // rho_air vol_max = M_gross + M_gas (thermal off, the gas that is left).
    const double m_final = t.points.back().gas_mass_kg;
    const double z_neutral =
        root([&](double z) { return ussa1976(z).density_kg_m3 * b.design_volume_m3 - b.gross_mass_kg() - m_final; },
             20000.0, 40000.0);
    EXPECT_GT(t.float_altitude_m, z_vent);
    EXPECT_NEAR(t.float_altitude_m, z_neutral, 300.0);
}

TEST(AscentSimulator, AdiabaticGasFollowsThePoissonAdiabat) {
    const StandardAtmosphereField atm;
    const Balloon b = sample();
    const Trajectory t = fly(ThermalMode::adiabatic, atm);
    const auto& p0 = t.points.front();
    const double kappa = b.gas.r_j_kg_k / b.gas.cp_j_kg_k();  // (gamma - 1) / gamma = 2/5
    for (const auto& p : t.points)
        EXPECT_NEAR(p.t_gas_k / (p0.t_gas_k * std::pow(p.p_air_pa / p0.p_air_pa, kappa)), 1.0, 1e-5) << p.altitude_m;
    EXPECT_NEAR(kappa, 0.4, 5e-4);
}

TEST(AscentSimulator, EnergyBookkeepingOfFilmAndGasCloses) {
    const StandardAtmosphereField atm;
    const Balloon b = sample();
    const Trajectory t = fly(ThermalMode::full, atm);
    ASSERT_TRUE(t.reached_float) << t.stop_reason;
    const auto& p0 = t.points.front();
    const double c = b.film.specific_heat_j_kg_k;
    const double e0 = bubble_film_mass_kg(b, p0.volume_m3) * c * p0.t_film_k;
    for (const auto& p : t.points) {
        // Film of the bubble: d(m_b c T_f) = absorbed radiation - emission + external convection
        // - heat to the gas + the enthalpy of the film joining the bubble.
        const double film_budget =
            p.e_radiation_in_j - p.e_emitted_j + p.e_external_j - p.e_internal_j + p.e_film_inflow_j;
        const double scale = p.e_radiation_in_j + p.e_emitted_j + std::abs(p.e_external_j) + p.e_film_inflow_j + 1.0;
        EXPECT_NEAR(bubble_film_mass_kg(b, p.volume_m3) * c * p.t_film_k - e0, film_budget, 1e-6 * scale);
        // Gas, closed before venting: M c_p dT = Q + vol dp (first law, enthalpy form).
        if (p.vented_kg == 0.0) {
            const double gas = b.gas_mass_kg * b.gas.cp_j_kg_k() * (p.t_gas_k - p0.t_gas_k);
            const double gas_scale = std::abs(p.e_internal_j) + std::abs(p.e_pressure_work_j) + 1.0;
            EXPECT_NEAR(gas, p.e_internal_j + p.e_pressure_work_j, 1e-6 * gas_scale);
        }
    }
}

TEST(AscentSimulator, SampleBalloonClimbsAtFourToSixMetresPerSecondAndFloatsJustAbove30Km) {
    const StandardAtmosphereField atm;
    const Trajectory t = fly(ThermalMode::full, atm);
    ASSERT_TRUE(t.reached_float) << t.stop_reason;
    const double rate = (t.float_altitude_m - t.points.front().altitude_m) / t.points.back().time_s;
    EXPECT_GE(rate, 4.0);
    EXPECT_LE(rate, 6.0);
    EXPECT_GT(t.float_altitude_m, 30000.0);
    EXPECT_LT(t.float_altitude_m, 31000.0);
    RecordProperty("mean_ascent_rate_m_s", std::to_string(rate));
    RecordProperty("float_altitude_m", std::to_string(t.float_altitude_m));
}

TEST(AscentSimulator, GroundTrackIsTheIntegralOfTheWinds) {
    // Sheared winds; the position must be Eq. (1) integrated along the simulated altitude history.
    const StandardAtmosphereField atm(WindProfile({{0.0, 5.0, -3.0}, {15000.0, 20.0, 4.5}, {35000.0, -10.0, 1.0}}));
    const Balloon b = sample();
    const Trajectory t = fly(ThermalMode::air, atm, 1.0);
    ASSERT_TRUE(t.reached_float) << t.stop_reason;
    double lat = b.launch_lat_deg, lon = b.launch_lon_deg;
    double east_m = 0.0;
    for (std::size_t i = 1; i < t.points.size(); ++i) {
        const auto& a = t.points[i - 1];
        const auto& c = t.points[i];
        const double dt = c.time_s - a.time_s;
        // Trapezoid on dlat/dt = v / (M + h), dlon/dt = u / ((N + h) cos lat), degrees.
        auto dlat = [&](const TrajectoryPoint& p) {
            return p.v_north_m_s / (wgs84_meridional_radius_m(p.lat_deg) + p.altitude_m) / constants::deg_to_rad;
        };
        auto dlon = [&](const TrajectoryPoint& p) {
            return p.v_east_m_s /
                   ((wgs84_prime_vertical_radius_m(p.lat_deg) + p.altitude_m) *
                    std::cos(p.lat_deg * constants::deg_to_rad)) /
                   constants::deg_to_rad;
        };
        lat += 0.5 * dt * (dlat(a) + dlat(c));
        lon += 0.5 * dt * (dlon(a) + dlon(c));
        east_m += 0.5 * dt * (a.v_east_m_s + c.v_east_m_s);
        EXPECT_DOUBLE_EQ(c.v_east_m_s, atm.at(0, 0, c.altitude_m, 0).u_m_s);
    }
    const auto& last = t.points.back();
    EXPECT_NEAR(last.lat_deg, lat, 2e-6);  // ~0.2 m
    EXPECT_NEAR(last.lon_deg, lon, 2e-6);
    // And the east displacement is the time integral of u, to the flat-Earth approximation.
    const double east_sim = (last.lon_deg - b.launch_lon_deg) * constants::deg_to_rad *
                            wgs84_prime_vertical_radius_m(b.launch_lat_deg) *
                            std::cos(b.launch_lat_deg * constants::deg_to_rad);
    EXPECT_NEAR(east_sim / east_m, 1.0, 0.01);
}

TEST(AscentSimulator, IsDeterministic) {
    const StandardAtmosphereField atm(WindProfile::constant(8.0, 1.0));
    const Trajectory a = fly(ThermalMode::full, atm), b = fly(ThermalMode::full, atm);
    ASSERT_EQ(a.points.size(), b.points.size());
    for (std::size_t i = 0; i < a.points.size(); ++i) {
        EXPECT_EQ(a.points[i].altitude_m, b.points[i].altitude_m);
        EXPECT_EQ(a.points[i].lon_deg, b.points[i].lon_deg);
    }
}

TEST(AscentSimulator, OutputOnAnAltitudeGridHitsTheAltitudesExactly) {
    const StandardAtmosphereField atm;
    SimulationOptions o;
    o.output_altitudes_m = {1000.0, 5000.0, 20000.0, 45000.0};
    const Trajectory t = AscentSimulator(sample(), o).run(atm, launch_time());
    ASSERT_EQ(t.points.size(), 3u);  // 45 km is never reached
    EXPECT_EQ(t.points[1].altitude_m, 5000.0);
    o.output_altitudes_m.clear();
    o.to_altitude_m = 12345.0;
    const Trajectory u = AscentSimulator(sample(), o).run(atm, launch_time());
    EXPECT_TRUE(u.reached_target);
    EXPECT_NEAR(u.points.back().altitude_m, 12345.0, 1e-3);
}

TEST(AscentSimulator, BadFlightsAreClearErrors) {
    const StandardAtmosphereField atm;
    Balloon small = sample();
    small.design_volume_m3 = 4000.0;  // smaller than the launch bubble
    EXPECT_THROW(AscentSimulator(small, {}).run(atm, launch_time()), DataError);
    // A profile that ends at 10 km: the flight stops there, incomplete, and says why.
    SiteProfile p;
    for (double z = 0.0; z <= 10000.0; z += 500.0) {
        const AtmosphereState s = ussa1976(z);
        p.levels.push_back({s.pressure_pa, z, 0.0, 0.0, s.temperature_k});
    }
    const ProfileAtmosphereField short_field({p});
    const Trajectory t = fly(ThermalMode::full, short_field);
    EXPECT_FALSE(t.complete);
    EXPECT_NE(t.stop_reason.find("outside the vertical profile"), std::string::npos) << t.stop_reason;
    EXPECT_GT(t.points.back().altitude_m, 9000.0);
    // Without any heat the helium cools by 13.7 K/km, loses its free lift and stalls low: the flight
    // ends at the time limit, incomplete, and says so.
    SimulationOptions o;
    o.thermal = ThermalMode::adiabatic;
    o.max_duration_s = 3.0 * 3600.0;
    const Trajectory stall = AscentSimulator(sample(), o).run(StandardAtmosphereField{}, launch_time());
    EXPECT_FALSE(stall.complete);
    EXPECT_FALSE(stall.reached_float);
    EXPECT_NE(stall.stop_reason.find("did not reach float within 3.0 h"), std::string::npos) << stall.stop_reason;
    EXPECT_LT(stall.points.back().altitude_m, 6000.0);
}
