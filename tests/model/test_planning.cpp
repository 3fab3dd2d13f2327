// Target probability (Gaussian over polygons), GeoJSON target areas, and the float-phase
// Gauss–Markov propagation, each against closed forms or an independent computation.

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/balloon.hpp"
#include "model/float_drift.hpp"
#include "model/float_monte_carlo.hpp"
#include "model/float_phase.hpp"
#include "model/gaussian_polygon.hpp"
#include "model/lincov.hpp"
#include "model/target_area.hpp"

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

using namespace bdisp::model;

namespace {

double phi(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

PlanarRing rectangle(double x0, double y0, double x1, double y1) {
    return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}};
}

PlanarGaussian gaussian(double se, double sn, double rho, double me = 0.0, double mn = 0.0) {
    return {me, mn, se * se, sn * sn, rho * se * sn};
}

// A float start: the last point of an ascent at `altitude_m`, (lat, lon) degrees, `time_s` after launch.
TrajectoryPoint float_start(double time_s, double altitude_m, double lat_deg, double lon_deg) {
    TrajectoryPoint p;
    p.time_s = time_s;
    p.altitude_m = altitude_m;
    p.lat_deg = lat_deg;
    p.lon_deg = lon_deg;
    return p;
}

}  // namespace

TEST(GaussianPolygon, HalfPlaneEqualsTheNormalTail) {
    for (double a : {-2.0, -0.3, 0.0, 0.7, 1.5, 3.0}) {
        const auto p = standard_normal_probability_in_ring(rectangle(a, -50.0, 50.0, 50.0));
        EXPECT_NEAR(p.probability, 1.0 - phi(a), 1e-12) << "a = " << a;
        EXPECT_LT(p.error_bound, 1e-10);
    }
}

TEST(GaussianPolygon, RectangleWithIndependentAxesIsAProductOfNormalIntervals) {
    const double se = 8000.0, sn = 3000.0;
    const std::vector<PlanarPolygon> r{{rectangle(-5000.0, -1000.0, 12000.0, 4000.0), {}}};
    const double truth = (phi(12000.0 / se) - phi(-5000.0 / se)) * (phi(4000.0 / sn) - phi(-1000.0 / sn));
    EXPECT_NEAR(gaussian_probability_in_polygons(r, gaussian(se, sn, 0.0)).probability, truth, 1e-12);
}

TEST(GaussianPolygon, CorrelatedQuadrantMatchesSheppardsFormula) {
    // P(x > 0, y > 0) = 1/4 + asin(ρ)/(2π) for a standard bivariate normal of correlation ρ.
    for (double rho : {-0.9, -0.4, 0.0, 0.34, 0.8, 0.99}) {
        const std::vector<PlanarPolygon> q{{rectangle(0.0, 0.0, 1e6, 1e6), {}}};
        const double p = gaussian_probability_in_polygons(q, gaussian(1000.0, 2000.0, rho)).probability;
        EXPECT_NEAR(p, 0.25 + std::asin(rho) / (2.0 * std::numbers::pi), 1e-11) << "rho = " << rho;
    }
}

