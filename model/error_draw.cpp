#include "model/error_draw.hpp"

#include "core/error.hpp"
#include "core/exponential_process.hpp"
#include "core/random.hpp"
#include "core/sorted_search.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::model {

ErrorDraw::Values ErrorDraw::at(double x) const noexcept {
    if (coordinate.empty()) return {0, 0, 0, 0};
    if (!(x > coordinate.front())) return {du_m_s.front(), dv_m_s.front(), dt_k.front(), dp_pa.front()};  // NaN too
    if (x >= coordinate.back()) return {du_m_s.back(), dv_m_s.back(), dt_k.back(), dp_pa.back()};
    // The sample i with coordinate[i] <= x < coordinate[i + 1] (what std::upper_bound finds, minus one):
    // guessed from where x lies in the span, exact for evenly spaced samples (the altitude draws), then
    // corrected by a walk; a few steps for the near-even times of the time axis.
    const std::size_t i =
        upper_bound_from(coordinate, x, even_guess(coordinate.front(), coordinate.back(), coordinate.size(), x)) - 1;
    const double f = (x - coordinate[i]) / (coordinate[i + 1] - coordinate[i]);
    auto lerp = [&](const std::vector<double>& v) { return v[i] + f * (v[i + 1] - v[i]); };
    return {lerp(du_m_s), lerp(dv_m_s), lerp(dt_k), lerp(dp_pa)};
}

namespace {

// Independent streams per (seed, run, variable): 0 u, 1 v, 2 T, 3 p, 4 gas mass, 5 the float's wind error.
Rng stream(std::uint64_t seed, std::int64_t run, int variable) {
    return Rng(derive_seed(seed, {0x6d63 /* "mc" */, run, variable}));
}

double draw_gas_mass(const PropagationModels& m, std::uint64_t seed, std::int64_t run) {
    Rng r = stream(seed, run, 4);
    return m.sigma_gas_mass_kg * r.normal();
}

}  // namespace

ErrorDraw draw_errors_along_altitude(const PropagationModels& m, double bottom_m, double top_m, double step_m,
                                     std::uint64_t seed, std::int64_t run) {
    if (!(top_m > bottom_m) || !(step_m > 0.0))
        throw DataError(fmt::format("error draw needs top > bottom and a positive step, got {}..{} m by {} m", bottom_m,
                                    top_m, step_m));
    ErrorDraw d;
    d.axis = ErrorAxis::altitude;
    const std::size_t n = static_cast<std::size_t>(std::ceil((top_m - bottom_m) / step_m)) + 1;
    for (std::size_t i = 0; i < n; ++i) d.coordinate.push_back(bottom_m + step_m * static_cast<double>(i));
    const ExponentialModel* models[4] = {&m.u, &m.v, &m.t, &m.p};
    std::vector<double>* out[4] = {&d.du_m_s, &d.dv_m_s, &d.dt_k, &d.dp_pa};
    for (int k = 0; k < 4; ++k) {
        Rng r = stream(seed, run, k);
        *out[k] = sample_exponential_process(d.coordinate, models[k]->r0, models[k]->z_m, r);
    }
    // v = rho (sigma_v/sigma_u) u + sqrt(1 - rho^2) v_independent: lag-0 correlation rho (exact
    // when Z_u = Z_v; see docs/dispersion.md); p from T the same way.
    auto correlate = [n](double rho, double r0_a, double r0_b, const std::vector<double>& a, std::vector<double>& b) {
        if (rho == 0.0) return;
        const double ratio = std::sqrt(r0_b / std::max(r0_a, 1e-300));
        for (std::size_t i = 0; i < n; ++i) b[i] = rho * ratio * a[i] + std::sqrt(1.0 - rho * rho) * b[i];
    };
    correlate(m.uv_correlation, m.u.r0, m.v.r0, d.du_m_s, d.dv_m_s);
    correlate(m.tp_correlation, m.t.r0, m.p.r0, d.dt_k, d.dp_pa);
    d.dm_kg = draw_gas_mass(m, seed, run);
    return d;
}

