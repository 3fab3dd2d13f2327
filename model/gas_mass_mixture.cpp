#include "model/gas_mass_mixture.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"

#include <fmt/core.h>
#include <boost/math/tools/toms748_solve.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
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
// One component whitened by the ellipse's shape, in its principal axes: weight, mean (a1, a2) and sigmas
// (s1 >= s2) along them.
struct WhiteComponent {
    double weight, a1, a2, s1, s2, distance;
};

ProbabilityEstimate disc_probability(const WhiteComponent& c, double k, bool with_bound) {
    static const LegendreRule fine(128), coarse(64);
    constexpr double reach = 8.5;
    const double a1 = c.a1, a2 = c.a2, s1 = c.s1, s2 = c.s2;
    if (!(s1 > 0.0)) return {c.distance <= k ? 1.0 : 0.0, 0.0};  // a point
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
    return {std::clamp(p, 0.0, 1.0), with_bound ? std::abs(p - integrate(coarse)) + 2e-17 : 0.0};
}

std::vector<WhiteComponent> whiten(const std::vector<PlaneGaussian>& mixture, const Eigen::Vector2d& centre_m,
                                   const Eigen::Matrix2d& shape_m2) {
    const Eigen::LLT<Eigen::Matrix2d> llt(shape_m2);
    if (llt.info() != Eigen::Success || !(shape_m2.determinant() > 0.0))
        throw DataError(
            fmt::format("the ellipse's covariance is not positive definite (variances {} and {} m^2, "
                        "covariance {} m^2)",
                        shape_m2(0, 0), shape_m2(1, 1), shape_m2(0, 1)));
    const Eigen::Matrix2d l_inv = llt.matrixL().solve(Eigen::Matrix2d::Identity());
    std::vector<WhiteComponent> out;
    for (const PlaneGaussian& c : mixture) {
        if (c.weight == 0.0) continue;
        const Eigen::Vector2d m = l_inv * (c.mean_m - centre_m);
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(l_inv * c.cov_m2 * l_inv.transpose());
        const double l1 = std::max(eig.eigenvalues()(1), 0.0), l2 = std::max(eig.eigenvalues()(0), 0.0);
        out.push_back({c.weight, eig.eigenvectors().col(1).dot(m), eig.eigenvectors().col(0).dot(m), std::sqrt(l1),
                       std::sqrt(l2), m.norm()});
    }
    return out;
}

ProbabilityEstimate white_probability(const std::vector<WhiteComponent>& mixture, double k, bool with_bound) {
    ProbabilityEstimate total;
    double w_sum = 0.0;
    for (const WhiteComponent& c : mixture) {
        const ProbabilityEstimate p = disc_probability(c, k, with_bound);
        total.probability += c.weight * p.probability;
        total.error_bound += c.weight * p.error_bound;
        w_sum += c.weight;
    }
    total.probability /= w_sum;
    total.error_bound /= w_sum;
    return total;
}

}  // namespace

ProbabilityEstimate mixture_ellipse_probability(const std::vector<PlaneGaussian>& mixture,
                                                const Eigen::Vector2d& centre_m, const Eigen::Matrix2d& shape_m2,
                                                double k) {
    return white_probability(whiten(mixture, centre_m, shape_m2), k, true);
}