TEST(GaussianPolygon, HolesSubtractAndMultiPolygonsAdd) {
    const PlanarGaussian g = gaussian(1.0, 1.0, 0.0);
    const auto box = [&](double a, double b) { return (phi(b) - phi(a)) * (phi(b) - phi(a)); };
    const std::vector<PlanarPolygon> with_hole{{rectangle(-2, -2, 2, 2), {rectangle(-0.5, -0.5, 0.5, 0.5)}}};
    EXPECT_NEAR(gaussian_probability_in_polygons(with_hole, g).probability, box(-2, 2) - box(-0.5, 0.5), 1e-12);
    const std::vector<PlanarPolygon> two{{rectangle(1, -1, 3, 1), {}}, {rectangle(-3, -1, -1, 1), {}}};
    const double side = (phi(3) - phi(1)) * (phi(1) - phi(-1));
    EXPECT_NEAR(gaussian_probability_in_polygons(two, g).probability, 2.0 * side, 1e-12);
    // A non-convex L shape equals its two rectangles; clockwise or not.
    PlanarRing l{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
    const double truth = (phi(2) - phi(0)) * (phi(1) - phi(0)) + (phi(1) - phi(0)) * (phi(2) - phi(1));
    EXPECT_NEAR(standard_normal_probability_in_ring(l).probability, truth, 1e-12);
    std::reverse(l.begin(), l.end());
    EXPECT_NEAR(standard_normal_probability_in_ring(l).probability, truth, 1e-12);
}

TEST(GaussianPolygon, FarTargetIsNearZeroAndAFiveSigmaDiskNearOne) {
    const PlanarGaussian g = gaussian(10000.0, 5000.0, 0.3);
    const std::vector<PlanarPolygon> far{{rectangle(200e3, 200e3, 260e3, 230e3), {}}};
    EXPECT_LT(gaussian_probability_in_polygons(far, g).probability, 1e-12);
    // A regular 720-gon of radius r in whitened units lies between the circles r cos(π/n) and r.
    const int n = 720;
    const double r = 6.0;
    PlanarRing disk;
    for (int i = 0; i < n; ++i)
        disk.emplace_back(r * std::cos(2 * std::numbers::pi * i / n), r * std::sin(2 * std::numbers::pi * i / n));
    const double p = standard_normal_probability_in_ring(disk).probability;
    const double rin = r * std::cos(std::numbers::pi / n);
    EXPECT_GE(p, 1.0 - std::exp(-rin * rin / 2) - 1e-13);
    EXPECT_LE(p, 1.0 - std::exp(-r * r / 2) + 1e-13);
}

TEST(GaussianPolygon, AgreesWithSamplingOnAnIrregularPolygonOffCentre) {
    const PlanarGaussian g = gaussian(9000.0, 4000.0, -0.45, 2000.0, -1500.0);
    const std::vector<PlanarPolygon> area{
        {{{-3000, -9000}, {14000, -6000}, {9000, 2000}, {16000, 9000}, {-2000, 6000}, {-11000, 1000}},
         {{{0, -1000}, {3000, -1000}, {1500, 1500}}}}};
    const double p = gaussian_probability_in_polygons(area, g).probability;
    bdisp::Rng rng(42);
    const double l11 = std::sqrt(g.var_east_m2), l21 = g.cov_east_north_m2 / l11;
    const double l22 = std::sqrt(g.var_north_m2 - l21 * l21);
    const int n = 400000;
    int in = 0;
    for (int i = 0; i < n; ++i) {
        const double a = rng.normal(), b = rng.normal();
        in += inside_polygons(area, g.mean_east_m + l11 * a, g.mean_north_m + l21 * a + l22 * b) ? 1 : 0;
    }
    const double frac = static_cast<double>(in) / n;
    EXPECT_NEAR(frac, p, 4.0 * std::sqrt(p * (1 - p) / n));
}

TEST(TargetArea, ReadsPolygonsWithHolesAndMultiPolygonsAndRefusesBadGeometry) {
    const std::string fc = R"({"type":"FeatureCollection","features":[
      {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[
        [[10,39],[11,39],[11,40],[10,40],[10,39]],[[10.4,39.4],[10.6,39.4],[10.6,39.6],[10.4,39.6],[10.4,39.4]]]}},
      {"type":"Feature","properties":{},"geometry":{"type":"MultiPolygon","coordinates":[
        [[[12,39],[12.5,39],[12.5,39.5],[12,39]]],[[[13,39],[13.5,39],[13.5,39.5],[13,39]]]]}}]})";
    const TargetArea a = parse_target_area(fc, "t.geojson");
    ASSERT_EQ(a.polygons.size(), 3u);
    EXPECT_EQ(a.polygons[0].rings.size(), 2u);
    EXPECT_TRUE(contains(a, 39.2, 10.2));
    EXPECT_FALSE(contains(a, 39.5, 10.5));  // in the hole
    EXPECT_TRUE(contains(a, 39.1, 13.3));
    EXPECT_FALSE(contains(a, 38.0, 10.5));
    const auto bad = [](const std::string& text, const std::string& says) {
        try {
            parse_target_area(text, "bad.geojson");
            ADD_FAILURE() << "accepted " << text;
        } catch (const bdisp::DataError& e) {
            EXPECT_NE(std::string(e.what()).find("bad.geojson"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
        }
    };
    bad("{", "not valid JSON");
    bad(R"({"type":"Point","coordinates":[1,2]})", "Polygon or MultiPolygon");
    bad(R"({"type":"Polygon","coordinates":[[[1,2],[3,4],[1,2]]]})", "at least 4 positions");
    bad(R"({"type":"Polygon","coordinates":[[[1,95],[3,4],[5,6],[1,95]]]})", "latitude 95");
    bad(R"({"type":"FeatureCollection","features":[]})", "no polygon");
}

TEST(TargetArea, MixtureProbabilityIsTheWeightedSumOfItsNodesHalfPlaneTails) {
    // A target reaching from a meridian 2 km east of the nominal point to 5 degrees further (the other edges
    // hundreds of sigma away): each node's P is its east tail, 1 - Phi((a - m_i) / sigma_i).
    const double lat0 = 40.0, lon0 = 9.0, alt = 25000.0;
    const double a_m = 2000.0, a_deg = a_m / bdisp::metres_per_degree_lon(lat0, alt);
    const std::string text = "{\"type\":\"Polygon\",\"coordinates\":[[[" + std::to_string(lon0 + a_deg) + ",35],[" +
                             std::to_string(lon0 + 5.0) + ",35],[" + std::to_string(lon0 + 5.0) + ",45],[" +
                             std::to_string(lon0 + a_deg) + ",45],[" + std::to_string(lon0 + a_deg) + ",35]]]}";
    const TargetArea area = parse_target_area(text, "half.geojson");
    const double a_used = (std::stod(std::to_string(lon0 + a_deg)) - lon0) * bdisp::metres_per_degree_lon(lat0, alt);
    MixtureEllipse m;
    m.n_nodes = 3;
    m.components = {{0.2, -1500.0, 300.0, 1500.0 * 1500.0, 900.0 * 900.0, 0.3 * 1500.0 * 900.0},
                    {0.5, 200.0, 0.0, 1200.0 * 1200.0, 800.0 * 800.0, 0.0},
                    {0.3, 1800.0, -250.0, 1000.0 * 1000.0, 700.0 * 700.0, -0.2 * 1000.0 * 700.0}};
    m.weight_left_out = 1e-13;
    double truth = 0.0, w = 0.0;
    for (const auto& c : m.components) {
        truth += c.weight * (1.0 - phi((a_used - c.mean_east_m) / std::sqrt(c.var_east_m2)));
        w += c.weight;
    }
    const ProbabilityEstimate p = mixture_probability_inside(area, m, lat0, lon0, alt);
    EXPECT_NEAR(p.probability, truth / w, 1e-9);
    EXPECT_GE(p.error_bound, 1e-13);
    EXPECT_LT(p.error_bound, 1e-9);
    m.components.clear();
    EXPECT_THROW(mixture_probability_inside(area, m, lat0, lon0, alt), bdisp::DataError);
}

TEST(TargetArea, WrapsTheAntimeridian) {
    // A square across 180°, written with longitudes on both sides of it.
    const TargetArea a = parse_target_area(
        R"({"type":"Polygon","coordinates":[[[179.5,-34.5],[-179.5,-34.5],[-179.5,-33.5],[179.5,-33.5],[179.5,-34.5]]]})",
        "dateline.geojson");
    EXPECT_TRUE(contains(a, -34.0, 180.0));
    EXPECT_TRUE(contains(a, -34.0, -179.9));
    EXPECT_TRUE(contains(a, -34.0, 179.9));
    EXPECT_FALSE(contains(a, -34.0, 178.0));
    // Centred on it, a tight Gaussian is inside with probability ~1.
    EXPECT_GT(probability_inside(a, -34.0, 180.0, 0.0, 1e6, 1e6, 0.0).probability, 0.999999);
}

TEST(FloatPhase, ClosedFormStepEqualsVanLoansMatrixExponential) {
    const FloatErrorModel m{9.0, 4.0, 6 * 3600.0, 14 * 3600.0, 0.35};
    for (double dt : {60.0, 3600.0, 6 * 3600.0}) {
        const FloatStep s = float_step(m, dt);
        FloatState f = FloatState::Zero(), qc = FloatState::Zero();
        f(0, 2) = f(1, 3) = 1.0;
        f(2, 2) = -1.0 / m.tau_u_s;
        f(3, 3) = -1.0 / m.tau_v_s;
        qc(2, 2) = 2 * m.r0_u_m2_s2 / m.tau_u_s;
        qc(3, 3) = 2 * m.r0_v_m2_s2 / m.tau_v_s;
        qc(2, 3) = qc(3, 2) = m.corr_uv * std::sqrt(m.r0_u_m2_s2 * m.r0_v_m2_s2) * (1 / m.tau_u_s + 1 / m.tau_v_s);
        Eigen::Matrix<double, 8, 8> a = Eigen::Matrix<double, 8, 8>::Zero();
        a.topLeftCorner<4, 4>() = -f * dt;
        a.topRightCorner<4, 4>() = qc * dt;
        a.bottomRightCorner<4, 4>() = f.transpose() * dt;
        const Eigen::Matrix<double, 8, 8> b = a.exp();
        const FloatState phi_ref = b.bottomRightCorner<4, 4>().transpose();
        const FloatState q_ref = phi_ref * b.topRightCorner<4, 4>();
        EXPECT_LT((s.phi - phi_ref).norm(), 1e-9 * phi_ref.norm()) << "dt " << dt;
        EXPECT_LT((s.q - q_ref).norm(), 1e-8 * q_ref.norm()) << "dt " << dt;
    }
}

TEST(FloatPhase, StationaryStartFollowsTheIntegratedGaussMarkovVariance) {
    const FloatErrorModel m{9.0, 4.0, 6 * 3600.0, 14 * 3600.0, 0.35};
    FloatState p0 = FloatState::Zero();
    p0(2, 2) = m.r0_u_m2_s2;
    p0(3, 3) = m.r0_v_m2_s2;
    p0(2, 3) = p0(3, 2) = m.corr_uv * 6.0;
    for (double t : {1800.0, 3 * 3600.0, 6 * 3600.0, 24 * 3600.0}) {
        const FloatState p = propagate_float(p0, m, t);
        EXPECT_NEAR(p(0, 0), float_position_variance_m2(m.r0_u_m2_s2, m.tau_u_s, t), 1e-9 * p(0, 0));
        EXPECT_NEAR(p(1, 1), float_position_variance_m2(m.r0_v_m2_s2, m.tau_v_s, t), 1e-9 * p(1, 1));
        EXPECT_NEAR(p(2, 2), m.r0_u_m2_s2, 1e-9);  // the wind error stays stationary
    }
}

TEST(FloatPhase, GrowsLinearlyForLongTauAndAsSquareRootForShortTau) {
    const double r0 = 9.0;
    FloatState p0 = FloatState::Zero();
    p0(2, 2) = p0(3, 3) = r0;
    const FloatErrorModel frozen{r0, r0, 1e12, 1e12, 0.0};
    const FloatErrorModel white{r0, r0, 30.0, 30.0, 0.0};
    for (double t : {3600.0, 2 * 3600.0, 6 * 3600.0}) {
        EXPECT_NEAR(std::sqrt(propagate_float(p0, frozen, t)(0, 0)), std::sqrt(r0) * t, 1e-5 * std::sqrt(r0) * t);
        // τ → 0: σ² = 2 R0 τ (t − τ) once e^(−t/τ) has vanished, so σ ∝ √t to within τ/t, and
        // every further hour adds the same 2 R0 τ · 3600 s.
        const double v = propagate_float(p0, white, t)(0, 0);
        EXPECT_NEAR(v / (2 * r0 * 30.0 * t), 1.0, 30.0 / t);
        EXPECT_NEAR(propagate_float(p0, white, t + 3600.0)(0, 0) - v, 2 * r0 * 30.0 * 3600.0, 1e-6 * v);
    }
}

// Acceptance (docs/planning.md, "Float phase"): dispersed float drifts with the wind error drawn as the exact
// AR(1) sequence in time (float_monte_carlo, none of float_step's algebra) agree with the analytic float sigma
// within 5% after 1 to 6 h, from a float entry whose position and wind errors are correlated.
TEST(FloatPhase, MonteCarloWithTimeCorrelatedDrawsAgreesWithTheAnalyticSigma) {
    const StandardAtmosphereField air(WindProfile::constant(15.0, 5.0));
    const TrajectoryPoint start = float_start(7000.0, 30000.0, 40.0, 9.0);
    const FloatErrorModel m{9.0, 4.0, 6 * 3600.0, 14 * 3600.0, 0.35};
    FloatState p0 = FloatState::Zero();
    p0(0, 0) = 4000.0 * 4000.0;
    p0(1, 1) = 2500.0 * 2500.0;
    p0(0, 1) = p0(1, 0) = 0.3 * 4000.0 * 2500.0;
    p0(2, 2) = m.r0_u_m2_s2;
    p0(3, 3) = m.r0_v_m2_s2;
    p0(2, 3) = p0(3, 2) = m.corr_uv * 6.0;
    p0(0, 2) = p0(2, 0) = 0.5 * 4000.0 * 3.0;  // cov(E, du): correlation 0.5
    p0(1, 3) = p0(3, 1) = 0.4 * 2500.0 * 2.0;
    const int runs = 3000;
    const auto mc = float_monte_carlo(air, 1.2e9, start, p0, m, 6 * 3600.0, 3600.0, runs, 7);
    ASSERT_EQ(mc.size(), 6u);
    for (std::size_t h = 0; h < mc.size(); ++h) {
        const double t = 3600.0 * static_cast<double>(h + 1);
        EXPECT_NEAR(mc[h].time_s, start.time_s + t, 1e-6);
        const FloatState p = propagate_float(p0, m, t);
        const double se = std::sqrt(mc[h].cov_m2(0, 0)), sn = std::sqrt(mc[h].cov_m2(1, 1));
        EXPECT_NEAR(se / std::sqrt(p(0, 0)), 1.0, 0.05) << h + 1 << " h";
        EXPECT_NEAR(sn / std::sqrt(p(1, 1)), 1.0, 0.05) << h + 1 << " h";
        EXPECT_NEAR(mc[h].cov_m2(0, 1) / (se * sn), p(0, 1) / std::sqrt(p(0, 0) * p(1, 1)), 0.05) << h + 1 << " h";
        std::printf("float +%zu h: sigma E %.0f m (analytic %.0f), N %.0f m (%.0f)\n", h + 1, se, std::sqrt(p(0, 0)),
                    sn, std::sqrt(p(1, 1)));
    }
    // The same seed, the same draws.
    EXPECT_EQ(float_monte_carlo(air, 1.2e9, start, p0, m, 3600.0, 3600.0, 50, 7)[0].cov_m2,
              float_monte_carlo(air, 1.2e9, start, p0, m, 3600.0, 3600.0, 50, 7)[0].cov_m2);
}

namespace {

// Error models with the wind errors u, v given (R0, Z) and no temperature or pressure error.
PropagationModels wind_error_models(const ExponentialModel& u, const ExponentialModel& v) {
    PropagationModels m;
    m.u = u;
    m.v = v;
    m.t = {0.0, 1000.0};
    m.p = {0.0, 1000.0};
    return m;
}

}  // namespace

// The float phase starts from LinCov's (E, N, du, dv) at the end of the ascent: its Gauss-Markov states of
// the wind error at the balloon ARE the wind error at float entry. Toy with a closed form: calm forecast air
// (a nominal wind would couple the latitude error into the longitude rate through 1/cos(lat): a term of
// u t tan(lat) / R, 0.5% here at 12 m/s), wind errors only (T, p, gas mass exact). The position error is E(t) = int_0^t
// du(z(s)) k(s) ds with k = (N + z(t)) / (N + z(s)) (degrees of longitude back to metres at the end), and with du, dv
// Gauss-Markov in altitude (lengths Z_u, Z_v, lag-0 covariance c_uv) along the monotonic climb,
//   cov(E(t), du(t)) = R0_u int_0^t e^(-(z(t) - z(s))/Z_u) k(s) ds,  cov(E(t), dv(t)) = c_uv int e^(-dz/Z_v) k ds,
// and likewise north with the meridian radius M; evaluated by the trapezoid rule on the nominal's points.
TEST(FloatPhase, EntryCrossCovarianceEqualsTheIntegratedGaussMarkovCorrelation) {
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const StandardAtmosphereField atm(WindProfile::constant(0.0, 0.0));
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels m = wind_error_models({4.0, 2000.0}, {2.0, 3500.0});
    m.uv_correlation = 0.3;
    const double launch_s = 1.2e9;
    const LinCovResult l = lincov_dispersion(sim, atm, launch_s, m);
    ASSERT_TRUE(l.end_position_wind_cov.has_value());
    const Eigen::Matrix4d& e = *l.end_position_wind_cov;
    const DispersionRow& top = l.rows.back();
    // The last row's point among the nominal's, and the climb up to it.
    std::size_t last = 0;
    while (last + 1 < l.nominal.points.size() && l.nominal.points[last].time_s < top.time_s - 1e-9) ++last;
    const auto& pts = l.nominal.points;
    ASSERT_NEAR(pts[last].altitude_m, top.altitude_m, 1e-9);
    const double zt = pts[last].altitude_m, lat = pts[last].lat_deg;
    const double c_uv = 0.3 * std::sqrt(4.0 * 2.0);
    double i_eu = 0.0, i_ev = 0.0, i_nu = 0.0, i_nv = 0.0;
    const auto integrand = [&](std::size_t k, double z_len, bool east) {
        const double z = pts[k].altitude_m;
        const double ratio = east ? bdisp::metres_per_degree_lon(lat, zt) / bdisp::metres_per_degree_lon(lat, z)
                                  : bdisp::metres_per_degree_lat(lat, zt) / bdisp::metres_per_degree_lat(lat, z);
        return std::exp(-(zt - z) / z_len) * ratio;
    };
    for (std::size_t k = 0; k < last; ++k) {
        const double dt = pts[k + 1].time_s - pts[k].time_s;
        const auto trap = [&](double z_len, bool east) {
            return 0.5 * dt * (integrand(k, z_len, east) + integrand(k + 1, z_len, east));
        };
        i_eu += trap(2000.0, true);
        i_ev += trap(3500.0, true);
        i_nu += trap(2000.0, false);
        i_nv += trap(3500.0, false);
    }
    EXPECT_NEAR(e(0, 2), 4.0 * i_eu, 2e-3 * 4.0 * i_eu);
    EXPECT_NEAR(e(0, 3), c_uv * i_ev, 2e-3 * c_uv * i_ev);
    EXPECT_NEAR(e(1, 2), c_uv * i_nu, 2e-3 * c_uv * i_nu);
    EXPECT_NEAR(e(1, 3), 2.0 * i_nv, 2e-3 * 2.0 * i_nv);
    // The wind states stay stationary; the position block is the row's (in calm air V_E = V_N = 0: the
    // fixed-time map of the entry and the row's fixed-altitude map agree).
    EXPECT_NEAR(e(2, 2), 4.0, 1e-9);
    EXPECT_NEAR(e(3, 3), 2.0, 1e-9);
    EXPECT_NEAR(e(2, 3), c_uv, 1e-9);
    EXPECT_DOUBLE_EQ(e(0, 0), top.terms.var_east_m2());
    EXPECT_DOUBLE_EQ(e(1, 1), top.terms.var_north_m2());
    // Symmetric and positive semi-definite (a covariance).
    EXPECT_EQ(e, e.transpose());
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(e).eigenvalues().minCoeff(), -1e-6 * e.norm());
    std::printf("float entry at %.0f m: corr(E, du) %.3f, corr(N, dv) %.3f\n", zt,
                e(0, 2) / std::sqrt(e(0, 0) * e(2, 2)), e(1, 3) / std::sqrt(e(1, 1) * e(3, 3)));
}

