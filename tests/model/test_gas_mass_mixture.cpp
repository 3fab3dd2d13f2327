// The gas-mass mixture (model/gas_mass_mixture.hpp): the Gauss-Hermite rule, the mixture's moments
// against the closed form of a quadratic response in xi, the ellipse probability against the
// Marcum Q function and a seeded sample, the solved k, and the node count on a night ascent.

#include "core/error.hpp"
#include "model/balloon.hpp"
#include "model/gas_mass_mixture.hpp"
#include "model/lincov.hpp"
#include "tests/support/east_edge_field.hpp"
#include "tests/support/synth_models.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <utility>

using namespace bdisp::model;

namespace {

// (2m - 1)!! = E xi^(2m) for xi ~ N(0, 1).
double double_factorial_odd(int m) {
    double r = 1.0;
    for (int i = 2 * m - 1; i > 1; i -= 2) r *= i;
    return r;
}

// Marcum Q_1(a, b) = exp(-(a^2 + b^2)/2) sum_{n>=0} (a/b)^n I_n(ab) for a < b: P(|x| > b) for x ~ N(m, I)
// in the plane with |m| = a.
double marcum_q1(double a, double b) {
    double s = 0.0;
    for (int n = 0; n < 200; ++n) s += std::pow(a / b, n) * std::cyl_bessel_i(static_cast<double>(n), a * b);
    return std::exp(-0.5 * (a * a + b * b)) * s;
}

}  // namespace

TEST(GaussHermiteRule, IntegratesTheNormalMomentsExactlyUpToDegree2nMinus1) {
    for (int n = 1; n <= 40; ++n) {
        const GaussHermiteRule r = gauss_hermite_rule(n);
        ASSERT_EQ(r.nodes.size(), static_cast<std::size_t>(n));
        for (int d = 0; d <= std::min(2 * n - 1, 24); ++d) {
            double s = 0.0, scale = 0.0;  // scale: sum of |terms|, what rounding is relative to
            for (std::size_t i = 0; i < r.nodes.size(); ++i) {
                s += r.weights[i] * std::pow(r.nodes[i], d);
                scale += r.weights[i] * std::pow(std::abs(r.nodes[i]), d);
            }
            const double want = d % 2 ? 0.0 : double_factorial_odd(d / 2);
            EXPECT_NEAR(s, want, 1e-10 * scale) << "n " << n << " degree " << d;
        }
    }
    // Degree 2n is not exact: n = 2 gives E xi^4 = 1, not 3.
    const GaussHermiteRule two = gauss_hermite_rule(2);
    EXPECT_NEAR(two.nodes[1], 1.0, 1e-15);
    EXPECT_THROW(gauss_hermite_rule(0), bdisp::DataError);
}

TEST(GasMassMixture, MomentsOfAQuadraticResponseEqualTheClosedForm) {
    // g(xi) = (a xi + b xi^2, c xi + d xi^2), C(xi) = C0 (1 + e xi^2): E g = (b, d), and with E xi^2 = 1,
    // E xi^3 = 0, E xi^4 = 3: var_E = a^2 + 2 b^2 + (1 + e) C0_EE, cov = a c + 2 b d + (1 + e) C0_EN,
    // var_N = c^2 + 2 d^2 + (1 + e) C0_NN. Degree 4 in xi: exact from 3 nodes on.
    const double a = -9690.0, b = 670.0, c = 2100.0, d = -150.0, e = 0.2;
    Eigen::Matrix2d c0;
    c0 << 4.0e7, 1.0e6, 1.0e6, 2.5e7;
    for (const int n : {3, 4, 7, 16, 31}) {
        const GaussHermiteRule r = gauss_hermite_rule(n);
        std::vector<PlaneGaussian> mix;
        for (std::size_t i = 0; i < r.nodes.size(); ++i) {
            const double x = r.nodes[i];
            mix.push_back({r.weights[i], {a * x + b * x * x, c * x + d * x * x}, c0 * (1.0 + e * x * x)});
        }
        const PlaneMoments m = mixture_moments(mix);
        EXPECT_NEAR(m.mean_m(0), b, 1e-9 * std::abs(a)) << n;
        EXPECT_NEAR(m.mean_m(1), d, 1e-9 * std::abs(a)) << n;
        const double vee = a * a + 2 * b * b + (1 + e) * c0(0, 0), ven = a * c + 2 * b * d + (1 + e) * c0(0, 1),
                     vnn = c * c + 2 * d * d + (1 + e) * c0(1, 1);
        EXPECT_NEAR(m.cov_m2(0, 0), vee, 1e-12 * vee) << n;
        EXPECT_NEAR(m.cov_m2(0, 1), ven, 1e-12 * vee) << n;
        EXPECT_NEAR(m.cov_m2(1, 1), vnn, 1e-12 * vnn) << n;
    }
}