ErrorDraw draw_errors_along_time(const PropagationModels& m, std::span<const double> time_s,
                                 std::span<const double> v_up_m_s, std::uint64_t seed, std::int64_t run) {
    if (time_s.size() != v_up_m_s.size() || time_s.size() < 2)
        throw DataError("error draw along time needs at least two nominal times with their ascent rates");
    ErrorDraw d;
    d.axis = ErrorAxis::time;
    d.coordinate.assign(time_s.begin(), time_s.end());
    const ExponentialModel* models[4] = {&m.u, &m.v, &m.t, &m.p};
    std::vector<double>* out[4] = {&d.du_m_s, &d.dv_m_s, &d.dt_k, &d.dp_pa};
    for (int k = 0; k < 4; ++k) {
        Rng r = stream(seed, run, k);
        // The filter's output x obeys dx/dt = -x/tau + w with E{w w} = (2 R0/tau) delta: an OU process
        // of variance R0; over a step dt with tau held at the step's mean, exactly
        // x' = e^{-dt/tau} x + sqrt(R0 (1 - e^{-2 dt/tau})) N(0,1).
        const double r0 = models[k]->r0, zl = models[k]->z_m;
        std::vector<double>& x = *out[k];
        x.resize(time_s.size());
        x[0] = std::sqrt(r0) * r.normal();
        for (std::size_t i = 1; i < time_s.size(); ++i) {
            const double dt = time_s[i] - time_s[i - 1];
            if (!(dt > 0.0)) throw DataError("error draw along time needs increasing times");
            const double vz = 0.5 * (std::abs(v_up_m_s[i]) + std::abs(v_up_m_s[i - 1]));
            const double phi = std::exp(-dt * std::max(vz, 1e-6) / zl);
            x[i] = phi * x[i - 1] + std::sqrt(r0 * (1.0 - phi * phi)) * r.normal();
        }
    }
    d.dm_kg = draw_gas_mass(m, seed, run);
    return d;
}

FloatWindErrorSteps::FloatWindErrorSteps(const FloatErrorModel& m, double step_s) : m_step_s(step_s) {
    if (!(m.tau_u_s > 0.0) || !(m.tau_v_s > 0.0) || !(m.r0_u_m2_s2 >= 0.0) || !(m.r0_v_m2_s2 >= 0.0) ||
        !(std::abs(m.corr_uv) <= 1.0))
        throw DataError("the float wind error needs positive e-folding times, variances >= 0 and |rho| <= 1");
    if (!(step_s > 0.0)) throw DataError(fmt::format("the float wind error needs a positive step, not {} s", step_s));
    m_phi_u = std::exp(-step_s / m.tau_u_s);
    m_phi_v = std::exp(-step_s / m.tau_v_s);
    const double cov_uv = m.corr_uv * std::sqrt(m.r0_u_m2_s2 * m.r0_v_m2_s2);
    Eigen::Matrix2d w;
    w << m.r0_u_m2_s2 * (1.0 - m_phi_u * m_phi_u), cov_uv * (1.0 - m_phi_u * m_phi_v),
        cov_uv * (1.0 - m_phi_u * m_phi_v), m.r0_v_m2_s2 * (1.0 - m_phi_v * m_phi_v);
    // LDLT keeps a semi-definite w (ρ = ±1, a zero variance, τ = infinity) usable.
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(w);
    m_noise_root = ldlt.transpositionsP().transpose() * Eigen::Matrix2d(ldlt.matrixL()) *
                   ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

void FloatWindErrorSteps::fill(std::vector<double>& du, std::vector<double>& dv, Rng& rng) const {
    for (std::size_t k = 1; k < du.size() && k < dv.size(); ++k) {
        const double a = rng.normal();  // in this order: a function's arguments are evaluated in any order
        const double b = rng.normal();
        const Eigen::Vector2d e = m_noise_root * Eigen::Vector2d(a, b);
        du[k] = m_phi_u * du[k - 1] + e(0);
        dv[k] = m_phi_v * dv[k - 1] + e(1);
    }
}

FloatWindErrorDraw draw_float_wind_error(const FloatWindErrorSteps& steps, double du0_m_s, double dv0_m_s,
                                         std::size_t n, std::uint64_t seed, std::int64_t run) {
    FloatWindErrorDraw d;
    d.step_s = steps.step_s();
    d.du_m_s.assign(std::max<std::size_t>(n, 1), du0_m_s);
    d.dv_m_s.assign(std::max<std::size_t>(n, 1), dv0_m_s);
    Rng r = stream(seed, run, 5);
    steps.fill(d.du_m_s, d.dv_m_s, r);
    return d;
}

}  // namespace bdisp::model