// The float entry's position is at a fixed time (a float row is a fixed time), not at a fixed altitude: at the
// last linearised row the ascent rate is down to the 1 m/s floor, where the fixed-altitude map's -(V_E/Vz) dz
// is kilometres per unit of the gas-mass error. Truth: central differences of re-flown ascents with the gas
// mass M0 +- 0.01 sigma_M, their positions at the row's time (docs/planning.md, "Float entry"; with +0.05 sigma_M
// the balloon already floats at the row's time, 18 s before it: the response is linear only that close). Sheared
// wind (the gas mass moves the balloon through it), gas-mass error only. Measured: sigma_E 13419 m both, the
// row's fixed-altitude map 9293 m; sigma_N 2136 m both, 3786 m.
TEST(FloatPhase, EntryPositionIsTheFixedTimeResponseOfReflownAscents) {
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels m = wind_error_models({0.0, 2000.0}, {0.0, 2000.0});
    m.sigma_gas_mass_kg = b.gas_mass_kg * 0.02 / 3.0;
    const double launch_s = 1.2e9;
    const LinCovResult l = lincov_dispersion(sim, atm, launch_s, m);
    ASSERT_TRUE(l.end_position_wind_cov.has_value());
    const Eigen::Matrix4d& e = *l.end_position_wind_cov;
    const DispersionRow& top = l.rows.back();
    ASSERT_TRUE(l.nominal.reached_float);
    ASSERT_GT(l.nominal.venting_start_altitude_m, 0.0);
    ASSERT_LT(top.time_s, l.nominal.points.back().time_s);  // the row lies before the float criterion
    // Positions at the row's time of the balloons with M0 +- eps (output every 10 s: the row's time is a point).
    const double eps = 0.01 * m.sigma_gas_mass_kg;
    const auto at_row_time = [&](double dm) {
        Balloon bb = b;
        bb.gas_mass_kg += dm;
        const Trajectory t = AscentSimulator(bb, SimulationOptions{}).run(atm, launch_s);
        for (const TrajectoryPoint& p : t.points)
            if (std::abs(p.time_s - top.time_s) < 1e-6) return p;
        ADD_FAILURE() << "no point at " << top.time_s << " s (dm " << dm << " kg, the flight ends at "
                      << t.points.back().time_s << " s, " << t.points.back().altitude_m << " m: " << t.stop_reason
                      << ")";
        return TrajectoryPoint{};
    };
    const TrajectoryPoint hi = at_row_time(eps), lo = at_row_time(-eps);
    const double de_dm = std::remainder(hi.lon_deg - lo.lon_deg, 360.0) *
                         bdisp::metres_per_degree_lon(top.lat_deg, top.altitude_m) / (2.0 * eps);
    const double dn_dm =
        (hi.lat_deg - lo.lat_deg) * bdisp::metres_per_degree_lat(top.lat_deg, top.altitude_m) / (2.0 * eps);
    const double sigma_e = std::abs(de_dm) * m.sigma_gas_mass_kg, sigma_n = std::abs(dn_dm) * m.sigma_gas_mass_kg;
    std::printf(
        "float entry at %.0f m: sigma_E %.0f m (re-flown at a fixed time %.0f m; the row's fixed-altitude %.0f m), "
        "sigma_N %.0f m (%.0f m; %.0f m)\n",
        top.altitude_m, std::sqrt(e(0, 0)), sigma_e, top.sigma_east_m(), std::sqrt(e(1, 1)), sigma_n,
        top.sigma_north_m());
    EXPECT_NEAR(std::sqrt(e(0, 0)), sigma_e, 0.01 * sigma_e);
    EXPECT_NEAR(std::sqrt(e(1, 1)), sigma_n, 0.01 * sigma_n + 1.0);
    EXPECT_NEAR(e(0, 1), de_dm * dn_dm * m.sigma_gas_mass_kg * m.sigma_gas_mass_kg, 0.02 * sigma_e * sigma_n + 1.0);
}

