// Target probability (Gaussian over polygons), GeoJSON target areas, and the float-phase
// Gauss–Markov propagation, each against closed forms or an independent computation.

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "core/random.hpp"
#include "model/float_drift.hpp"
#include "model/float_phase.hpp"
#include "model/gaussian_polygon.hpp"
#include "model/target_area.hpp"

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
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

TEST(FloatPhase, RefusesNonPositiveTau) {
    EXPECT_THROW(float_step({1, 1, 0.0, 1.0, 0.0}, 60.0), bdisp::DataError);
    EXPECT_THROW(float_step({1, 1, 1.0, 1.0, 1.5}, 60.0), bdisp::DataError);
}

TEST(FloatDrift, ConstantWindDriftsAlongTheParallelAtTheExpectedSpeed) {
    // A 20 m/s east wind at 40°N, 30 km: after 6 h the longitude has moved by
    // 20 m/s × 21600 s / ((N + h) cos φ · π/180) and the latitude not at all.
    const StandardAtmosphereField air(WindProfile::constant(20.0, 0.0));
    TrajectoryPoint start;
    start.time_s = 7200.0;
    start.altitude_m = 30000.0;
    start.lat_deg = 40.0;
    start.lon_deg = 9.0;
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
    TrajectoryPoint start;
    start.altitude_m = 25000.0;
    start.lat_deg = 39.9;
    start.lon_deg = 9.7;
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