MixtureScale mixture_scale_for_probability(const std::vector<PlaneGaussian>& mixture, const Eigen::Vector2d& centre_m,
                                           const Eigen::Matrix2d& shape_m2, double probability) {
    if (!(probability > 0.0 && probability < 1.0))
        throw DataError(fmt::format("the probability of an ellipse must lie in (0, 1), not {}", probability));
    const std::vector<WhiteComponent> white = whiten(mixture, centre_m, shape_m2);
    // The root's iterations without the quadrature's bound (its coarse rule); the bound at the root.
    auto residual = [&](double k) { return white_probability(white, k, false).probability - probability; };
    // Bracket the root about the Gaussian's k (a mixture's lies within a few tens of per cent of it), widening
    // until it holds, then TOMS 748 from the bracket's values.
    const double k_gauss = std::sqrt(-2.0 * std::log1p(-probability));
    double lo = 0.9 * k_gauss, hi = 1.25 * k_gauss, f_lo = residual(lo), f_hi = residual(hi);
    for (int i = 0; i < 60 && f_lo > 0.0; ++i) f_lo = residual(lo *= 0.5);
    for (int i = 0; i < 60 && f_hi < 0.0; ++i) f_hi = residual(hi *= 2.0);
    std::uintmax_t iterations = 100;
    const auto [a, b] = boost::math::tools::toms748_solve(residual, lo, hi, f_lo, f_hi,
                                                          boost::math::tools::eps_tolerance<double>(40), iterations);
    MixtureScale s;
    s.k = 0.5 * (a + b);
    s.held = white_probability(white, s.k, true);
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

std::vector<double> gas_mass_flight_nodes(int n) {
    if (n < 1 || n > 200) throw DataError(fmt::format("the gas-mass mixture flies 1 to 200 nodes, not {}", n));
    if (n == 1) return {0.0};
    // xi = xi_max sinh(a u) / sinh(a), u uniform on [-1, 1]: nested (those of n are among those of
    // 2n - 1), denser where the normal weight is (a = 2: spacing 0.28 xi_max / (n - 1) at the centre,
    // 1.04 xi_max / (n - 1) at the ends).
    constexpr double a = 2.0;
    std::vector<double> x(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) {
        const int k = 2 * j - (n - 1);  // u = k / (n - 1), exactly antisymmetric
        x[static_cast<std::size_t>(j)] = gas_mass_xi_max * std::sinh(a * k / (n - 1)) / std::sinh(a);
    }
    x.front() = -gas_mass_xi_max;
    x.back() = gas_mass_xi_max;
    return x;
}

int gas_mass_covariance_count(int flown, int covariance_nodes) {
    if (covariance_nodes < 0)
        throw DataError(fmt::format("the gas-mass mixture needs >= 0 covariance nodes, not {}", covariance_nodes));
    if (covariance_nodes == 0 || covariance_nodes >= flown) return flown;
    // Nested: every ((flown - 1) / (c - 1))-th node; with xi = 0 among them when it is flown (odd counts).
    for (int c = covariance_nodes; c >= 3; --c)
        if ((flown - 1) % (c - 1) == 0 && (flown % 2 == 0 || c % 2 == 1)) return c;
    return flown;
}

PchipInterpolant::PchipInterpolant(std::vector<double> x, std::vector<double> y)
    : m_x(std::move(x)), m_y(std::move(y)), m_d(m_x.size(), 0.0) {
    const std::size_t n = m_x.size();
    if (n != m_y.size() || n < 1) throw DataError("an interpolant needs as many values as nodes, at least one");
    for (std::size_t i = 1; i < n; ++i)
        if (!(m_x[i] > m_x[i - 1])) throw DataError("the nodes of an interpolant must increase");
    if (n == 1) return;
    std::vector<double> h(n - 1), delta(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i) {
        h[i] = m_x[i + 1] - m_x[i];
        delta[i] = (m_y[i + 1] - m_y[i]) / h[i];
    }
    if (n == 2) {
        m_d[0] = m_d[1] = delta[0];
        return;
    }
    // Interior slopes: the weighted harmonic mean of the two secants (Fritsch-Butland), 0 at an extremum.
    for (std::size_t i = 1; i + 1 < n; ++i) {
        if (delta[i - 1] * delta[i] <= 0.0) continue;
        const double w1 = 2.0 * h[i] + h[i - 1], w2 = h[i] + 2.0 * h[i - 1];
        m_d[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i]);
    }
    // Ends: the three-point formula, kept to the sign of the end secant and within 3 times it.
    const auto end_slope = [](double h0, double h1, double d0, double d1) {
        double d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if (d * d0 <= 0.0) return 0.0;
        if (d0 * d1 <= 0.0 && std::abs(d) > 3.0 * std::abs(d0)) d = 3.0 * d0;
        return d;
    };
    m_d[0] = end_slope(h[0], h[1], delta[0], delta[1]);
    m_d[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
}

double PchipInterpolant::operator()(double x) const {
    const std::size_t n = m_x.size();
    if (n == 1) return m_y[0];
    std::size_t i = static_cast<std::size_t>(std::upper_bound(m_x.begin(), m_x.end(), x) - m_x.begin());
    i = std::clamp<std::size_t>(i, 1, n - 1) - 1;
    const double h = m_x[i + 1] - m_x[i], t = (x - m_x[i]) / h;
    const double t2 = t * t, t3 = t2 * t;
    return (2.0 * t3 - 3.0 * t2 + 1.0) * m_y[i] + (t3 - 2.0 * t2 + t) * h * m_d[i] +
           (-2.0 * t3 + 3.0 * t2) * m_y[i + 1] + (t3 - t2) * h * m_d[i + 1];
}

namespace {

// The tail weight beyond +-gas_mass_xi_max, 2 Phi(-xi_max).
double gas_mass_tail_weight() { return std::erfc(gas_mass_xi_max / std::numbers::sqrt2); }

}  // namespace

std::vector<PlaneGaussian> gas_mass_fine_mixture(const std::vector<double>& xi_flown,
                                                 const std::vector<PlaneGaussian>& flown,
                                                 const std::vector<bool>& has_covariance, double xi_lo, double xi_hi,
                                                 std::string& why_not) {
    const std::size_t n = xi_flown.size();
    if (n < 2 || flown.size() != n || has_covariance.size() != n)
        throw DataError(
            fmt::format("the gas-mass fine mixture needs >= 2 flown nodes, each with its offset and "
                        "covariance flag ({} nodes, {} offsets, {} flags)",
                        n, flown.size(), has_covariance.size()));
    if (!(xi_lo < xi_hi))
        throw DataError(fmt::format("the gas-mass fine mixture's range [{}, {}] in xi is empty", xi_lo, xi_hi));
    // The fine grid in xi: uniform on [xi_lo, xi_hi] (the trapezoid rule of a smooth integrand that vanishes at
    // the ends converges faster than any power of the spacing), its spacing at most 0.25 and at most 2/3 of the
    // narrower node's atmospheric sigma (along its smallest axis) over the offset's slope |dg/dxi| between any two
    // flown nodes whose interval holds a normal weight of at least gas_mass_coarse_weight within [xi_lo, xi_hi]
    // (so that neighbouring components overlap where the weight is). Weights phi(xi) h, halved at the ends,
    // normalised to the normal weight of [xi_lo, xi_hi] (docs/dispersion.md, "The gas-mass mixture"). The offsets
    // are interpolated between every flown node, the covariances between the covariance nodes (a plain node's
    // covariance is the interpolant's at its xi).
    std::vector<double> ve, vn, xi_cov, ce, cn, cen, narrow_m;
    for (std::size_t i = 0; i < n; ++i) {
        ve.push_back(flown[i].mean_m(0));
        vn.push_back(flown[i].mean_m(1));
        if (!has_covariance[i]) continue;
        xi_cov.push_back(xi_flown[i]);
        ce.push_back(flown[i].cov_m2(0, 0));
        cn.push_back(flown[i].cov_m2(1, 1));
        cen.push_back(flown[i].cov_m2(0, 1));
    }
    if (xi_cov.empty()) throw DataError("the gas-mass fine mixture needs at least one node with a covariance");
    const PchipInterpolant ie(xi_flown, ve), in(xi_flown, vn), iee(xi_cov, ce), inn(xi_cov, cn), ien(xi_cov, cen);
    const auto covariance_at = [&](double xi) {
        Eigen::Matrix2d c;
        c << iee(xi), ien(xi), ien(xi), inn(xi);
        return c;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(has_covariance[i] ? flown[i].cov_m2
                                                                                   : covariance_at(xi_flown[i]));
        narrow_m.push_back(std::sqrt(std::max(eig.eigenvalues()(0), 0.0)));
    }
    const auto normal_cdf = [](double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); };
    double spacing = 0.25;
    for (std::size_t i = 1; i < n; ++i) {
        const double a = xi_flown[i - 1], b = xi_flown[i];
        if (b <= xi_lo || a >= xi_hi) continue;
        if (normal_cdf(std::min(b, xi_hi)) - normal_cdf(std::max(a, xi_lo)) < gas_mass_coarse_weight) continue;
        const double dg = (flown[i].mean_m - flown[i - 1].mean_m).norm();
        const double sigma = std::min(narrow_m[i - 1], narrow_m[i]);
        if (dg > 0.0) spacing = std::min(spacing, 2.0 / 3.0 * sigma * (b - a) / dg);
    }
    const int n_pieces = std::clamp(static_cast<int>(std::ceil((xi_hi - xi_lo) / spacing)), 40, gas_mass_max_fine);
    const double mid = 0.5 * (xi_lo + xi_hi), half = 0.5 * (xi_hi - xi_lo);
    std::vector<double> fine;
    for (int k = 0; k <= n_pieces; ++k) fine.push_back(mid + half * (2.0 * k - n_pieces) / n_pieces);
    std::vector<PlaneGaussian> mixture;
    double w_sum = 0.0;
    for (std::size_t k = 0; k < fine.size(); ++k) {
        const double xi = fine[k];
        const double left = k > 0 ? xi - fine[k - 1] : 0.0, right = k + 1 < fine.size() ? fine[k + 1] - xi : 0.0;
        PlaneGaussian c;
        c.weight = 0.5 * (left + right) * std::exp(-0.5 * xi * xi);
        c.mean_m = {ie(xi), in(xi)};
        c.cov_m2 = covariance_at(xi);
        if (!(c.cov_m2(0, 0) > 0.0 && c.cov_m2.determinant() > 0.0)) {
            why_not = fmt::format(
                "the covariance interpolated between the re-flown nodes is not positive definite at xi = {:+.2f} "
                "(fly more nodes)",
                xi);
            return {};
        }
        w_sum += c.weight;
        mixture.push_back(c);
    }
    const double weight = normal_interval(xi_lo, xi_hi);
    for (PlaneGaussian& c : mixture) c.weight *= weight / w_sum;
    return mixture;
}