TEST(FloatPhase, RefusesNonPositiveTau) {
    EXPECT_THROW(float_step({1, 1, 0.0, 1.0, 0.0}, 60.0), bdisp::DataError);
    EXPECT_THROW(float_step({1, 1, 1.0, 1.0, 1.5}, 60.0), bdisp::DataError);
}

TEST(FloatDrift, ConstantWindDriftsAlongTheParallelAtTheExpectedSpeed) {
    // A 20 m/s east wind at 40°N, 30 km: after 6 h the longitude has moved by
    // 20 m/s × 21600 s / ((N + h) cos φ · π/180) and the latitude not at all.
    const StandardAtmosphereField air(WindProfile::constant(20.0, 0.0));
    const TrajectoryPoint start = float_start(7200.0, 30000.0, 40.0, 9.0);
    const auto pts = drift_at_float(air, 1.2e9, start, 6 * 3600.0, 600.0);
    ASSERT_EQ(pts.size(), 36u);
    EXPECT_DOUBLE_EQ(pts.back().time_s, 7200.0 + 6 * 3600.0);
    const double dlon = 20.0 * 6 * 3600.0 / bdisp::metres_per_degree_lon(40.0, 30000.0);
    EXPECT_NEAR(pts.back().lon_deg - 9.0, dlon, 1e-9);
    EXPECT_NEAR(pts.back().lat_deg, 40.0, 1e-12);
    EXPECT_EQ(pts.back().v_up_m_s, 0.0);
}

TEST(FloatDrift, NorthWindFollowsTheMeridianArc) {
    const StandardAtmosphereField air(WindProfile::constant(0.0, 15.0));
    const TrajectoryPoint start = float_start(0.0, 25000.0, 39.9, 9.7);
    const auto pts = drift_at_float(air, 1.2e9, start, 3 * 3600.0, 3600.0, 30.0);
    // ∫ dφ (M(φ) + h) = 15 m/s × t: invert by Newton on the meridian arc, numerically.
    double lat = 39.9, s = 0.0;
    const double target = 15.0 * 3 * 3600.0;
    const int n = 200000;
    const double dlat = 2.0 / n;
    for (int i = 0; i < n && s < target; ++i) {
        const double step = bdisp::metres_per_degree_lat(lat + 0.5 * dlat, 25000.0) * dlat;
        if (s + step > target) {
            lat += dlat * (target - s) / step;
            s = target;
            break;
        }
        s += step;
        lat += dlat;
    }
    EXPECT_NEAR(pts.back().lat_deg, lat, 1e-7);
    EXPECT_NEAR(pts.back().lon_deg, 9.7, 1e-12);
}
