// The float rows (model/float_dispersion.hpp): the single Gaussian against the closed form of the float
// model from LinCov's entry state, the mixture without a gas-mass error against the single Gaussian, and the
// gas-mass nodes' offsets through float against the closed form of a wind that blows only above a level.

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/balloon.hpp"
#include "model/float_dispersion.hpp"
#include "model/float_phase.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/lincov.hpp"
#include "model/target_area.hpp"
#include "tests/support/east_edge_field.hpp"

#include <fmt/core.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

using namespace bdisp::model;

namespace {

Balloon sample_balloon() {
    return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
}

// Wind errors only (R0 in m^2/s^2, Z in m), no temperature or pressure error.
PropagationModels wind_errors(double r0_m2_s2, double z_m) {
    PropagationModels m;
    m.u = {r0_m2_s2, z_m};
    m.v = {0.6 * r0_m2_s2, 1.5 * z_m};
    m.t = {0.0, 1000.0};
    m.p = {0.0, 1000.0};
    return m;
}

FloatErrorModel float_errors(const PropagationModels& m) {
    FloatErrorModel f;
    f.r0_u_m2_s2 = m.u.r0;
    f.r0_v_m2_s2 = m.v.r0;
    f.tau_u_s = 8.0 * 3600.0;
    f.tau_v_s = 20.0 * 3600.0;
    return f;
}

constexpr double launch_s = 1.2e9;

}  // namespace

// The float model from the entry (E0, dE0) with wind error du0: E(t) = E0 + tau (1 - e^(-t/tau)) du0 + noise, so
//   Var E(t) = Var E0 + 2 tau (1 - phi) cov(E0, du0) + tau^2 (1 - phi)^2 (Var du0 - R0) + 2 R0 tau^2 (t/tau - 1 + phi)
// (phi = e^(-t/tau); the last term the stationary start's, docs/planning.md "Float phase"), t the time from
// LinCov's last row to the row. Without a gas-mass error the mixture is one node, the nominal's Gaussian exactly.
TEST(FloatDispersion, SingleGaussianIsTheFloatModelsClosedFormAndTheMixtureWithoutGasMassErrorIsIt) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    const PropagationModels m = wind_errors(2.0, 2000.0);  // sigma_gas_mass_kg 0
    const FloatErrorModel fm = float_errors(m);
    FloatDispersionOptions o;
    o.float_hours = 4;
    const FloatDispersion f = float_dispersion(sim, atm, launch_s, m, fm, o);
    ASSERT_EQ(f.rows.size(), 4U);
    const FloatState& e = f.entry;
    const auto closed = [&](int i, double tau, double r0, double t) {
        const double one_minus_phi = -std::expm1(-t / tau);
        return e(i, i) + 2.0 * tau * one_minus_phi * e(i, i + 2) +
               tau * tau * one_minus_phi * one_minus_phi * (e(i + 2, i + 2) - r0) +
               float_position_variance_m2(r0, tau, t);
    };
    for (std::size_t h = 0; h < f.rows.size(); ++h) {
        const FloatRow& r = f.rows[h];
        EXPECT_NEAR(r.time_s, f.ascent.points.back().time_s + 3600.0 * static_cast<double>(h + 1), 1e-6);
        const double t = r.time_s - f.entry_time_s;
        EXPECT_NEAR(r.cov_m2(0, 0), closed(0, fm.tau_u_s, fm.r0_u_m2_s2, t), 1e-9 * r.cov_m2(0, 0)) << h;
        EXPECT_NEAR(r.cov_m2(1, 1), closed(1, fm.tau_v_s, fm.r0_v_m2_s2, t), 1e-9 * r.cov_m2(1, 1)) << h;
        ASSERT_TRUE(r.mixture.has_value()) << r.mixture_missing;
        const MixtureEllipse& x = *r.mixture;
        ASSERT_EQ(x.components.size(), 1U);
        EXPECT_EQ(x.components[0].weight, 1.0);
        EXPECT_EQ(x.components[0].mean_east_m, 0.0);
        EXPECT_EQ(x.components[0].mean_north_m, 0.0);
        EXPECT_EQ(x.components[0].var_east_m2, r.cov_m2(0, 0));
        EXPECT_EQ(x.components[0].var_north_m2, r.cov_m2(1, 1));
        EXPECT_EQ(x.components[0].cov_east_north_m2, r.cov_m2(0, 1));
        // A square of half-side sigma_E centred half a sigma east of the row's point.
        const double k_lon = bdisp::metres_per_degree_lon(r.point.lat_deg, r.point.altitude_m),
                     k_lat = bdisp::metres_per_degree_lat(r.point.lat_deg, r.point.altitude_m);
        const double s = std::sqrt(r.cov_m2(0, 0)), w = r.point.lon_deg + (0.5 * s - s) / k_lon,
                     east = r.point.lon_deg + 1.5 * s / k_lon, south = r.point.lat_deg - s / k_lat,
                     north = r.point.lat_deg + s / k_lat;
        const TargetArea area = parse_target_area(
            fmt::format(
                R"({{"type": "Polygon", "coordinates": [[[{0}, {2}], [{1}, {2}], [{1}, {3}], [{0}, {3}], [{0}, {2}]]]}})",
                w, east, south, north),
            "test square");
        const ProbabilityEstimate g = probability_inside(area, r.point.lat_deg, r.point.lon_deg, r.point.altitude_m,
                                                         r.cov_m2(0, 0), r.cov_m2(1, 1), r.cov_m2(0, 1));
        const ProbabilityEstimate p =
            mixture_probability_inside(area, x, r.point.lat_deg, r.point.lon_deg, r.point.altitude_m);
        EXPECT_GT(g.probability, 0.05);
        EXPECT_LT(g.probability, 0.95);
        EXPECT_EQ(p.probability, g.probability) << h;
    }
}