TEST(GasMassMixture, EllipseProbabilityEqualsTheMarcumQOfAnOffsetIsotropicGaussian) {
    // x ~ N(m, s^2 I), the disc |x - c| <= k sigma (shape sigma^2 I): P = 1 - Q_1(|m - c|/s, k sigma/s).
    const double sigma = 2000.0;
    const Eigen::Matrix2d shape = sigma * sigma * Eigen::Matrix2d::Identity();
    for (const double s : {0.3 * sigma, sigma, 2.5 * sigma})
        for (const double off : {0.0, 0.5 * sigma, 3.0 * sigma})
            for (const double k : {1.0, 3.409, 5.0}) {
                const Eigen::Vector2d m(0.6 * off, -0.8 * off), centre(100.0, 50.0);
                const std::vector<PlaneGaussian> one{{1.0, m + centre, s * s * Eigen::Matrix2d::Identity()}};
                const ProbabilityEstimate p = mixture_ellipse_probability(one, centre, shape, k);
                const double want = off == 0.0 ? 1.0 - std::exp(-0.5 * k * k * sigma * sigma / (s * s))
                                               : 1.0 - marcum_q1(off / s, k * sigma / s);
                EXPECT_NEAR(p.probability, want, 1e-12) << "s " << s << " offset " << off << " k " << k;
                EXPECT_LT(p.error_bound, 1e-12);
            }
}

TEST(GasMassMixture, EllipseProbabilityOfAnAnisotropicMixtureMatchesASeededSample) {
    // Two correlated, offset components against 4e6 draws (the binomial SE of P ~ 0.9 is 1.5e-4).
    Eigen::Matrix2d c1, c2, shape;
    c1 << 9.0, 2.0, 2.0, 1.5;
    c2 << 2.0, -0.7, -0.7, 4.0;
    shape << 6.0, 1.0, 1.0, 3.0;
    const std::vector<PlaneGaussian> mix{{0.7, {1.0, -0.5}, c1}, {0.3, {-2.0, 1.0}, c2}};
    const Eigen::Vector2d centre(0.2, 0.1);
    const double k = 2.0;
    const double p = mixture_ellipse_probability(mix, centre, shape, k).probability;
    std::mt19937_64 rng(20261220);
    std::normal_distribution<double> z;
    std::uniform_real_distribution<double> u;
    const Eigen::Matrix2d inv = shape.inverse(), l1 = c1.llt().matrixL(), l2 = c2.llt().matrixL();
    const int n = 4000000;
    int in = 0;
    for (int i = 0; i < n; ++i) {
        const bool first = u(rng) < 0.7;
        const Eigen::Vector2d w(z(rng), z(rng));
        const Eigen::Vector2d x =
            first ? Eigen::Vector2d(mix[0].mean_m + l1 * w) : Eigen::Vector2d(mix[1].mean_m + l2 * w);
        const Eigen::Vector2d y = x - centre;
        in += y.dot(inv * y) <= k * k ? 1 : 0;
    }
    const double f = static_cast<double>(in) / n, se = std::sqrt(p * (1 - p) / n);
    EXPECT_NEAR(f, p, 4.0 * se) << "P " << p;
    EXPECT_GT(p, 0.5);
    EXPECT_LT(p, 0.95);
}

