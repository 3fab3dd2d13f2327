#pragma once
// The errors one Monte Carlo run adds to the forecast atmosphere and to the gas mass: u, v, T and
// p errors as exponential (Ornstein-Uhlenbeck) processes along altitude, drawn exactly, or along
// time with the paper's first-order filter (Sec. IV), and one gas-mass error.

#include "core/random.hpp"
#include "model/error_propagation.hpp"
#include "model/float_phase.hpp"

#include <Eigen/Dense>

#include <cstdint>
#include <span>
#include <vector>

namespace bdisp::model {

enum class ErrorAxis {
    altitude,  ///< exact AR(1) in altitude with R0 exp(-|dz|/Z) (the statistics' own definition)
    time,      ///< the paper's filter P(s) = tau/(s tau + 1) driven by white noise of variance
               ///< 2 R0/tau, tau = Z/|Vz| along the nominal ascent: R0 exp(-|dt|/tau) in time
};

/// Errors of one run, as functions of the coordinate (altitude in m or time since launch in s),
/// linear between the samples and constant beyond the ends.
struct ErrorDraw {
    ErrorAxis axis = ErrorAxis::altitude;
    std::vector<double> coordinate;
    std::vector<double> du_m_s, dv_m_s, dt_k, dp_pa;
    double dm_kg = 0.0;

    struct Values {
        double du_m_s, dv_m_s, dt_k, dp_pa;
    };
    /// The errors at coordinate x (altitude_m or time_s, by axis).
    Values at(double x) const noexcept;
};

/// Draws the errors of run `run` from a base seed: the same (seed, run) give the same draw,
/// whatever the thread that draws it. Altitude axis: samples every `step_m` from `bottom_m` to
/// `top_m`. Time axis: at the given nominal ascent's times, with tau_i = Z/|Vz_i|.
ErrorDraw draw_errors_along_altitude(const PropagationModels& models, double bottom_m, double top_m, double step_m,
                                     std::uint64_t seed, std::int64_t run);
ErrorDraw draw_errors_along_time(const PropagationModels& models, std::span<const double> time_s,
                                 std::span<const double> v_up_m_s, std::uint64_t seed, std::int64_t run);

/// The wind error at the float altitude as a Gauss-Markov process in time (the float model's
/// dδ/dt = −δ/τ + w, stationary variances R0 and u-v covariance ρ √(R0_u R0_v)), drawn exactly on a
/// uniform grid of step_s: δ_{k+1} = φ δ_k + w_k, φ = e^(−dt/τ) per axis, w_k Gaussian with
/// Var w_u = R0_u (1 − φ_u²), Var w_v = R0_v (1 − φ_v²), cov(w_u, w_v) = ρ √(R0_u R0_v) (1 − φ_u φ_v):
/// exact in distribution at the grid times for any step (docs/planning.md, "Float phase").
/// τ = +infinity is allowed (φ = 1, no noise: the error stays at its start).
class FloatWindErrorSteps {
public:
    /// Throws DataError unless τ > 0, R0 >= 0, |ρ| <= 1 and step_s > 0.
    FloatWindErrorSteps(const FloatErrorModel& model, double step_s);
    /// Fills du[1..], dv[1..] (same size, at least 1) from du[0], dv[0], two normals of `rng` per step.
    void fill(std::vector<double>& du_m_s, std::vector<double>& dv_m_s, Rng& rng) const;
    double step_s() const noexcept { return m_step_s; }

private:
    double m_step_s, m_phi_u, m_phi_v;
    Eigen::Matrix2d m_noise_root;
};

/// One Monte Carlo run's wind error through its float: `n` grid values every steps.step_s() from its
/// value at float entry (du0, dv0), with the run's own stream of (seed, run) (independent of its ascent
/// draws: the same (seed, run), the same numbers, whatever the thread).
struct FloatWindErrorDraw {
    double step_s = 0.0;
    std::vector<double> du_m_s, dv_m_s;
};
FloatWindErrorDraw draw_float_wind_error(const FloatWindErrorSteps& steps, double du0_m_s, double dv0_m_s,
                                         std::size_t n, std::uint64_t seed, std::int64_t run);

}  // namespace bdisp::model