// A wind that blows only above a level z1 below every node's float (east, U; a 200 m ramp up to it): below z1 the
// balloons stay at the launch point, above it each drifts east at U, on its ascent or in float alike, at its own
// latitude (the launch's: no north wind). So a node's longitude at a time t is the integral of
// U(z_j(s)) / m_lon(phi, z_j(s)) over its own altitude history z_j (its re-flown ascent, written every 0.5 s,
// trapezoid rule; then its float altitude from its float start on), and its offset from the nominal at a row
// (lambda_j - lambda_0) m_lon(phi, z_0): about U times its delay to z1, the closed form in the float-entry time
// difference. The mixture's components at xi = -5 and +5 (the fine grid's ends) are those nodes. The
// covariance of the heaviest node (in float before every row) is its own LinCov entry state carried by the
// float model from its own last row to the row's time (one propagate_float call); the light node is still
// ascending at every row and has its own fixed-time covariance (no extrapolation).
TEST(FloatDispersion, NodeOffsetsAreTheWindAboveALevelTimesTheirDelayToIt) {
    const Balloon b = sample_balloon();
    const double z1_m = 20000.0, u_m_s = 12.0;
    const WindProfile wind(
        {{0.0, 0.0, 0.0}, {z1_m - 100.0, 0.0, 0.0}, {z1_m + 100.0, u_m_s, 0.0}, {40000.0, u_m_s, 0.0}});
    const StandardAtmosphereField atm(wind);
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels m = wind_errors(1.0, 2000.0);
    m.sigma_gas_mass_kg = b.gas_mass_kg * 0.03 / 3.0;  // a large error: the light node floats after the first row
    const FloatErrorModel fm = float_errors(m);
    FloatDispersionOptions o;
    o.float_hours = 3;
    const FloatDispersion f = float_dispersion(sim, atm, launch_s, m, fm, o);
    const double lat = b.launch_lat_deg;
    // Degrees of longitude east of the launch at time t_s of the balloon with gas mass M0 + sigma_M xi.
    const auto longitude_at = [&](double xi, double t_s) {
        Balloon bb = b;
        bb.gas_mass_kg += m.sigma_gas_mass_kg * xi;
        SimulationOptions so;
        so.output_dt_s = 0.5;
        const Trajectory t = AscentSimulator(bb, so).run(atm, launch_s);
        EXPECT_TRUE(t.reached_float) << xi;
        const auto rate = [&](double z) { return wind.at(z).u_m_s / bdisp::metres_per_degree_lon(lat, z); };
        double lon = 0.0;
        for (std::size_t i = 1; i < t.points.size() && t.points[i - 1].time_s < t_s; ++i) {
            const TrajectoryPoint& p = t.points[i - 1];
            const TrajectoryPoint& q = t.points[i];
            const double end_s = std::min(q.time_s, t_s), f_end = (end_s - p.time_s) / (q.time_s - p.time_s);
            const double z_end = p.altitude_m + f_end * (q.altitude_m - p.altitude_m);
            lon += 0.5 * (rate(p.altitude_m) + rate(z_end)) * (end_s - p.time_s);
        }
        const TrajectoryPoint& last = t.points.back();
        if (t_s > last.time_s) lon += rate(last.altitude_m) * (t_s - last.time_s);
        return std::pair<double, double>{lon, last.time_s};
    };
    // The heaviest node's own LinCov (atmospheric errors alone).
    Balloon heavy = b;
    heavy.gas_mass_kg += m.sigma_gas_mass_kg * gas_mass_xi_max;
    PropagationModels atmospheric = m;
    atmospheric.sigma_gas_mass_kg = 0.0;
    const LinCovResult lh = lincov_dispersion(AscentSimulator(heavy, SimulationOptions{}), atm, launch_s, atmospheric);
    ASSERT_TRUE(lh.end_position_wind_cov.has_value());
    for (const FloatRow& r : f.rows) {
        ASSERT_TRUE(r.mixture.has_value()) << r.mixture_missing;
        const MixtureEllipse& x = *r.mixture;
        const double m_lon = bdisp::metres_per_degree_lon(r.point.lat_deg, r.point.altitude_m);
        const auto [lon0, float0_s] = longitude_at(0.0, r.time_s);
        for (const double xi : {-gas_mass_xi_max, gas_mass_xi_max}) {
            const auto [lon, float_s] = longitude_at(xi, r.time_s);
            const double want_m = (lon - lon0) * m_lon;
            const MixtureEllipse::Component& c = xi < 0.0 ? x.components.front() : x.components.back();
            std::printf(
                "float row %.0f s: xi %+.0f floats %+.0f s after the nominal, offset %.1f m east, %.1f m "
                "north (closed form %.1f m east)\n",
                r.time_s, xi, float_s - float0_s, c.mean_east_m, c.mean_north_m, want_m);
            // 5 m: the ascent integrator's tolerance on the longitude (1e-7 degrees per step, about 1 cm, over the
            // thousands of steps of an ascent; the node flies at LinCov's 10 s output, the closed form at 0.5 s).
            EXPECT_NEAR(c.mean_east_m, want_m, 5.0) << xi;
            EXPECT_NEAR(c.mean_north_m, 0.0, 1e-6) << xi;
            EXPECT_GT(std::abs(want_m), 1000.0);
        }
        const FloatState p = propagate_float(*lh.end_position_wind_cov, fm, r.time_s - lh.rows.back().time_s);
        const MixtureEllipse::Component& c = x.components.back();
        EXPECT_NEAR(c.var_east_m2, p(0, 0), 1e-9 * p(0, 0));
        EXPECT_NEAR(c.var_north_m2, p(1, 1), 1e-9 * p(1, 1));
        EXPECT_NEAR(c.cov_east_north_m2, p(0, 1), 1e-9 * std::sqrt(p(0, 0) * p(1, 1)));
        EXPECT_EQ(r.covariance_extrapolated_weight, 0.0);  // the light node's own fixed-time covariance
    }
}

