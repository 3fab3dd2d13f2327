#pragma once
// Dispersion during the float phase: at a fixed altitude the forecast wind error no longer
// decorrelates with altitude but in time, as a first-order Gauss–Markov process of e-folding time
// τ (the temporal statistic of `bdisp stats`). Derivation in docs/planning.md ("Float phase").

#include <Eigen/Dense>

namespace bdisp::model {

/// The wind-error model at the float altitude: variances R0 (m²/s²), e-folding times τ (s), and
/// the lag-0 correlation of the u and v errors.
struct FloatErrorModel {
    double r0_u_m2_s2 = 0.0, r0_v_m2_s2 = 0.0;
    double tau_u_s = 0.0, tau_v_s = 0.0;
    double corr_uv = 0.0;
};

/// The state (east, north, δu, δv) in m, m, m/s, m/s.
using FloatState = Eigen::Matrix4d;

/// The exact discrete step over dt_s of dx/dt = F x + w: x ← Φ x + w_d with
/// E[w_d w_dᵀ] = Q_d. The continuous model: dE/dt = δu, dN/dt = δv, dδ/dt = −δ/τ + w with the
/// white-noise density that keeps the stationary variances R0 and the u–v covariance
/// ρ √(R0_u R0_v): q_uu = 2 R0_u/τ_u, q_vv = 2 R0_v/τ_v, q_uv = ρ √(R0_u R0_v)(1/τ_u + 1/τ_v).
struct FloatStep {
    FloatState phi;
    FloatState q;
};
FloatStep float_step(const FloatErrorModel& m, double dt_s);

/// Propagates P (the covariance of (E, N, δu, δv)) over t_s in steps of at most max_step_s.
FloatState propagate_float(const FloatState& p0, const FloatErrorModel& m, double t_s, double max_step_s = 600.0);

/// Closed form for one axis, from a stationary start (position error 0, wind error of variance R0):
/// Var x(t) = 2 R0 τ² (t/τ − 1 + e^(−t/τ)), → R0 t² as τ → ∞ and 2 R0 τ t as τ → 0.
double float_position_variance_m2(double r0_m2_s2, double tau_s, double t_s);

}  // namespace bdisp::model