TEST(GasMassMixture, SolvedScaleHoldsTheProbabilityAndIsTheGaussiansForOneComponent) {
    Eigen::Matrix2d c;
    c << 4.0e6, 1.2e6, 1.2e6, 2.0e6;
    const std::vector<PlaneGaussian> gauss{{1.0, {0.0, 0.0}, c}};
    for (const double p : {0.5, 0.9, 0.997, 0.9999}) {
        const MixtureScale s = mixture_scale_for_probability(gauss, Eigen::Vector2d::Zero(), c, p);
        EXPECT_NEAR(s.k, std::sqrt(-2.0 * std::log(1.0 - p)), 1e-9) << p;
        EXPECT_LT(s.held.error_bound, 1e-10) << p;
        EXPECT_NEAR(s.held.probability, p, 1e-10) << p;
    }
    // The night's response at 20 km (docs/dispersion.md: east offset a xi + b xi^2 + c xi^3, a = -9.69 km,
    // b = +670 m, c = -45 m; the atmospheric errors 29% of the variance): the mixture holds P at its k,
    // which exceeds the Gaussian's (the convex tail), and centred at the mean the ellipse that holds P is
    // smaller than centred at the nominal with the second moments about the nominal.
    std::vector<PlaneGaussian> night;
    const GaussHermiteRule r = gauss_hermite_rule(16);
    Eigen::Matrix2d atm;
    atm << 0.29 * 9690.0 * 9690.0 / 0.71, 0.0, 0.0, 6.0e7;
    for (std::size_t i = 0; i < r.nodes.size(); ++i) {
        const double x = r.nodes[i];
        night.push_back({r.weights[i], {-9690.0 * x + 670.0 * x * x - 45.0 * x * x * x, 1500.0 * x}, atm});
    }
    const PlaneMoments m = mixture_moments(night);
    const MixtureScale at_mean = mixture_scale_for_probability(night, m.mean_m, m.cov_m2, 0.997);
    EXPECT_NEAR(mixture_ellipse_probability(night, m.mean_m, m.cov_m2, at_mean.k).probability, 0.997, 1e-10);
    EXPECT_GT(at_mean.k, std::sqrt(-2.0 * std::log(0.003)));
    const Eigen::Matrix2d about_nominal = m.cov_m2 + m.mean_m * m.mean_m.transpose();
    const MixtureScale at_nominal = mixture_scale_for_probability(night, Eigen::Vector2d::Zero(), about_nominal, 0.997);
    const double area_mean = at_mean.k * at_mean.k * std::sqrt(m.cov_m2.determinant()),
                 area_nominal = at_nominal.k * at_nominal.k * std::sqrt(about_nominal.determinant());
    std::printf("night-like toy: k %.4f at the mean, %.4f at the nominal; area ratio mean/nominal %.4f\n", at_mean.k,
                at_nominal.k, area_mean / area_nominal);
    EXPECT_LT(area_mean, area_nominal);
    EXPECT_THROW(mixture_scale_for_probability(gauss, Eigen::Vector2d::Zero(), c, 1.0), bdisp::DataError);
}

namespace {

Balloon sample_balloon() {
    return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
}

const double night_launch_s = 1172354400.0;  // 2007-02-24T22:00Z

// The night ascent of the node-count tests: the sample balloon in the standard atmosphere with a
// three-point wind, the synth lead-18 h models with the 2% (3 sigma) gas-mass error, LinCov's ellipses at
// 10, 20 and 28 km without a mixture.
struct NightToy {
    Balloon b = sample_balloon();
    StandardAtmosphereField atm{WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}})};
    AscentSimulator sim{b, SimulationOptions{}};
    PropagationModels models = bdisp::test::synth_lead18_models(b.gas_mass_kg * 0.02 / 3.0);
    DispersionOptions o = [] {
        DispersionOptions d;
        d.altitudes_m = {10000.0, 20000.0, 28000.0};
        return d;
    }();
    DispersionResult lin =
        compute_lincov_dispersion(sim, atm, night_launch_s, models, o, LinCovOptions{}, GasMassMixtureOptions{0});
};

}  // namespace

TEST(GasMassMixture, ConvergesInTheNodeCountOnANightAscent) {
    const NightToy toy;
    const StandardAtmosphereField& atm = toy.atm;
    const AscentSimulator& sim = toy.sim;
    const PropagationModels& models = toy.models;
    const DispersionOptions& o = toy.o;
    const DispersionResult& lin = toy.lin;
    ASSERT_FALSE(lin.ellipses[0].mixture);
    std::vector<DispersionResult> by_nodes;
    const std::vector<int> counts{3, 5, 9, 17, 33};
    for (const int n : counts) {
        DispersionResult r = lin;
        add_gas_mass_mixture(r, sim, atm, night_launch_s, models, LinCovOptions{}, GasMassMixtureOptions{n, 0});
        by_nodes.push_back(r);
    }
    const DispersionResult& ref = by_nodes.back();
    for (std::size_t a = 0; a < o.altitudes_m.size(); ++a) {
        ASSERT_TRUE(ref.ellipses[a].mixture) << ref.mixture_note;
        const MixtureEllipse& x = *ref.ellipses[a].mixture;
        for (std::size_t i = 0; i < counts.size(); ++i) {
            const MixtureEllipse& m = *by_nodes[i].ellipses[a].mixture;
            std::printf(
                "%5.0f m, %2d nodes: k %.5f (Gaussian %.5f), sigma_E %.1f N %.1f m (LinCov %.1f %.1f), mean E %+.1f m, "
                "LinCov ellipse holds %.5f, error %.1e\n",
                o.altitudes_m[a], counts[i], m.ellipse.k, lin.k, m.sigma_east_m(), m.sigma_north_m(),
                lin.ellipses[a].row.sigma_east_m(), lin.ellipses[a].row.sigma_north_m(), m.mean_east_m,
                m.lincov_ellipse_probability, m.probability_error);
            if (counts[i] >= 9) {  // the default on: measured k within 4e-5, sigma_E 1.1e-4 of 33 nodes
                EXPECT_NEAR(m.ellipse.k, x.ellipse.k, 1e-4 * x.ellipse.k) << counts[i];
                EXPECT_NEAR(m.sigma_east_m(), x.sigma_east_m(), 2e-4 * x.sigma_east_m()) << counts[i];
                EXPECT_NEAR(m.lincov_ellipse_probability, x.lincov_ellipse_probability, 1e-4) << counts[i];
            }
            EXPECT_NEAR(m.probability, lin.probability, 1e-9);
            // The quadrature's bound plus the weight beyond +-xi_max, 2 Phi(-5) = 5.7e-7.
            EXPECT_LT(m.probability_error, 6e-7);
            EXPECT_GT(m.probability_error, 5.7e-7);
        }
        // At night the drift is convex in the gas mass: the mixture is wider east than LinCov, its mean
        // east of the nominal (less gas: slower, longer in the eastward wind), and LinCov's ellipse
        // holds less than P.
        EXPECT_GT(x.sigma_east_m(), lin.ellipses[a].row.sigma_east_m());
        EXPECT_GT(x.mean_east_m, 0.0);
        EXPECT_LT(x.lincov_ellipse_probability, lin.probability - 0.001);
        EXPECT_GT(x.ellipse.semi_major_m, lin.ellipses[a].covariance.semi_major_m);
    }
}