MixtureEllipse gas_mass_mixture_ellipse(const std::vector<PlaneGaussian>& mixture, int n_nodes, int n_covariance_nodes,
                                        double lat0_deg, double lon0_deg, double altitude_m,
                                        const Eigen::Matrix2d& lincov_m2, double k, double probability,
                                        double weight_left_out) {
    const double m_lon = metres_per_degree_lon(lat0_deg, altitude_m),
                 m_lat = metres_per_degree_lat(lat0_deg, altitude_m);
    const PlaneMoments mom = mixture_moments(mixture);
    const MixtureScale scale = mixture_scale_for_probability(mixture, mom.mean_m, mom.cov_m2, probability);
    MixtureEllipse m;
    m.n_nodes = n_nodes;
    m.n_covariance_nodes = n_covariance_nodes;
    m.mean_east_m = mom.mean_m(0);
    m.mean_north_m = mom.mean_m(1);
    m.var_east_m2 = mom.cov_m2(0, 0);
    m.var_north_m2 = mom.cov_m2(1, 1);
    m.cov_east_north_m2 = mom.cov_m2(0, 1);
    m.centre_lat_deg = lat0_deg + m.mean_north_m / m_lat;
    m.centre_lon_deg = lon0_deg + m.mean_east_m / m_lon;
    m.ellipse = covariance_ellipse(m.var_east_m2, m.var_north_m2, m.cov_east_north_m2, scale.k);
    m.probability = scale.held.probability;
    m.probability_error = scale.held.error_bound + weight_left_out;
    // The single-Gaussian LinCov ellipse (centred at the nominal) under the mixture.
    const ProbabilityEstimate held = mixture_ellipse_probability(mixture, Eigen::Vector2d::Zero(), lincov_m2, k);
    m.lincov_ellipse_probability = held.probability;
    for (const PlaneGaussian& c : mixture)
        m.components.push_back({c.weight, c.mean_m(0), c.mean_m(1), c.cov_m2(0, 0), c.cov_m2(1, 1), c.cov_m2(0, 1)});
    m.weight_left_out = weight_left_out;
    return m;
}

