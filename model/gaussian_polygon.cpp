#include "model/gaussian_polygon.hpp"

#include "core/error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace bdisp::model {
namespace {

struct Quadrature {
    double value = 0.0;
    double error = 0.0;
};

// Gauss–Kronrod 7/15 nodes and weights on [-1, 1] (the classical QUADPACK table).
constexpr std::array<double, 8> kronrod_x = {0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                                             0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                                             0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                                             0.207784955007898467600689403773245, 0.000000000000000000000000000000000};
constexpr std::array<double, 8> kronrod_w = {0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                                             0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                                             0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                                             0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
constexpr std::array<double, 4> gauss_w = {0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                                           0.381830050505118944950369775488975, 0.417959183673469387755102040816327};

template <class F>
Quadrature gauss_kronrod_15(const F& f, double a, double b) {
    const double c = 0.5 * (a + b), h = 0.5 * (b - a);
    const double fc = f(c);
    double k = kronrod_w[7] * fc, g = gauss_w[3] * fc;
    for (int i = 0; i < 7; ++i) {
        const double s = f(c - h * kronrod_x[i]) + f(c + h * kronrod_x[i]);
        k += kronrod_w[i] * s;
        if (i % 2 == 1) g += gauss_w[i / 2] * s;  // the Gauss nodes are the odd Kronrod ones
    }
    return {k * h, std::abs((k - g) * h)};
}

/// ∫_a^b f by adaptive bisection of Gauss–Kronrod 15 until each piece's error estimate is below
/// its share of `tolerance`.
template <class F>
Quadrature adaptive_integral(const F& f, double a, double b, double tolerance) {
    struct Piece {
        double a, b;
        int depth;
    };
    Quadrature total;
    std::vector<Piece> stack{{a, b, 0}};
    const double length = std::abs(b - a);
    while (!stack.empty()) {
        const Piece p = stack.back();
        stack.pop_back();
        const Quadrature q = gauss_kronrod_15(f, p.a, p.b);
        const double share = tolerance * std::abs(p.b - p.a) / std::max(length, 1e-300);
        if (q.error <= share || p.depth >= 40) {
            total.value += q.value;
            total.error += q.error;
            continue;
        }
        const double m = 0.5 * (p.a + p.b);
        stack.push_back({p.a, m, p.depth + 1});
        stack.push_back({m, p.b, p.depth + 1});
    }
    return total;
}

double cross(std::pair<double, double> a, std::pair<double, double> b) {
    return a.first * b.second - a.second * b.first;
}
double dot(std::pair<double, double> a, std::pair<double, double> b) { return a.first * b.first + a.second * b.second; }

}  // namespace

ProbabilityEstimate standard_normal_probability_in_ring(const PlanarRing& ring, double tolerance) {
    // The triangle (0, a, b) in polar coordinates about the origin holds
    //   (1/2π) ∫ (1 − exp(−r(θ)²/2)) dθ
    // of the standard normal, r(θ) the distance to the edge's line along θ. With the foot of the
    // perpendicular at distance d and α the angle from it, r = d / cos α:
    //   W(a, b) = [(α_b − α_a) − ∫_{α_a}^{α_b} exp(−d² / (2 cos² α)) dα] / (2π),
    // signed by the turning direction. Summed over the edges of a ring, the signed triangles
    // leave the ring's interior (any simple ring, the origin inside or out).
    ProbabilityEstimate sum;
    const std::size_t n = ring.size();
    if (n < 3) return sum;
    for (std::size_t i = 0; i < n; ++i) {
        const auto a = ring[i], b = ring[(i + 1) % n];
        const double axb = cross(a, b);
        const std::pair<double, double> e{b.first - a.first, b.second - a.second};
        const double len2 = dot(e, e);
        if (len2 == 0.0 || axb == 0.0) continue;  // a repeated vertex, or an edge on a ray from 0: no area
        const double d = std::abs(axb) / std::sqrt(len2);
        const double t = -dot(a, e) / len2;
        const std::pair<double, double> nhat{(a.first + t * e.first) / d, (a.second + t * e.second) / d};
        const double alpha_a = std::atan2(cross(nhat, a), d);
        const double alpha_b = std::atan2(cross(nhat, b), d);
        const double half_d2 = 0.5 * d * d;
        const auto f = [half_d2](double alpha) {
            const double c = std::cos(alpha);
            return c == 0.0 ? 0.0 : std::exp(-half_d2 / (c * c));
        };
        Quadrature q;
        if (half_d2 < 745.0)  // beyond, exp underflows to 0 everywhere on the edge
            q = adaptive_integral(f, alpha_a, alpha_b, tolerance);
        sum.probability += ((alpha_b - alpha_a) - q.value) / (2.0 * std::numbers::pi);
        sum.error_bound += q.error / (2.0 * std::numbers::pi);
    }
    sum.probability = std::abs(sum.probability);
    sum.error_bound += 1e-15 * static_cast<double>(n);
    return sum;
}

ProbabilityEstimate gaussian_probability_in_polygons(const std::vector<PlanarPolygon>& polygons,
                                                     const PlanarGaussian& g, double tolerance) {
    if (!(g.var_east_m2 >= 0.0) || !(g.var_north_m2 >= 0.0) || !std::isfinite(g.cov_east_north_m2))
        throw DataError("the position covariance is not a covariance (negative or non-finite variance)");
    // Whiten: C = L Lᵀ (Cholesky), y = L⁻¹ (x − μ) is standard normal and a polygon maps to a
    // polygon (L is linear, det L > 0).
    const double scale = std::max(g.var_east_m2, g.var_north_m2);
    if (!(scale > 0.0)) throw DataError("the position covariance is zero: no probability to integrate");
    const double reg = 1e-12 * scale;
    const double var_e = g.var_east_m2 + reg, var_n = g.var_north_m2 + reg;
    const double l11 = std::sqrt(var_e);
    const double l21 = g.cov_east_north_m2 / l11;
    const double l22 = std::sqrt(std::max(var_n - l21 * l21, reg));
    const auto whiten = [&](const PlanarRing& ring) {
        PlanarRing out;
        out.reserve(ring.size());
        for (const auto& [e, nn] : ring) {
            const double y1 = (e - g.mean_east_m) / l11;
            out.emplace_back(y1, ((nn - g.mean_north_m) - l21 * y1) / l22);
        }
        return out;
    };
    ProbabilityEstimate total;
    for (const PlanarPolygon& poly : polygons) {
        const ProbabilityEstimate outer = standard_normal_probability_in_ring(whiten(poly.outer), tolerance);
        total.probability += outer.probability;
        total.error_bound += outer.error_bound;
        for (const PlanarRing& hole : poly.holes) {
            const ProbabilityEstimate h = standard_normal_probability_in_ring(whiten(hole), tolerance);
            total.probability -= h.probability;
            total.error_bound += h.error_bound;
        }
    }
    total.probability = std::clamp(total.probability, 0.0, 1.0);
    return total;
}

namespace {

bool inside_ring(const PlanarRing& ring, double x, double y) {
    bool in = false;
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
        const auto [xi, yi] = ring[i];
        const auto [xj, yj] = ring[j];
        if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) in = !in;
    }
    return in;
}

}  // namespace

bool inside_polygons(const std::vector<PlanarPolygon>& polygons, double east_m, double north_m) {
    for (const PlanarPolygon& p : polygons) {
        if (!inside_ring(p.outer, east_m, north_m)) continue;
        const bool in_hole = std::any_of(p.holes.begin(), p.holes.end(),
                                         [&](const PlanarRing& h) { return inside_ring(h, east_m, north_m); });
        if (!in_hole) return true;
    }
    return false;
}

}  // namespace bdisp::model