using bdisp::test::EastEdgeField;

TEST(GasMassMixture, AnAltitudeANodeCannotReachSaysWhyItsFlightEnded) {
    // The node xi = -5 (less gas: slower, further east at night) leaves the field east of the nominal's 28 km
    // point and before its own (at 18.7 km): 10 km keeps the mixture, 28 km has none and the note gives the
    // node's own reason (its flight's stop), not only that it does not reach the altitude.
    const NightToy toy;
    Balloon slow = toy.b;
    slow.gas_mass_kg -= gas_mass_xi_max * toy.models.sigma_gas_mass_kg;
    SimulationOptions so;
    so.to_altitude_m = 29000.0;
    const Trajectory t = AscentSimulator(slow, so).run(toy.atm, night_launch_s);
    double lon_28_slow = 0.0;
    for (const TrajectoryPoint& p : t.points)
        if (p.altitude_m <= 28000.0) lon_28_slow = p.lon_deg;
    const double lon_28 = toy.lin.ellipses[2].row.lon_deg;
    ASSERT_GT(lon_28_slow, lon_28 + 0.01);
    const EastEdgeField edged(toy.atm, 0.5 * (lon_28 + lon_28_slow));
    DispersionResult r = toy.lin;
    add_gas_mass_mixture(r, toy.sim, edged, night_launch_s, toy.models, LinCovOptions{}, GasMassMixtureOptions{});
    EXPECT_TRUE(r.ellipses[0].mixture) << r.mixture_note;
    EXPECT_FALSE(r.ellipses[2].mixture);
    EXPECT_NE(r.mixture_note.find("none at 28000 m: the node xi = -5.00"), std::string::npos) << r.mixture_note;
    EXPECT_NE(r.mixture_note.find("leaves the test area"), std::string::npos) << r.mixture_note;
}

TEST(GasMassMixture, WithoutAGasMassErrorIsTheLinCovEllipse) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile::constant(15.0, 5.0));
    const AscentSimulator sim(b, SimulationOptions{});
    const PropagationModels models = bdisp::test::synth_lead18_models(0.0);
    DispersionOptions o;
    o.altitudes_m = {15000.0};
    const DispersionResult r = compute_lincov_dispersion(sim, atm, night_launch_s, models, o);  // the default
    ASSERT_TRUE(r.ellipses[0].mixture) << r.mixture_note;
    const MixtureEllipse& m = *r.ellipses[0].mixture;
    const EllipseAtAltitude& e = r.ellipses[0];
    EXPECT_EQ(m.n_nodes, 1);
    EXPECT_NEAR(m.ellipse.k, r.k, 1e-9);
    EXPECT_NEAR(m.sigma_east_m(), e.row.sigma_east_m(), 1e-9 * e.row.sigma_east_m());
    EXPECT_NEAR(m.ellipse.semi_major_m, e.covariance.semi_major_m, 1e-6 * e.covariance.semi_major_m);
    EXPECT_NEAR(m.mean_east_m, 0.0, 1e-9);
    EXPECT_NEAR(m.lincov_ellipse_probability, r.probability, 1e-9);
}

