#include "model/gas_mass_mixture.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"

#include <fmt/core.h>
#include <boost/math/tools/toms748_solve.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

GaussHermiteRule gauss_hermite_rule(int n) {
    if (n < 1 || n > 200) throw DataError(fmt::format("the Gauss-Hermite rule needs 1 to 200 nodes, not {}", n));
    // Three-term recurrence He_{k+1} = xi He_k - k He_{k-1}: the symmetric Jacobi matrix has zero
    // diagonal and sqrt(k) off it.
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(n, n);
    for (int k = 1; k < n; ++k) j(k - 1, k) = j(k, k - 1) = std::sqrt(static_cast<double>(k));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(j);
    GaussHermiteRule r;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        r.nodes.push_back(eig.eigenvalues()(i));
        r.weights.push_back(eig.eigenvectors()(0, i) * eig.eigenvectors()(0, i));
        sum += r.weights.back();
    }
    // Exact symmetry (the eigensolver's nodes are symmetric to rounding) and weights summing to 1.
    for (int i = 0; i < n / 2; ++i) {
        const auto a = static_cast<std::size_t>(i), b = static_cast<std::size_t>(n - 1 - i);
        const double x = 0.5 * (r.nodes[b] - r.nodes[a]), w = 0.5 * (r.weights[a] + r.weights[b]);
        r.nodes[a] = -x;
        r.nodes[b] = x;
        r.weights[a] = r.weights[b] = w;
    }
    if (n % 2 == 1) r.nodes[static_cast<std::size_t>(n / 2)] = 0.0;
    for (double& w : r.weights) w /= sum;
    return r;
}

PlaneMoments mixture_moments(const std::vector<PlaneGaussian>& mixture) {
    PlaneMoments m;
    double w_sum = 0.0;
    Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
    for (const PlaneGaussian& c : mixture) {
        w_sum += c.weight;
        m.mean_m += c.weight * c.mean_m;
        second += c.weight * (c.cov_m2 + c.mean_m * c.mean_m.transpose());
    }
    if (!(w_sum > 0.0)) throw DataError("a Gaussian mixture needs a positive total weight");
    m.mean_m /= w_sum;
    m.cov_m2 = second / w_sum - m.mean_m * m.mean_m.transpose();
    return m;
}