void add_gas_mass_mixture(DispersionResult& r, const AscentSimulator& simulator, const AtmosphereField& forecast,
                          double launch_time_s, const PropagationModels& models, const LinCovOptions& lincov,
                          const GasMassMixtureOptions& options, const LinCovPlan* nominal_plan) {
    if (options.nodes < 0) throw DataError(fmt::format("the gas-mass mixture needs >= 0 nodes, not {}", options.nodes));
    if (options.nodes == 0 || r.ellipses.empty()) return;
    const double sigma_m = models.sigma_gas_mass_kg;
    // The flown nodes on [-xi_max, xi_max] (one, xi = 0, without a gas-mass error).
    const std::vector<double> xi_flown = gas_mass_flight_nodes(sigma_m > 0.0 ? std::max(options.nodes, 3) : 1);
    const bool one = xi_flown.size() == 1;
    // Every stride-th flown node (the nodes of gas_mass_covariance_count, nested) propagates LinCov; the
    // others fly the plain ascent for their offset alone.
    const std::size_t stride =
        one ? 1
            : (xi_flown.size() - 1) /
                  static_cast<std::size_t>(
                      gas_mass_covariance_count(static_cast<int>(xi_flown.size()), options.covariance_nodes) - 1);
    const auto is_covariance_node = [&](std::size_t j) { return j % stride == 0; };
    const double tail = one ? 0.0 : gas_mass_tail_weight();
    PropagationModels atmospheric = models;
    atmospheric.sigma_gas_mass_kg = 0.0;
    // The nodes off the centre step their covariance every node_covariance_stride points (LinCovOptions); the
    // centre, the nominal balloon, as the nominal's plan does.
    LinCovOptions node_lincov = lincov;
    node_lincov.covariance_stride = options.node_covariance_stride;
    // A node is flown only as high as the mixture is asked for: up to gas_mass_node_stop_margin_m above
    // the highest ellipse altitude (its rows there are those of the whole flight: the integrator's steps
    // before the stop are the same), or to float when that lies lower.
    double top_m = 0.0;
    double bottom_m = std::numeric_limits<double>::infinity();
    for (const EllipseAtAltitude& e : r.ellipses) {
        top_m = std::max(top_m, e.row.altitude_m);
        bottom_m = std::min(bottom_m, e.row.altitude_m);
    }
    SimulationOptions node_options = simulator.options();
    const double stop_m = top_m + gas_mass_node_stop_margin_m;
    if (!node_options.to_altitude_m || *node_options.to_altitude_m > stop_m) node_options.to_altitude_m = stop_m;
    // The plain nodes fly the ascent a LinCov plan flies (written every LinCov step, as LinCovPlan writes its
    // nominal): the same points, so the same offsets as a covariance node's.
    SimulationOptions plain_options = node_options;
    plain_options.output_dt_s = lincov.step_s;
    plain_options.output_altitudes_m.clear();
    plain_options.output_stop_point = false;
    // Per node: its LinCov rows (atmospheric errors alone; covariance nodes only) and its whole ascent, or why
    // it has none.
    std::vector<std::vector<DispersionRow>> node_rows;
    std::vector<std::vector<TrajectoryPoint>> node_points;
    std::vector<std::string> node_failure;
    // Why a node's flight ended before its stop altitude when it did not end at float (e.g. it left the forecast
    // area): the reason a missing altitude is missing, not the balloon's.
    std::vector<std::string> node_stop;
    const auto stop_of = [](const Trajectory& t) {
        return t.complete || t.reached_target || t.points.empty()
                   ? std::string()
                   : fmt::format("its flight ends at {:.0f} m: {}", t.points.back().altitude_m, t.stop_reason);
    };
    for (std::size_t j = 0; j < xi_flown.size(); ++j) {
        const double xi = xi_flown[j];
        Balloon b = simulator.balloon();
        b.gas_mass_kg += sigma_m * xi;
        try {
            if (!is_covariance_node(j)) {
                Trajectory t = AscentSimulator(b, plain_options).run(forecast, launch_time_s);
                node_rows.emplace_back();
                node_stop.push_back(stop_of(t));
                node_points.push_back(std::move(t.points));
                node_failure.emplace_back();
                continue;
            }
            // The node xi = 0 is the nominal balloon: its plan is the nominal's when the caller has one.
            LinCovResult l = xi == 0.0 && nominal_plan != nullptr
                                 ? nominal_plan->propagate(atmospheric)
                                 : LinCovPlan(AscentSimulator(b, node_options), forecast, launch_time_s,
                                              xi == 0.0 ? lincov : node_lincov)
                                       .propagate(atmospheric);
            node_rows.push_back(std::move(l.rows));
            node_stop.push_back(stop_of(l.nominal));
            node_points.push_back(std::move(l.nominal.points));
            node_failure.emplace_back();
        } catch (const DataError& e) {
            node_rows.emplace_back();
            node_stop.emplace_back();
            node_points.emplace_back();
            node_failure.push_back(
                fmt::format("the node xi = {:+.2f} (gas mass {:.2f} kg) cannot fly: {}", xi, b.gas_mass_kg, e.what()));
        }
        // A node that cannot fly or does not reach the lowest altitude leaves every altitude without a mixture
        // (each altitude's loop below stops at the first node that has none there, this one or an earlier):
        // the nodes after it are not flown.
        double reach_m = -std::numeric_limits<double>::infinity();
        for (const TrajectoryPoint& p : node_points.back()) reach_m = std::max(reach_m, p.altitude_m);
        if (!node_failure.back().empty() || reach_m < bottom_m) break;
    }
    const double lincov_p = r.probability;
    r.mixture_note =
        one ? fmt::format("gas-mass mixture: no gas-mass error, one node (LinCov's Gaussian); holds P = {:.4g}",
                          lincov_p)
            : fmt::format(
                  "gas-mass mixture: {} re-flown ascents with LinCov of the atmospheric errors at xi = {:+.2f} to "
                  "{:+.2f} (sigma_M {:.3g} kg), their offsets and covariances interpolated (piecewise cubic, "
                  "monotone) in xi and integrated over xi ~ N(0, 1) on a fine grid (the weight {:.2g} beyond +-{:g} "
                  "left out); "
                  "its ellipse is centred at the mixture mean and holds P = {:.4g} of the mixture",
                  xi_flown.size(), xi_flown.front(), xi_flown.back(), sigma_m, tail, gas_mass_xi_max, lincov_p);
    for (EllipseAtAltitude& e : r.ellipses) {
        const double h = e.row.altitude_m, lat0 = e.row.lat_deg, lon0 = e.row.lon_deg;
        const double m_lon = metres_per_degree_lon(lat0, h), m_lat = metres_per_degree_lat(lat0, h);
        std::vector<PlaneGaussian> flown;  // per flown node: offset and covariance at h
        std::string missing;
        double held_m = 0.0;  // the longest altitude span over which a node's covariance is held
        for (std::size_t i = 0; i < xi_flown.size() && missing.empty(); ++i) {
            if (i >= node_failure.size()) {  // not flown: an earlier node has no mixture here (not reached)
                missing = fmt::format("the node xi = {:+.2f} was not flown", xi_flown[i]);
                break;
            }
            if (!node_failure[i].empty()) {
                missing = node_failure[i];
                break;
            }
            PlaneGaussian c;
            if (!is_covariance_node(i)) {
                // A plain node: its position at h from its ascent, its covariance interpolated below.
                const std::optional<std::pair<double, double>> pos = ascent_position_at(node_points[i], h);
                if (!pos) {
                    missing = fmt::format("the ascent of the node xi = {:+.2f} does not reach {:.0f} m{}", xi_flown[i],
                                          h, node_stop[i].empty() ? "" : ": " + node_stop[i]);
                    break;
                }
                c.mean_m = {std::remainder(pos->second - lon0, 360.0) * m_lon, (pos->first - lat0) * m_lat};
                flown.push_back(c);
                continue;
            }
            std::optional<RowAt> at = row_at(node_rows[i], h);
            if (!at && h > node_rows[i].back().altitude_m) {
                // The node's linearised ascent ends below h (it decelerates into float there: its ascent rate
                // falls below LinCovOptions::min_ascent_rate_m_s): its position at h from its own ascent, its
                // covariance held at the top of its linearised part.
                if (const std::optional<RowAt> top = row_at(node_rows[i], node_rows[i].back().altitude_m))
                    if (const std::optional<std::pair<double, double>> pos = ascent_position_at(node_points[i], h)) {
                        at = RowAt{pos->first, pos->second, top->cov_m2};
                        held_m = std::max(held_m, h - node_rows[i].back().altitude_m);
                    }
            }
            if (!at) {
                missing = fmt::format(
                    "the node xi = {:+.2f} is linearised from {:.0f} to {:.0f} m and its ascent does "
                    "not reach {:.0f} m{}",
                    xi_flown[i], node_rows[i].front().altitude_m, node_rows[i].back().altitude_m, h,
                    node_stop[i].empty() ? "" : ": " + node_stop[i]);
                break;
            }
            c.mean_m = {std::remainder(at->lon_deg - lon0, 360.0) * m_lon, (at->lat_deg - lat0) * m_lat};
            c.cov_m2 = at->cov_m2;
            flown.push_back(c);
        }
        if (!missing.empty()) {
            r.mixture_note += fmt::format("; none at {:.0f} m: {}", h, missing);
            continue;
        }
        std::vector<PlaneGaussian> mixture;
        if (one) {
            flown.front().weight = 1.0;
            mixture = flown;
        } else {
            std::vector<bool> has_covariance(flown.size());
            for (std::size_t i = 0; i < flown.size(); ++i) has_covariance[i] = is_covariance_node(i);
            mixture =
                gas_mass_fine_mixture(xi_flown, flown, has_covariance, -gas_mass_xi_max, gas_mass_xi_max, missing);
        }
        if (!missing.empty()) {
            r.mixture_note += fmt::format("; none at {:.0f} m: {}", h, missing);
            continue;
        }
        Eigen::Matrix2d lin;
        lin << e.row.terms.var_east_m2(), e.row.terms.cov_east_north_m2(), e.row.terms.cov_east_north_m2(),
            e.row.terms.var_north_m2();
        MixtureEllipse m = gas_mass_mixture_ellipse(mixture, static_cast<int>(xi_flown.size()),
                                                    static_cast<int>((xi_flown.size() - 1) / stride + 1), lat0, lon0, h,
                                                    lin, r.k, lincov_p, tail);
        m.covariance_held_m = held_m;
        if (held_m > 0.0)
            r.mixture_note += fmt::format(
                "; at {:.0f} m some nodes decelerate into float below it (their linearised ascent ends where the "
                "ascent "
                "rate falls below the floor): their position is their own ascent's, their atmospheric covariance held "
                "over up to {:.0f} m",
                h, held_m);
        e.mixture = m;
    }
}

}  // namespace bdisp::model