TEST(GasMassMixture, FlightNodesAreNestedSymmetricAndSpanTheRange) {
    for (const int n : {3, 5, 9, 17}) {
        const std::vector<double> x = gas_mass_flight_nodes(n), x2 = gas_mass_flight_nodes(2 * n - 1);
        ASSERT_EQ(x.size(), static_cast<std::size_t>(n));
        EXPECT_EQ(x.front(), -gas_mass_xi_max);
        EXPECT_EQ(x.back(), gas_mass_xi_max);
        EXPECT_EQ(x[static_cast<std::size_t>(n / 2)], 0.0);  // the nominal balloon, exactly
        for (std::size_t j = 0; j < x.size(); ++j) {
            EXPECT_EQ(x[j], -x[x.size() - 1 - j]);
            EXPECT_NEAR(x[j], x2[2 * j], 1e-15) << "n = " << n << ", node " << j << " is among those of 2n - 1";
            if (j > 0) {
                EXPECT_GT(x[j], x[j - 1]);
            }
        }
    }
    EXPECT_EQ(gas_mass_flight_nodes(1), std::vector<double>{0.0});
    EXPECT_THROW(gas_mass_flight_nodes(0), bdisp::DataError);
}

TEST(GasMassMixture, PchipIsExactOnLinesLocalAtAKinkAndDoesNotOvershoot) {
    const std::vector<double> x = gas_mass_flight_nodes(9);
    std::vector<double> line, kink, step;
    for (const double v : x) {
        line.push_back(3.0 - 2.5 * v);
        kink.push_back(v < -1.0 ? -18.0 * (v + 1.0) + 12.0 : -12.0 * v);  // slope -18 then -12, a kink at -1
        step.push_back(v < 0.5 ? 0.0 : 1.0);
    }
    const PchipInterpolant l(x, line), k(x, kink), s(x, step);
    for (double v = -5.0; v <= 5.0; v += 0.01) {
        EXPECT_NEAR(l(v), 3.0 - 2.5 * v, 1e-12) << v;
        EXPECT_GE(s(v), -1e-15) << v;  // monotone data: no overshoot
        EXPECT_LE(s(v), 1.0 + 1e-15) << v;
        // Away from the kink's two neighbouring pieces the kink does not reach.
        const auto piece = std::upper_bound(x.begin(), x.end(), v) - x.begin();
        const auto kink_piece = std::upper_bound(x.begin(), x.end(), -1.0) - x.begin();
        if (std::abs(piece - kink_piece) > 1) {
            EXPECT_NEAR(k(v), v < -1.0 ? -18.0 * (v + 1.0) + 12.0 : -12.0 * v, 1e-9) << v;
        }
    }
    for (std::size_t j = 0; j < x.size(); ++j) EXPECT_EQ(k(x[j]), kink[j]);
}

TEST(GasMassMixture, CentreNodeFromTheNominalPlanEqualsItsOwnShortenedFlight) {
    // The node xi = 0 from the caller's plan (the whole nominal ascent) and from its own flight stopped
    // 1 km above the highest altitude: the same rows there, so the same mixture.
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    const PropagationModels models = bdisp::test::synth_lead18_models(b.gas_mass_kg * 0.02 / 3.0);
    DispersionOptions o;
    o.altitudes_m = {12000.0, 20000.0};
    const LinCovPlan plan(sim, atm, night_launch_s, LinCovOptions{});
    const DispersionResult lin = dispersion_from_rows(plan.propagate(models).rows, o, "");
    DispersionResult own = lin, from_plan = lin;
    add_gas_mass_mixture(own, sim, atm, night_launch_s, models, LinCovOptions{}, GasMassMixtureOptions{5});
    add_gas_mass_mixture(from_plan, sim, atm, night_launch_s, models, LinCovOptions{}, GasMassMixtureOptions{5}, &plan);
    for (std::size_t a = 0; a < o.altitudes_m.size(); ++a) {
        ASSERT_TRUE(own.ellipses[a].mixture) << own.mixture_note;
        ASSERT_TRUE(from_plan.ellipses[a].mixture) << from_plan.mixture_note;
        const MixtureEllipse &x = *own.ellipses[a].mixture, &y = *from_plan.ellipses[a].mixture;
        EXPECT_EQ(x.n_nodes, 5);
        EXPECT_NEAR(x.mean_east_m, y.mean_east_m, 1e-9 * x.sigma_east_m());
        EXPECT_NEAR(x.sigma_east_m(), y.sigma_east_m(), 1e-12 * x.sigma_east_m());
        EXPECT_NEAR(x.sigma_north_m(), y.sigma_north_m(), 1e-12 * x.sigma_north_m());
        EXPECT_NEAR(x.ellipse.k, y.ellipse.k, 1e-12);
    }
}

