#pragma once
// A Monte Carlo of the float phase that shares none of float_step's algebra: the wind error at the
// float altitude drawn as the exact discrete AR(1) sequence of the Gauss–Markov process in time, and
// the balloon flown through the forecast wind plus that error (docs/planning.md, "Float phase").

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/error_draw.hpp"
#include "model/float_phase.hpp"

#include <Eigen/Dense>

#include <cstdint>
#include <vector>

namespace bdisp::model {

/// The forecast atmosphere plus a float wind error given on a uniform time grid from t0_s (Unix seconds),
/// linear in time between its points and constant beyond its ends; the rest of the air as the forecast's
/// (at a fixed altitude only the wind moves the balloon).
class FloatWindErrorField final : public AtmosphereField {
public:
    FloatWindErrorField(const AtmosphereField& base, double t0_s, const FloatWindErrorDraw& error)
        : m_base(base), m_t0_s(t0_s), m_error(error) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override;

private:
    const AtmosphereField& m_base;
    double m_t0_s;
    const FloatWindErrorDraw& m_error;
};

/// The sample statistics of the position offset from the nominal drift at one time.
struct FloatMonteCarloRow {
    double time_s = 0.0;                               ///< since launch
    Eigen::Vector2d mean_m = Eigen::Vector2d::Zero();  ///< east, north
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();  ///< about the sample mean (n - 1)
};

/// `runs` dispersed float drifts from `start` (the nominal float entry, time since launch) for
/// `duration_s`, seeded by `seed` (the same seed, the same numbers). Each run draws the state
/// (E, N, δu, δv) at float entry from N(0, p0) (Cholesky of p0: m, m, m/s, m/s), then on the grid
/// t_k = start.time_s + k dt (dt = step_s) the wind error follows the exact AR(1) steps of
/// FloatWindErrorSteps (the stationary cross-covariance is kept). The run is flown by drift_at_float (RK4, steps of
/// step_s) in `atmosphere` plus the error, linear in time between grid points, from the start moved
/// by (E, N). Rows every `output_dt_s`: the offset from the nominal drift (the same flight without
/// error) in the tangent plane at the nominal point. p0 positive semi-definite, runs >= 2 (else
/// DataError).
std::vector<FloatMonteCarloRow> float_monte_carlo(const AtmosphereField& atmosphere, double launch_time_s,
                                                  const TrajectoryPoint& start, const FloatState& p0,
                                                  const FloatErrorModel& model, double duration_s, double output_dt_s,
                                                  int runs, std::uint64_t seed, double step_s = 60.0);

}  // namespace bdisp::model
