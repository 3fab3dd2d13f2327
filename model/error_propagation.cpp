#include "model/error_propagation.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>
#include <limits>

namespace bdisp::model {

namespace {

// Trapezoid weights of the full interval [z_0, z_last]: W_0 = Δ_0/2, W_i = (Δ_{i-1} + Δ_i)/2.
// For the partial interval [z_0, z_n] the weights are W_i for i < n and Δ_{n-1}/2 for i = n.
double interior_weight(std::span<const double> z, std::size_t i) {
    const double left = i > 0 ? z[i] - z[i - 1] : 0.0;
    const double right = i + 1 < z.size() ? z[i + 1] - z[i] : 0.0;
    return 0.5 * (left + right);
}

void check_sizes(std::span<const double> z, std::span<const double> g1, std::span<const double> g2) {
    if (g1.size() != z.size() || g2.size() != z.size())
        throw DataError(fmt::format("double integral: {} altitudes but {} and {} integrand values", z.size(), g1.size(),
                                    g2.size()));
    for (std::size_t i = 1; i < z.size(); ++i)
        if (!(z[i] > z[i - 1]))
            throw DataError(fmt::format("double integral: altitude {} m does not increase after {} m", z[i], z[i - 1]));
}

}  // namespace

std::vector<double> cumulative_double_integral(std::span<const double> z, std::span<const double> g1,
                                               std::span<const double> g2,
                                               const std::function<double(double, double)>& kernel) {
    check_sizes(z, g1, g2);
    const std::size_t n_samples = z.size();
    std::vector<double> q(n_samples, 0.0);
    // P = Σ_{i,j<n} W_i W_j c_ij with c_ij = g1_i g2_j R(z_i, z_j); then
    // Q(n) = P + h_n (Σ_{j<n} W_j (c_nj + c_jn)) + h_n² c_nn, with h_n = Δ_{n-1}/2.
    double p = 0.0;
    for (std::size_t n = 0; n < n_samples; ++n) {
        double row = 0.0;  // Σ_{j<n} W_j (c_nj + c_jn)
        for (std::size_t j = 0; j < n; ++j) {
            // A covariance kernel is symmetric: R(z_n, z_j) = E{x(z_n) x(z_j)} = R(z_j, z_n).
            const double r = kernel(z[n], z[j]);
            row += interior_weight(z, j) * r * (g1[n] * g2[j] + g1[j] * g2[n]);
        }
        const double c_nn = g1[n] * g2[n] * kernel(z[n], z[n]);
        const double h = n > 0 ? 0.5 * (z[n] - z[n - 1]) : 0.0;
        q[n] = p + h * row + h * h * c_nn;
        const double w = interior_weight(z, n);
        p += w * row + w * w * c_nn;
    }
    return q;
}

std::vector<double> cumulative_double_integral_exponential(std::span<const double> z, std::span<const double> g1,
                                                           std::span<const double> g2, double r0, double length_m) {
    check_sizes(z, g1, g2);
    if (!(length_m > 0.0)) throw DataError(fmt::format("exponential kernel needs Z > 0, got {} m", length_m));
    const std::size_t n_samples = z.size();
    std::vector<double> q(n_samples, 0.0);
    // F_n = Σ_{j<n} W_j g1_j exp(-(z_n - z_j)/Z), G_n likewise with g2; then
    // Σ_{j<n} W_j c_nj = r0 g1_n G_n and Σ_{j<n} W_j c_jn = r0 g2_n F_n.
    double f = 0.0, g = 0.0, p = 0.0;
    for (std::size_t n = 0; n < n_samples; ++n) {
        if (n > 0) {
            const double decay = std::isinf(length_m) ? 1.0 : std::exp(-(z[n] - z[n - 1]) / length_m);
            const double w_prev = interior_weight(z, n - 1);
            f = decay * (f + w_prev * g1[n - 1]);
            g = decay * (g + w_prev * g2[n - 1]);
        }
        const double row = r0 * (g1[n] * g + g2[n] * f);
        const double c_nn = r0 * g1[n] * g2[n];
        const double h = n > 0 ? 0.5 * (z[n] - z[n - 1]) : 0.0;
        q[n] = p + h * row + h * h * c_nn;
        const double w = interior_weight(z, n);
        p += w * row + w * w * c_nn;
    }
    return q;
}

namespace {

void check_ascent(const AscentSamples& a) {
    const std::size_t n = a.altitude_m.size();
    for (const auto* v : {&a.v_east_m_s, &a.v_north_m_s, &a.v_up_m_s, &a.dvz_dp, &a.dvz_dt, &a.dvz_dm})
        if (v->size() != n) throw DataError("ascent samples: every column must have one value per altitude");
    for (std::size_t i = 0; i < n; ++i) {
        if (!(a.v_up_m_s[i] > 0.0))
            throw DataError(
                fmt::format("the ascent rate is {} m/s at {:.0f} m: Eq. (10) needs Vz > 0 (stop the "
                            "trajectory at float)",
                            a.v_up_m_s[i], a.altitude_m[i]));
        if (i > 0 && !(a.altitude_m[i] > a.altitude_m[i - 1]))
            throw DataError(fmt::format("the altitude does not increase at {:.1f} m (after {:.1f} m)", a.altitude_m[i],
                                        a.altitude_m[i - 1]));
    }
}

// The integrands of Eq. (9) at sample i: 1/Vz for the wind, -(V_E/Vz²) ∂Vz/∂x on the east axis
// and -(V_N/Vz²) ∂Vz/∂x on the north axis, x = p, T, M.
struct Integrands {
    double wind, e_p, e_t, e_m, n_p, n_t, n_m;
};

Integrands integrands(const AscentSamples& a, std::size_t i) {
    const double vz = a.v_up_m_s[i];
    const double be = -a.v_east_m_s[i] / (vz * vz), bn = -a.v_north_m_s[i] / (vz * vz);
    return {1.0 / vz,         be * a.dvz_dp[i], be * a.dvz_dt[i], be * a.dvz_dm[i],
            bn * a.dvz_dp[i], bn * a.dvz_dt[i], bn * a.dvz_dm[i]};
}

// One term of cumulative_double_integral_exponential carried along the samples: the same
// recursion, with the decay exp(-Δz/Z) supplied by the caller (shared by the terms of one model).
struct ExpRecursion {
    double r0 = 0.0;
    double f = 0.0, g = 0.0, p = 0.0;
    // Advances to sample n (decay and w_prev from sample n-1, a1/a2 = g1, g2 at n-1) and returns Q(n).
    double step(bool first, double decay, double w_prev, double a1, double a2, double b1, double b2, double h,
                double w) {
        if (!first) {
            f = decay * (f + w_prev * a1);
            g = decay * (g + w_prev * a2);
        }
        const double row = r0 * (b1 * g + b2 * f);
        const double c_nn = r0 * b1 * b2;
        const double q = p + h * row + h * h * c_nn;
        p += w * row + w * w * c_nn;
        return q;
    }
};

}  // namespace

void propagate_errors(const AscentSamples& a, const PropagationModels& m, Quadrature quadrature,
                      std::vector<PositionErrorTerms>& out) {
    check_ascent(a);
    const std::size_t n = a.altitude_m.size();
    const bool general = quadrature == Quadrature::general || m.kernel_u || m.kernel_v || m.kernel_t || m.kernel_p;
    if (general) {
        out = propagate_errors(a, m, quadrature);
        return;
    }
    for (const auto* e : {&m.u, &m.v, &m.t, &m.p})
        if (!(e->z_m > 0.0)) throw DataError(fmt::format("exponential kernel needs Z > 0, got {} m", e->z_m));
    // All 13 terms in one pass over the samples, with one exp per model and step (5, not 13) and no
    // buffer but `out`: the recursion of cumulative_double_integral_exponential, term by term.
    const double gas_r0 = m.sigma_gas_mass_kg * m.sigma_gas_mass_kg;
    const ExponentialModel uv{m.uv_correlation * std::sqrt(m.u.r0 * m.v.r0), 0.5 * (m.u.z_m + m.v.z_m)};
    ExpRecursion ew{m.u.r0}, nw{m.v.r0}, cw{uv.r0}, ep{m.p.r0}, np{m.p.r0}, cp{m.p.r0}, et{m.t.r0}, nt{m.t.r0},
        ct{m.t.r0}, em{gas_r0}, nm{gas_r0}, cm{gas_r0};
    const bool with_uv = m.uv_correlation != 0.0;
    out.resize(n);
    const auto& z = a.altitude_m;
    Integrands prev{};
    double w_prev = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const bool first = i == 0;
        const double dz = first ? 0.0 : z[i] - z[i - 1];
        const double d_u = first ? 1.0 : std::exp(-dz / m.u.z_m);
        const double d_v = first ? 1.0 : std::exp(-dz / m.v.z_m);
        const double d_p = first ? 1.0 : std::exp(-dz / m.p.z_m);
        const double d_t = first ? 1.0 : std::exp(-dz / m.t.z_m);
        const double d_uv = first || !with_uv ? 1.0 : std::exp(-dz / uv.z_m);
        const Integrands c = integrands(a, i);
        const double h = 0.5 * dz;
        const double w = interior_weight(z, i);
        PositionErrorTerms& t = out[i];
        t.east_wind = ew.step(first, d_u, w_prev, prev.wind, prev.wind, c.wind, c.wind, h, w);
        t.north_wind = nw.step(first, d_v, w_prev, prev.wind, prev.wind, c.wind, c.wind, h, w);
        t.cross_wind = with_uv ? cw.step(first, d_uv, w_prev, prev.wind, prev.wind, c.wind, c.wind, h, w) : 0.0;
        t.east_p = ep.step(first, d_p, w_prev, prev.e_p, prev.e_p, c.e_p, c.e_p, h, w);
        t.north_p = np.step(first, d_p, w_prev, prev.n_p, prev.n_p, c.n_p, c.n_p, h, w);
        t.cross_p = cp.step(first, d_p, w_prev, prev.e_p, prev.n_p, c.e_p, c.n_p, h, w);
        t.east_t = et.step(first, d_t, w_prev, prev.e_t, prev.e_t, c.e_t, c.e_t, h, w);
        t.north_t = nt.step(first, d_t, w_prev, prev.n_t, prev.n_t, c.n_t, c.n_t, h, w);
        t.cross_t = ct.step(first, d_t, w_prev, prev.e_t, prev.n_t, c.e_t, c.n_t, h, w);
        // The gas-mass error is one constant per flight: Z = infinity, decay 1.
        t.east_m = em.step(first, 1.0, w_prev, prev.e_m, prev.e_m, c.e_m, c.e_m, h, w);
        t.north_m = nm.step(first, 1.0, w_prev, prev.n_m, prev.n_m, c.n_m, c.n_m, h, w);
        t.cross_m = cm.step(first, 1.0, w_prev, prev.e_m, prev.n_m, c.e_m, c.n_m, h, w);
        prev = c;
        w_prev = w;
    }
}