TEST(GasMassMixture, CovarianceNodesAreNestedAmongTheFlownOnes) {
    EXPECT_EQ(gas_mass_covariance_count(9, 0), 9);   // every node
    EXPECT_EQ(gas_mass_covariance_count(9, 12), 9);  // more than flown: every node
    EXPECT_EQ(gas_mass_covariance_count(9, 3), 3);
    EXPECT_EQ(gas_mass_covariance_count(9, 5), 5);
    EXPECT_EQ(gas_mass_covariance_count(17, 3), 3);
    EXPECT_EQ(gas_mass_covariance_count(33, 9), 9);
    EXPECT_EQ(gas_mass_covariance_count(9, 4), 3);  // 8 is not a multiple of 3: the largest count below that nests
    EXPECT_EQ(gas_mass_covariance_count(9, 2), 9);  // fewer than 3 (xi = 0 not among them): every node
    EXPECT_EQ(gas_mass_covariance_count(7, 5), 3);  // 4 (every second of 7) would leave xi = 0 out
    EXPECT_EQ(gas_mass_covariance_count(4, 3), 4);  // no count from 3 nests: every node
    EXPECT_THROW(gas_mass_covariance_count(9, -1), bdisp::DataError);
}

TEST(GasMassMixture, FewerCovarianceNodesStayWithinTheirBoundOfTheDenseReference) {
    // The night ascent of ConvergesInTheNodeCountOnANightAscent. The option of fewer covariance nodes (9 flown
    // nodes, LinCov on 3 of them, the others' covariance interpolated) against the default, every node with
    // LinCov: the same offsets (the plain ascents are the LinCov plans' nominal ascents), so the same mixture
    // mean up to the fine grid (its spacing follows the covariance); and against the dense reference, 33 nodes
    // all with LinCov, within the bounds docs/dispersion.md states.
    const NightToy toy;
    const auto mixture = [&](int nodes, int covariance_nodes) {
        DispersionResult r = toy.lin;
        add_gas_mass_mixture(r, toy.sim, toy.atm, night_launch_s, toy.models, LinCovOptions{},
                             GasMassMixtureOptions{nodes, covariance_nodes});
        return r;
    };
    const GasMassMixtureOptions defaults;
    ASSERT_EQ(defaults.nodes, 9);
    ASSERT_EQ(defaults.covariance_nodes, 0);  // every node with LinCov
    const DispersionResult dense = mixture(33, 0), every = mixture(9, 0), five = mixture(9, 5), three = mixture(9, 3);
    for (std::size_t a = 0; a < toy.o.altitudes_m.size(); ++a) {
        ASSERT_TRUE(dense.ellipses[a].mixture) << dense.mixture_note;
        ASSERT_TRUE(three.ellipses[a].mixture) << three.mixture_note;
        const MixtureEllipse &x = *dense.ellipses[a].mixture, &e = *every.ellipses[a].mixture,
                             &m = *three.ellipses[a].mixture, &t = *five.ellipses[a].mixture;
        EXPECT_EQ(m.n_nodes, 9);
        EXPECT_EQ(m.n_covariance_nodes, 3);
        EXPECT_EQ(t.n_covariance_nodes, 5);
        EXPECT_EQ(e.n_covariance_nodes, 9);
        EXPECT_NEAR(m.mean_east_m, e.mean_east_m, 1e-4 * x.sigma_east_m());
        EXPECT_NEAR(m.mean_north_m, e.mean_north_m, 1e-4 * x.sigma_east_m());
        for (const auto& [name, y] : {std::pair{"3 of 9", &m}, std::pair{"5 of 9", &t}, std::pair{"9 of 9", &e}}) {
            std::printf(
                "%5.0f m, LinCov on %s nodes: k %.5f (dense %.5f), sigma_E %.1f (%.1f) N %.1f (%.1f) m, "
                "LinCov ellipse holds %.5f (%.5f)\n",
                toy.o.altitudes_m[a], name, y->ellipse.k, x.ellipse.k, y->sigma_east_m(), x.sigma_east_m(),
                y->sigma_north_m(), x.sigma_north_m(), y->lincov_ellipse_probability, x.lincov_ellipse_probability);
        }
        // Measured: k 0.6-1.1%, sigma_E 0.06-0.22%, sigma_N 0.12-0.38%, P 2.9-5.8e-4 (the demo window's worst
        // launch: k 2.2%, sigma 0.8%, P 1.4e-3).
        EXPECT_NEAR(m.ellipse.k, x.ellipse.k, 1.5e-2 * x.ellipse.k);
        EXPECT_NEAR(m.sigma_east_m(), x.sigma_east_m(), 5e-3 * x.sigma_east_m());
        EXPECT_NEAR(m.sigma_north_m(), x.sigma_north_m(), 5e-3 * x.sigma_north_m());
        EXPECT_NEAR(m.lincov_ellipse_probability, x.lincov_ellipse_probability, 1e-3);
        // The default (every node with LinCov) is closer: measured k 1.4-3.3e-5, sigma_E 1.1-1.2e-4, sigma_N
        // 4-6e-5 relative, P 1e-5.
        EXPECT_NEAR(e.ellipse.k, x.ellipse.k, 1e-4 * x.ellipse.k);
        EXPECT_NEAR(e.sigma_east_m(), x.sigma_east_m(), 3e-4 * x.sigma_east_m());
        EXPECT_NEAR(e.sigma_north_m(), x.sigma_north_m(), 3e-4 * x.sigma_north_m());
        EXPECT_NEAR(e.lincov_ellipse_probability, x.lincov_ellipse_probability, 1e-4);
    }
}