namespace {

// Phi(b) - Phi(a) for a <= b without cancellation in the tails.
double normal_interval(double a, double b) {
    constexpr double r = std::numbers::sqrt2;
    if (a >= 0.0) return 0.5 * (std::erfc(a / r) - std::erfc(b / r));
    if (b <= 0.0) return 0.5 * (std::erfc(-b / r) - std::erfc(-a / r));
    return 1.0 - 0.5 * (std::erfc(-a / r) + std::erfc(b / r));
}

// The n-point Gauss-Legendre rule on [-1, 1] (nodes by Newton's method on P_n from the Chebyshev
// guesses, weights 2 / ((1 - x^2) P_n'(x)^2)).
struct LegendreRule {
    std::vector<double> nodes, weights;
    explicit LegendreRule(int n) {
        for (int i = 0; i < n; ++i) {
            double x = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0.0;
            for (int it = 0; it < 100; ++it) {
                double p0 = 1.0, p1 = x;
                for (int k = 2; k <= n; ++k) {
                    const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n * (x * p1 - p0) / (x * x - 1.0);
                const double dx = p1 / dp;
                x -= dx;
                if (std::abs(dx) < 1e-16) break;
            }
            nodes.push_back(x);
            weights.push_back(2.0 / ((1.0 - x * x) * dp * dp));
        }
    }
};

// P(|y| <= k) for y ~ N(m, c) in the plane (the ellipse after whitening). In the principal axes of c
// (variances l1 >= l2) y1 = k sin t, t in [-pi/2, pi/2], and y2 given y1 lies in +-k cos t:
// P = int phi((k sin t - a1)/s1)/s1 [Phi((k cos t - a2)/s2) - Phi((-k cos t - a2)/s2)] k cos t dt,
// smooth in t (no square root at the disc's edge). Only where y1 lies within 8.5 s1 of a1 (the rest
// holds < 2e-17): Gauss-Legendre with 128 points there, its error bounded by the difference to 64.
ProbabilityEstimate disc_probability(const Eigen::Vector2d& m, const Eigen::Matrix2d& c, double k) {
    static const LegendreRule fine(128), coarse(64);
    constexpr double reach = 8.5;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
    const double l1 = std::max(eig.eigenvalues()(1), 0.0), l2 = std::max(eig.eigenvalues()(0), 0.0);
    const double a1 = eig.eigenvectors().col(1).dot(m), a2 = eig.eigenvectors().col(0).dot(m);
    const double s1 = std::sqrt(l1), s2 = std::sqrt(l2);
    if (!(s1 > 0.0)) return {m.norm() <= k ? 1.0 : 0.0, 0.0};  // a point
    const double y_lo = std::max(-k, a1 - reach * s1), y_hi = std::min(k, a1 + reach * s1);
    if (!(y_lo < y_hi)) return {0.0, 0.0};  // the disc lies beyond 8.5 sigma
    const double t_lo = std::asin(y_lo / k), t_hi = std::asin(y_hi / k);
    const double mid = 0.5 * (t_lo + t_hi), half = 0.5 * (t_hi - t_lo);
    auto f = [&](double u) {
        const double t = mid + half * u;
        const double w = k * std::cos(t), z = (k * std::sin(t) - a1) / s1;
        const double inner =
            s2 > 0.0 ? normal_interval((-w - a2) / s2, (w - a2) / s2) : (std::abs(a2) <= w ? 1.0 : 0.0);
        return std::exp(-0.5 * z * z) / (s1 * std::sqrt(2.0 * std::numbers::pi)) * inner * w * half;
    };
    auto integrate = [&](const LegendreRule& r) {
        double s = 0.0;
        for (std::size_t i = 0; i < r.nodes.size(); ++i) s += r.weights[i] * f(r.nodes[i]);
        return s;
    };
    const double p = integrate(fine);
    return {std::clamp(p, 0.0, 1.0), std::abs(p - integrate(coarse)) + 2e-17};
}

}  // namespace

ProbabilityEstimate mixture_ellipse_probability(const std::vector<PlaneGaussian>& mixture,
                                                const Eigen::Vector2d& centre_m, const Eigen::Matrix2d& shape_m2,
                                                double k) {
    const Eigen::LLT<Eigen::Matrix2d> llt(shape_m2);
    if (llt.info() != Eigen::Success || !(shape_m2.determinant() > 0.0))
        throw DataError(
            fmt::format("the ellipse's covariance is not positive definite (variances {} and {} m^2, "
                        "covariance {} m^2)",
                        shape_m2(0, 0), shape_m2(1, 1), shape_m2(0, 1)));
    const Eigen::Matrix2d l_inv = llt.matrixL().solve(Eigen::Matrix2d::Identity());
    ProbabilityEstimate total;
    double w_sum = 0.0;
    for (const PlaneGaussian& c : mixture) {
        if (c.weight == 0.0) continue;
        const ProbabilityEstimate p =
            disc_probability(l_inv * (c.mean_m - centre_m), l_inv * c.cov_m2 * l_inv.transpose(), k);
        total.probability += c.weight * p.probability;
        total.error_bound += c.weight * p.error_bound;
        w_sum += c.weight;
    }
    total.probability /= w_sum;
    total.error_bound /= w_sum;
    return total;
}

MixtureScale mixture_scale_for_probability(const std::vector<PlaneGaussian>& mixture, const Eigen::Vector2d& centre_m,
                                           const Eigen::Matrix2d& shape_m2, double probability) {
    if (!(probability > 0.0 && probability < 1.0))
        throw DataError(fmt::format("the probability of an ellipse must lie in (0, 1), not {}", probability));
    auto residual = [&](double k) {
        return mixture_ellipse_probability(mixture, centre_m, shape_m2, k).probability - probability;
    };
    // Bracket the root from the Gaussian's k, then TOMS 748.
    const double k_gauss = std::sqrt(-2.0 * std::log1p(-probability));
    double lo = 0.5 * k_gauss, hi = 2.0 * k_gauss;
    for (int i = 0; i < 60 && residual(lo) > 0.0; ++i) lo *= 0.5;
    for (int i = 0; i < 60 && residual(hi) < 0.0; ++i) hi *= 2.0;
    std::uintmax_t iterations = 100;
    const auto [a, b] =
        boost::math::tools::toms748_solve(residual, lo, hi, boost::math::tools::eps_tolerance<double>(40), iterations);
    MixtureScale s;
    s.k = 0.5 * (a + b);
    s.held = mixture_ellipse_probability(mixture, centre_m, shape_m2, s.k);
    s.held.error_bound += std::abs(s.held.probability - probability);
    return s;
}

namespace {

// A LinCov row's position and covariance at altitude h, linear in altitude between rows (as
// dispersion_from_rows interpolates the nominal's): nullopt outside the rows.
struct RowAt {
    double lat_deg, lon_deg;
    Eigen::Matrix2d cov_m2;
};

// Where the ascent `points` first reaches altitude h while rising (lat, lon; linear in altitude).
std::optional<std::pair<double, double>> ascent_position_at(const std::vector<TrajectoryPoint>& points, double h) {
    for (std::size_t i = 1; i < points.size(); ++i) {
        const TrajectoryPoint& a = points[i - 1];
        const TrajectoryPoint& b = points[i];
        if (a.altitude_m <= h && b.altitude_m >= h && b.altitude_m > a.altitude_m) {
            const double f = (h - a.altitude_m) / (b.altitude_m - a.altitude_m);
            return std::pair<double, double>{a.lat_deg + f * (b.lat_deg - a.lat_deg),
                                             a.lon_deg + f * (b.lon_deg - a.lon_deg)};
        }
    }
    return std::nullopt;
}

std::optional<RowAt> row_at(const std::vector<DispersionRow>& rows, double h) {
    if (rows.size() < 2 || h < rows.front().altitude_m || h > rows.back().altitude_m) return std::nullopt;
    std::size_t i = 1;
    while (i + 1 < rows.size() && rows[i].altitude_m < h) ++i;
    const DispersionRow& lo = rows[i - 1];
    const DispersionRow& hi = rows[i];
    const double f = (h - lo.altitude_m) / (hi.altitude_m - lo.altitude_m);
    auto mix = [f](double a, double b) { return a + f * (b - a); };
    RowAt r{mix(lo.lat_deg, hi.lat_deg), mix(lo.lon_deg, hi.lon_deg), Eigen::Matrix2d::Zero()};
    r.cov_m2(0, 0) = mix(lo.terms.var_east_m2(), hi.terms.var_east_m2());
    r.cov_m2(1, 1) = mix(lo.terms.var_north_m2(), hi.terms.var_north_m2());
    r.cov_m2(0, 1) = r.cov_m2(1, 0) = mix(lo.terms.cov_east_north_m2(), hi.terms.cov_east_north_m2());
    return r;
}

}  // namespace

void add_gas_mass_mixture(DispersionResult& r, const AscentSimulator& simulator, const AtmosphereField& forecast,
                          double launch_time_s, const PropagationModels& models, const LinCovOptions& lincov,
                          const GasMassMixtureOptions& options) {
    if (options.nodes < 0) throw DataError(fmt::format("the gas-mass mixture needs >= 0 nodes, not {}", options.nodes));
    if (options.nodes == 0 || r.ellipses.empty()) return;
    const double sigma_m = models.sigma_gas_mass_kg;
    GaussHermiteRule rule = gauss_hermite_rule(sigma_m > 0.0 ? options.nodes : 1);
    // Nodes of weight below 1e-12 are left out (not flown: far out, a balloon may not even rise); their
    // total weight is added to the error bound of every probability.
    double dropped = 0.0;
    {
        GaussHermiteRule kept;
        for (std::size_t i = 0; i < rule.nodes.size(); ++i) {
            if (rule.weights[i] < 1e-12) {
                dropped += rule.weights[i];
                continue;
            }
            kept.nodes.push_back(rule.nodes[i]);
            kept.weights.push_back(rule.weights[i]);
        }
        rule = std::move(kept);
    }
    PropagationModels atmospheric = models;
    atmospheric.sigma_gas_mass_kg = 0.0;
    // Per node: its LinCov rows (atmospheric errors alone) and its whole ascent, or why it has none.
    std::vector<std::vector<DispersionRow>> node_rows;
    std::vector<std::vector<TrajectoryPoint>> node_points;
    std::vector<std::string> node_failure;
    for (const double xi : rule.nodes) {
        Balloon b = simulator.balloon();
        b.gas_mass_kg += sigma_m * xi;
        try {
            const AscentSimulator s(b, simulator.options());
            LinCovResult l = LinCovPlan(s, forecast, launch_time_s, lincov).propagate(atmospheric);
            node_rows.push_back(std::move(l.rows));
            node_points.push_back(std::move(l.nominal.points));
            node_failure.emplace_back();
        } catch (const DataError& e) {
            node_rows.emplace_back();
            node_points.emplace_back();
            node_failure.push_back(
                fmt::format("the node xi = {:+.2f} (gas mass {:.2f} kg) cannot fly: {}", xi, b.gas_mass_kg, e.what()));
        }
    }
    const double lincov_p = r.probability;
    r.mixture_note = fmt::format(
        "gas-mass mixture: {} Gauss-Hermite node(s) over the gas-mass error (sigma_M {:.3g} kg, xi {:+.2f} to {:+.2f}; "
        "{} of weight below 1e-12 left out), "
        "each a re-flown ascent with LinCov of the atmospheric errors; its ellipse is centred at the mixture mean and "
        "holds P = {:.4g} of the mixture",
        rule.nodes.size(), sigma_m, rule.nodes.front(), rule.nodes.back(),
        (sigma_m > 0.0 ? static_cast<std::size_t>(options.nodes) : 1u) - rule.nodes.size(), lincov_p);
    for (EllipseAtAltitude& e : r.ellipses) {
        const double h = e.row.altitude_m, lat0 = e.row.lat_deg, lon0 = e.row.lon_deg;
        const double m_lon = metres_per_degree_lon(lat0, h), m_lat = metres_per_degree_lat(lat0, h);
        std::vector<PlaneGaussian> mixture;
        std::string missing;
        double held_m = 0.0;  // the longest altitude span over which a node's covariance is held
        for (std::size_t i = 0; i < rule.nodes.size() && missing.empty(); ++i) {
            if (!node_failure[i].empty()) {
                missing = node_failure[i];
                break;
            }
            std::optional<RowAt> at = row_at(node_rows[i], h);
            if (!at && h > node_rows[i].back().altitude_m) {
                // The node reaches its design volume below h and vents (not linearised): its position at h from
                // its own ascent, its covariance held at the top of its linearised part.
                if (const std::optional<RowAt> top = row_at(node_rows[i], node_rows[i].back().altitude_m))
                    if (const std::optional<std::pair<double, double>> pos = ascent_position_at(node_points[i], h)) {
                        at = RowAt{pos->first, pos->second, top->cov_m2};
                        held_m = std::max(held_m, h - node_rows[i].back().altitude_m);
                    }
            }
            if (!at) {
                missing = fmt::format(
                    "the node xi = {:+.2f} is linearised from {:.0f} to {:.0f} m and its ascent does "
                    "not reach {:.0f} m",
                    rule.nodes[i], node_rows[i].front().altitude_m, node_rows[i].back().altitude_m, h);
                break;
            }
            PlaneGaussian c;
            c.weight = rule.weights[i];
            c.mean_m = {std::remainder(at->lon_deg - lon0, 360.0) * m_lon, (at->lat_deg - lat0) * m_lat};
            c.cov_m2 = at->cov_m2;
            mixture.push_back(c);
        }
        if (!missing.empty()) {
            r.mixture_note += fmt::format("; none at {:.0f} m: {}", h, missing);
            continue;
        }
        const PlaneMoments mom = mixture_moments(mixture);
        const MixtureScale scale = mixture_scale_for_probability(mixture, mom.mean_m, mom.cov_m2, lincov_p);
        MixtureEllipse m;
        m.n_nodes = static_cast<int>(mixture.size());
        m.mean_east_m = mom.mean_m(0);
        m.mean_north_m = mom.mean_m(1);
        m.var_east_m2 = mom.cov_m2(0, 0);
        m.var_north_m2 = mom.cov_m2(1, 1);
        m.cov_east_north_m2 = mom.cov_m2(0, 1);
        m.centre_lat_deg = lat0 + m.mean_north_m / m_lat;
        m.centre_lon_deg = lon0 + m.mean_east_m / m_lon;
        m.ellipse = covariance_ellipse(m.var_east_m2, m.var_north_m2, m.cov_east_north_m2, scale.k);
        m.probability = scale.held.probability;
        m.probability_error = scale.held.error_bound + dropped;
        // The single-Gaussian LinCov ellipse (centred at the nominal) under the mixture.
        Eigen::Matrix2d lin;
        lin << e.row.terms.var_east_m2(), e.row.terms.cov_east_north_m2(), e.row.terms.cov_east_north_m2(),
            e.row.terms.var_north_m2();
        const ProbabilityEstimate held = mixture_ellipse_probability(mixture, Eigen::Vector2d::Zero(), lin, r.k);
        m.lincov_ellipse_probability = held.probability;
        m.covariance_held_m = held_m;
        if (held_m > 0.0)
            r.mixture_note += fmt::format(
                "; at {:.0f} m some nodes vent below it (the venting phase is not linearised): their position is their "
                "own ascent's, their atmospheric covariance held over up to {:.0f} m",
                h, held_m);
        e.mixture = m;
    }
}

}  // namespace bdisp::model