std::vector<PositionErrorTerms> propagate_errors(const AscentSamples& a, const PropagationModels& m,
                                                 Quadrature quadrature) {
    if (quadrature == Quadrature::recursive && !m.kernel_u && !m.kernel_v && !m.kernel_t && !m.kernel_p) {
        std::vector<PositionErrorTerms> out;
        propagate_errors(a, m, quadrature, out);
        return out;
    }
    check_ascent(a);
    const std::size_t n = a.altitude_m.size();
    // Integrand weights of Eq. (9).
    std::vector<double> g_wind(n), e_p(n), e_t(n), e_m(n), n_p(n), n_t(n), n_m(n);
    for (std::size_t i = 0; i < n; ++i) {
        const Integrands c = integrands(a, i);
        g_wind[i] = c.wind;
        e_p[i] = c.e_p;
        e_t[i] = c.e_t;
        e_m[i] = c.e_m;
        n_p[i] = c.n_p;
        n_t[i] = c.n_t;
        n_m[i] = c.n_m;
    }
    const auto& z = a.altitude_m;
    auto term = [&](const std::vector<double>& g1, const std::vector<double>& g2, const ExponentialModel& e,
                    const std::function<double(double, double)>& general) {
        if (general) return cumulative_double_integral(z, g1, g2, general);
        if (quadrature == Quadrature::recursive) return cumulative_double_integral_exponential(z, g1, g2, e.r0, e.z_m);
        return cumulative_double_integral(
            z, g1, g2, [&](double z1, double z2) { return e.r0 * std::exp(-std::abs(z1 - z2) / e.z_m); });
    };
    const double inf = std::numeric_limits<double>::infinity();
    const ExponentialModel gas{m.sigma_gas_mass_kg * m.sigma_gas_mass_kg, inf};
    const std::function<double(double, double)> none;
    const auto ew = term(g_wind, g_wind, m.u, m.kernel_u);
    const auto nw = term(g_wind, g_wind, m.v, m.kernel_v);
    const auto ep = term(e_p, e_p, m.p, m.kernel_p), np = term(n_p, n_p, m.p, m.kernel_p),
               cp = term(e_p, n_p, m.p, m.kernel_p);
    const auto et = term(e_t, e_t, m.t, m.kernel_t), nt = term(n_t, n_t, m.t, m.kernel_t),
               ct = term(e_t, n_t, m.t, m.kernel_t);
    const auto em = term(e_m, e_m, gas, none), nm = term(n_m, n_m, gas, none), cm = term(e_m, n_m, gas, none);
    std::vector<double> cw(n, 0.0);
    if (m.uv_correlation != 0.0) {
        const ExponentialModel uv{m.uv_correlation * std::sqrt(m.u.r0 * m.v.r0), 0.5 * (m.u.z_m + m.v.z_m)};
        cw = term(g_wind, g_wind, uv, none);
    }
    std::vector<PositionErrorTerms> out(n);
    for (std::size_t i = 0; i < n; ++i)
        out[i] = {ew[i], ep[i], et[i], em[i], nw[i], np[i], nt[i], nm[i], cw[i], cp[i], ct[i], cm[i]};
    return out;
}

}  // namespace bdisp::model