TEST(GasMassMixture, TheNodesCovarianceStrideStaysFarBelowTheMixturesOwnError) {
    // The night ascent of ConvergesInTheNodeCountOnANightAscent. The default, the nodes off the centre stepping
    // their covariance every 3 points (GasMassMixtureOptions::node_covariance_stride: 30 s), against stride 1 (every
    // 10 s point) and against a converged step (every node at 2.5 s): the same offsets (the nodes' positions are
    // those of every point either way), so the same mixture mean up to the fine grid; k and sigma within 1e-4 of the
    // converged step (measured: k up to 1e-6, sigma up to 6e-6; stride 1, the 10 s step, k up to 4e-6), far below
    // what the 9 nodes themselves leave against 33 (FewerCovarianceNodesStayWithinTheirBoundOfTheDenseReference: up
    // to 3e-5 in k here, 5.9e-3 on the demo's window).
    const NightToy toy;
    const auto mixture = [&](int stride, double step_s) {
        DispersionResult r = toy.lin;
        LinCovOptions lincov;
        lincov.step_s = step_s;
        GasMassMixtureOptions options;
        options.node_covariance_stride = stride;
        add_gas_mass_mixture(r, toy.sim, toy.atm, night_launch_s, toy.models, lincov, options);
        return r;
    };
    ASSERT_EQ(GasMassMixtureOptions{}.node_covariance_stride, 3);
    const DispersionResult strided = mixture(3, 10.0), every = mixture(1, 10.0), fine = mixture(1, 2.5);
    for (std::size_t a = 0; a < toy.o.altitudes_m.size(); ++a) {
        ASSERT_TRUE(strided.ellipses[a].mixture) << strided.mixture_note;
        ASSERT_TRUE(fine.ellipses[a].mixture) << fine.mixture_note;
        const MixtureEllipse &s = *strided.ellipses[a].mixture, &e = *every.ellipses[a].mixture,
                             &f = *fine.ellipses[a].mixture;
        std::printf(
            "%5.0f m: k %.6f (stride 1 %.6f, 2.5 s %.6f), sigma_E %.2f (%.2f, %.2f) N %.2f (%.2f, %.2f) m, LinCov "
            "ellipse holds %.6f (%.6f, %.6f)\n",
            toy.o.altitudes_m[a], s.ellipse.k, e.ellipse.k, f.ellipse.k, s.sigma_east_m(), e.sigma_east_m(),
            f.sigma_east_m(), s.sigma_north_m(), e.sigma_north_m(), f.sigma_north_m(), s.lincov_ellipse_probability,
            e.lincov_ellipse_probability, f.lincov_ellipse_probability);
        EXPECT_NEAR(s.mean_east_m, e.mean_east_m, 1e-4 * e.sigma_east_m());
        EXPECT_NEAR(s.mean_north_m, e.mean_north_m, 1e-4 * e.sigma_east_m());
        EXPECT_NEAR(s.ellipse.k, f.ellipse.k, 1e-4 * f.ellipse.k);
        EXPECT_NEAR(s.sigma_east_m(), f.sigma_east_m(), 1e-4 * f.sigma_east_m());
        EXPECT_NEAR(s.sigma_north_m(), f.sigma_north_m(), 1e-4 * f.sigma_north_m());
        EXPECT_NEAR(s.lincov_ellipse_probability, f.lincov_ellipse_probability, 1e-5);
    }
}