using bdisp::test::EastEdgeField;

// The heavy nodes float first and drift ahead (east) of the nominal: with the air ending 15 km east of the
// nominal's last row they leave between the second and the third row. The rows before keep the mixture, the
// third has none and says which node left and why; its single Gaussian is untouched.
TEST(FloatDispersion, ANodeWhoseDriftLeavesTheAirLosesTheMixtureOnlyAfterItLeft) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 0.0, 0.0}, {19900.0, 0.0, 0.0}, {20100.0, 12.0, 0.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels m = wind_errors(1.0, 2000.0);
    m.sigma_gas_mass_kg = b.gas_mass_kg * 0.03 / 3.0;
    FloatDispersionOptions o;
    o.float_hours = 3;
    const FloatDispersion whole = float_dispersion(sim, atm, launch_s, m, float_errors(m), o);
    const FloatRow& last = whole.rows.back();
    const double edge = last.point.lon_deg + 15000.0 / bdisp::metres_per_degree_lon(last.point.lat_deg, 0.0);
    ASSERT_GT(whole.rows[1].mixture->components.back().mean_east_m + 43200.0, 15000.0);  // beyond it at row 3
    const EastEdgeField air(atm, edge);
    const FloatDispersion f = float_dispersion(sim, air, launch_s, m, float_errors(m), o);
    ASSERT_EQ(f.rows.size(), 3U);
    EXPECT_TRUE(f.rows[0].mixture.has_value()) << f.rows[0].mixture_missing;
    EXPECT_TRUE(f.rows[1].mixture.has_value()) << f.rows[1].mixture_missing;
    EXPECT_FALSE(f.rows[2].mixture.has_value());
    // The first node in xi that has left: +2.94 and +5 both are beyond the edge by then.
    EXPECT_NE(f.rows[2].mixture_missing.find("the node xi = +2.94"), std::string::npos) << f.rows[2].mixture_missing;
    EXPECT_NE(f.rows[2].mixture_missing.find("leaves the test area"), std::string::npos) << f.rows[2].mixture_missing;
    EXPECT_NE(f.mixture_note.find("none at float+3h"), std::string::npos) << f.mixture_note;
    for (std::size_t h = 0; h < 3; ++h) EXPECT_EQ(f.rows[h].cov_m2, whole.rows[h].cov_m2);
}

