#pragma once
// A Monte Carlo of the float phase that shares none of float_step's algebra: the wind error at the
// float altitude drawn as the exact discrete AR(1) sequence of the Gauss–Markov process in time, and
// the balloon flown through the forecast wind plus that error (docs/planning.md, "Float phase").

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/float_phase.hpp"

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

namespace bdisp::model {

/// The sample statistics of the position offset from the nominal drift at one time.
struct FloatMonteCarloRow {
    double time_s = 0.0;                               ///< since launch
    Eigen::Vector2d mean_m = Eigen::Vector2d::Zero();  ///< east, north
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();  ///< about the sample mean (n - 1)
};

/// `runs` dispersed float drifts from `start` (the nominal float entry, time since launch) for
/// `duration_s`, seeded by `seed` (the same seed, the same numbers). Each run draws the state
/// (E, N, δu, δv) at float entry from N(0, p0) (Cholesky of p0: m, m, m/s, m/s), then on the grid
/// t_k = start.time_s + k dt (dt = step_s) the wind error follows
///   δ_{k+1} = φ δ_k + w_k,  φ = e^(−dt/τ) per axis,
/// with w_k Gaussian of Var w_u = R0_u (1 − φ_u²), Var w_v = R0_v (1 − φ_v²) and
/// cov(w_u, w_v) = ρ √(R0_u R0_v) (1 − φ_u φ_v): exact in distribution at the grid times for any dt
/// (the stationary cross-covariance is kept). The run is flown by drift_at_float (RK4, steps of
/// step_s) in `atmosphere` plus the error, linear in time between grid points, from the start moved
/// by (E, N). Rows every `output_dt_s`: the offset from the nominal drift (the same flight without
/// error) in the tangent plane at the nominal point. p0 positive semi-definite, runs >= 2 (else
/// DataError).
std::vector<FloatMonteCarloRow> float_monte_carlo(const AtmosphereField& atmosphere, double launch_time_s,
                                                  const TrajectoryPoint& start, const FloatState& p0,
                                                  const FloatErrorModel& model, double duration_s, double output_dt_s,
                                                  int runs, std::uint64_t seed, double step_s = 60.0);

}  // namespace bdisp::model