TEST(GasMassMixture, FineMixtureHasTheTruncatedNormalMomentsOfALinearOffset) {
    // Offsets g(xi) = b xi east, c xi north through 9 nodes (PCHIP is exact on lines) and covariances linear in xi
    // through the covariance nodes (every other node; the plain nodes' own covariances are garbage and must be
    // ignored). Over xi ~ N(0, 1) restricted to [lo, hi] the mixture's moments are the truncated normal's:
    // weight Phi(hi) - Phi(lo), E xi = (phi(lo) - phi(hi)) / W, E xi^2 = 1 + (lo phi(lo) - hi phi(hi)) / W.
    const std::vector<double> xi = gas_mass_flight_nodes(9);
    const double b_m = 1000.0, c_m = -300.0;
    const Eigen::Matrix2d c0 = (Eigen::Matrix2d() << 400.0, 50.0, 50.0, 900.0).finished();
    const Eigen::Matrix2d c1 = (Eigen::Matrix2d() << 30.0, -10.0, -10.0, 60.0).finished();
    std::vector<PlaneGaussian> flown;
    std::vector<bool> has_cov;
    for (std::size_t i = 0; i < xi.size(); ++i) {
        PlaneGaussian g;
        g.mean_m = {b_m * xi[i], c_m * xi[i]};
        has_cov.push_back(i % 2 == 0);
        g.cov_m2 = has_cov.back() ? Eigen::Matrix2d(c0 + xi[i] * c1) : Eigen::Matrix2d(-Eigen::Matrix2d::Identity());
        flown.push_back(g);
    }
    const auto phi = [](double x) { return std::exp(-0.5 * x * x) / std::sqrt(2.0 * std::numbers::pi); };
    const auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    for (const auto& [lo, hi] : {std::pair{-gas_mass_xi_max, gas_mass_xi_max}, std::pair{-1.0, 2.0}}) {
        std::string why;
        const std::vector<PlaneGaussian> m = gas_mass_fine_mixture(xi, flown, has_cov, lo, hi, why);
        ASSERT_TRUE(why.empty()) << why;
        ASSERT_GE(m.size(), 41U);
        double w_sum = 0.0;
        for (const PlaneGaussian& g : m) {
            w_sum += g.weight;
            const double x = g.mean_m(0) / b_m;  // the component's xi
            EXPECT_GE(x, lo - 1e-12);
            EXPECT_LE(x, hi + 1e-12);
            EXPECT_NEAR(g.mean_m(1), c_m * x, 1e-9);
            EXPECT_NEAR((g.cov_m2 - (c0 + x * c1)).norm(), 0.0, 1e-9) << "xi " << x;
        }
        EXPECT_NEAR(m.front().mean_m(0), b_m * lo, 1e-9);
        EXPECT_NEAR(m.back().mean_m(0), b_m * hi, 1e-9);
        const double w = cdf(hi) - cdf(lo);
        EXPECT_NEAR(w_sum, w, 1e-15);
        const double e1 = (phi(lo) - phi(hi)) / w, e2 = 1.0 + (lo * phi(lo) - hi * phi(hi)) / w;
        const PlaneMoments mom = mixture_moments(m);
        // The trapezoid rule: spectrally accurate on [-5, 5] (the integrand vanishes at the ends), O(h^2) on
        // [-1, 2] with h <= (2/3) 15 m / 1044 m = 0.0096 (the narrowest sigma over the offset's slope): h^2/12
        // ~ 1e-5 relative.
        const double var_x = e2 - e1 * e1;
        EXPECT_NEAR(mom.mean_m(0), b_m * e1, 1e-4 * b_m) << lo;
        EXPECT_NEAR(mom.cov_m2(0, 0), b_m * b_m * var_x + c0(0, 0) + e1 * c1(0, 0), 1e-4 * b_m * b_m) << lo;
        EXPECT_NEAR(mom.cov_m2(0, 1), b_m * c_m * var_x + c0(0, 1) + e1 * c1(0, 1), 1e-4 * b_m * std::abs(c_m)) << lo;
    }
    // A covariance node with a zero covariance: no mixture, and why.
    flown.front().cov_m2.setZero();
    std::string why;
    EXPECT_TRUE(gas_mass_fine_mixture(xi, flown, has_cov, -gas_mass_xi_max, gas_mass_xi_max, why).empty());
    EXPECT_NE(why.find("not positive definite"), std::string::npos) << why;
    EXPECT_THROW(gas_mass_fine_mixture(xi, flown, has_cov, 1.0, 1.0, why), bdisp::DataError);
}