// A node still climbing at the row's time, in calm air with wind errors alone: its east error at that fixed time
// is E(t) = int_0^t du(z(s)) k(s) ds (k = (N + z(t)) / (N + z(s)), longitude back to metres at its altitude at
// t), du Gauss-Markov in altitude along its monotonic climb, so
//   Var E(t) = R0_u int_0^t int_0^t exp(-|z(s) - z(s')| / Z_u) k(s) k(s') ds ds'
// (likewise north with M, R0_v, Z_v), by the trapezoid rule on its re-flown ascent written every 4 s. The
// mixture's component at xi = -5 (the fine grid's end) is that node.
TEST(FloatDispersion, ANodeStillClimbingHasTheFixedTimeVarianceOfItsOwnClimb) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField calm;
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels m = wind_errors(1.0, 2000.0);
    m.sigma_gas_mass_kg = b.gas_mass_kg * 0.03 / 3.0;  // the xi = -5 node floats hours after the nominal
    FloatDispersionOptions o;
    o.float_hours = 2;
    const FloatDispersion f = float_dispersion(sim, calm, launch_s, m, float_errors(m), o);
    Balloon light = b;
    light.gas_mass_kg -= gas_mass_xi_max * m.sigma_gas_mass_kg;
    SimulationOptions so;
    so.output_dt_s = 4.0;
    const Trajectory t = AscentSimulator(light, so).run(calm, launch_s);
    ASSERT_TRUE(t.reached_float);
    const double lat = b.launch_lat_deg;
    for (const FloatRow& r : f.rows) {
        ASSERT_LT(r.time_s, t.points.back().time_s - 600.0) << "the light node must still climb at the row";
        ASSERT_TRUE(r.mixture.has_value()) << r.mixture_missing;
        EXPECT_EQ(r.covariance_extrapolated_weight, 0.0);
        std::vector<double> z, w;  // altitudes up to the row's time and trapezoid weights
        for (std::size_t i = 0; i < t.points.size() && t.points[i].time_s <= r.time_s; ++i)
            z.push_back(t.points[i].altitude_m);
        const double dt = so.output_dt_s;
        w.assign(z.size(), dt);
        w.front() = w.back() = 0.5 * dt;
        const auto variance = [&](double r0, double length_m, bool east) {
            const auto radius = [&](double h) {
                return east ? bdisp::metres_per_degree_lon(lat, h) : bdisp::metres_per_degree_lat(lat, h);
            };
            std::vector<double> k;  // trapezoid weight times (N + z(t)) / (N + z(s))
            for (std::size_t i = 0; i < z.size(); ++i) k.push_back(w[i] * radius(z.back()) / radius(z[i]));
            double v = 0.0;
            for (std::size_t i = 0; i < z.size(); ++i) {
                v += k[i] * k[i];
                for (std::size_t j = 0; j < i; ++j)
                    v += 2.0 * k[i] * k[j] * std::exp(-std::abs(z[i] - z[j]) / length_m);
            }
            return r0 * v;
        };
        const MixtureEllipse::Component& c = r.mixture->components.front();
        const double ve = variance(m.u.r0, m.u.z_m, true), vn = variance(m.v.r0, m.v.z_m, false);
        std::printf("row %.0f s, the light node at %.0f m: sigma_E %.1f m (closed form %.1f), sigma_N %.1f m (%.1f)\n",
                    r.time_s, z.back(), std::sqrt(c.var_east_m2), std::sqrt(ve), std::sqrt(c.var_north_m2),
                    std::sqrt(vn));
        EXPECT_NEAR(std::sqrt(c.var_east_m2), std::sqrt(ve), 0.01 * std::sqrt(ve));
        EXPECT_NEAR(std::sqrt(c.var_north_m2), std::sqrt(vn), 0.01 * std::sqrt(vn));
    }
}

