#include "model/float_phase.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp::model {

FloatStep float_step(const FloatErrorModel& m, double dt_s) {
    if (!(m.tau_u_s > 0.0) || !(m.tau_v_s > 0.0))
        throw DataError(fmt::format("the float-phase e-folding times must be positive (tau_u {} s, tau_v {} s)",
                                    m.tau_u_s, m.tau_v_s));
    if (!(m.r0_u_m2_s2 >= 0.0) || !(m.r0_v_m2_s2 >= 0.0) || !(std::abs(m.corr_uv) <= 1.0))
        throw DataError("the float-phase wind-error variances must be >= 0 and the u-v correlation in [-1, 1]");
    // Exact for any dt: with φ_i = e^(−dt/τ_i), κ_ij = 1/τ_i + 1/τ_j and the noise density
    // q_ij, a noise impulse at time s before the step's end has moved the wind error by e^(−s/τ)
    // and the position by τ (1 − e^(−s/τ)); integrating the products over s in [0, dt]:
    //   Q_δiδj = q_ij (1 − e^(−κ dt)) / κ
    //   Q_xiδj = q_ij τ_i [τ_j (1 − φ_j) − (1 − e^(−κ dt)) / κ]
    //   Q_xixj = q_ij τ_i τ_j [dt − τ_i (1 − φ_i) − τ_j (1 − φ_j) + (1 − e^(−κ dt)) / κ]
    // (docs/planning.md; the test checks them against Van Loan's matrix exponential).
    const double tau[2] = {m.tau_u_s, m.tau_v_s};
    const double ru = m.r0_u_m2_s2, rv = m.r0_v_m2_s2;
    const double q[2][2] = {{2.0 * ru / tau[0], m.corr_uv * std::sqrt(ru * rv) * (1.0 / tau[0] + 1.0 / tau[1])},
                            {0.0, 2.0 * rv / tau[1]}};
    const auto qij = [&](int i, int j) { return i <= j ? q[i][j] : q[j][i]; };
    const auto one_minus_phi = [&](int i) { return -std::expm1(-dt_s / tau[i]); };
    FloatStep s;
    s.phi = FloatState::Identity();
    for (int i = 0; i < 2; ++i) {
        s.phi(i, 2 + i) = tau[i] * one_minus_phi(i);
        s.phi(2 + i, 2 + i) = 1.0 - one_minus_phi(i);
    }
    s.q = FloatState::Zero();
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            const double kappa = 1.0 / tau[i] + 1.0 / tau[j];
            const double g = -std::expm1(-kappa * dt_s) / kappa;
            const double qq = qij(i, j);
            s.q(2 + i, 2 + j) = qq * g;
            s.q(i, 2 + j) = qq * tau[i] * (tau[j] * one_minus_phi(j) - g);
            s.q(2 + j, i) = s.q(i, 2 + j);
            s.q(i, j) = qq * tau[i] * tau[j] * (dt_s - tau[i] * one_minus_phi(i) - tau[j] * one_minus_phi(j) + g);
        }
    return s;
}

FloatState propagate_float(const FloatState& p0, const FloatErrorModel& m, double t_s, double max_step_s) {
    if (!(t_s >= 0.0)) throw DataError(fmt::format("the float time must be >= 0 s, not {}", t_s));
    const int n = std::max(1, static_cast<int>(std::ceil(t_s / max_step_s)));
    const FloatStep s = float_step(m, t_s / n);
    FloatState p = p0;
    for (int i = 0; i < n; ++i) p = s.phi * p * s.phi.transpose() + s.q;
    return p;
}

double float_position_variance_m2(double r0_m2_s2, double tau_s, double t_s) {
    const double x = t_s / tau_s;
    // t/τ − 1 + e^(−t/τ) loses digits for small t/τ: use expm1, x + expm1(−x) = x²/2 − x³/6 + ...
    return 2.0 * r0_m2_s2 * tau_s * tau_s * (x + std::expm1(-x));
}

}  // namespace bdisp::model