// The nominal's own drift leaving the air: 12 m/s east above 20 km, the air ending 21.6 km (half an hour of
// drift) east of the nominal's second row. The rows of the first two hours are those of the whole field exactly
// (the same steps from the same start), the later ones are missing and drift_end says why; air that ends before
// the first hour leaves no row, and float_dispersion throws.
TEST(FloatDispersion, ANominalDriftThatLeavesTheAirKeepsTheWholeHoursBefore) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 0.0, 0.0}, {19900.0, 0.0, 0.0}, {20100.0, 12.0, 0.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    const PropagationModels m = wind_errors(1.0, 2000.0);
    FloatDispersionOptions o;
    o.float_hours = 5;
    o.mixture.nodes = 0;
    const FloatDispersion whole = float_dispersion(sim, atm, launch_s, m, float_errors(m), o);
    ASSERT_EQ(whole.rows.size(), 5U);
    EXPECT_TRUE(whole.drift_end.empty()) << whole.drift_end;
    const TrajectoryPoint& second = whole.rows[1].point;
    const double edge = second.lon_deg + 21600.0 / bdisp::metres_per_degree_lon(second.lat_deg, second.altitude_m);
    const EastEdgeField air(atm, edge);
    const FloatDispersion f = float_dispersion(sim, air, launch_s, m, float_errors(m), o);
    ASSERT_EQ(f.rows.size(), 2U);
    ASSERT_EQ(f.drift.size(), 2U);
    for (std::size_t h = 0; h < 2; ++h) {
        EXPECT_EQ(f.rows[h].cov_m2, whole.rows[h].cov_m2);
        EXPECT_EQ(f.rows[h].point.lon_deg, whole.rows[h].point.lon_deg);
        EXPECT_EQ(f.rows[h].time_s, whole.rows[h].time_s);
    }
    EXPECT_NE(f.drift_end.find("the float rows end after 2 h of the 5 asked"), std::string::npos) << f.drift_end;
    EXPECT_NE(f.drift_end.find("leaves the test area"), std::string::npos) << f.drift_end;
    const TrajectoryPoint& start = whole.ascent.points.back();
    const EastEdgeField early(atm, start.lon_deg + 0.5 * 43200.0 / bdisp::metres_per_degree_lon(start.lat_deg, 0.0));
    EXPECT_THROW((void)float_dispersion(sim, early, launch_s, m, float_errors(m), o), bdisp::DataError);
}
