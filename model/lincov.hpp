#pragma once
// Linear covariance analysis (LinCov) of the balloon ascent: the position error as the simulator's
// own linear response to the forecast and inflation errors (docs/dispersion.md, "LinCov").
//
// Augmented state X = [x; e; s]: x the simulator's physical state (model::physical: altitude,
// ascent rate, gas and film temperature, gas mass, latitude, longitude), e = (du, dv, dT, dp) the
// forecast errors at the balloon as first-order Gauss-Markov processes in altitude, driven by the
// climb (de/dt = -(|Vz|/Z) e + w), and s = (dT_s, dp_s) the errors at the launch site that the
// radiative model's ground takes (constant). The gas-mass error is the initial condition of the
// simulator's own gas-mass state. Along the nominal ascent, per step,
//   P <- Phi P Phi^T + Q_d,
// Phi = exp(A dt) with A the Jacobian of the simulator's right-hand side (mean of the step's two
// ends), the Gauss-Markov block exact (phi = exp(-|dz|/Z), Q = S (1 - phi_i phi_j)), the noise's
// coupling into x within the step by Simpson's rule. The position at a fixed altitude h:
// dE_h = dE - (V_E/Vz) dz, dN_h = dN - (V_N/Vz) dz.

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/dispersion.hpp"
#include "model/error_propagation.hpp"

#include <Eigen/Dense>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

namespace lincov {

/// Indices of the augmented state: the physical state first (model::physical), then these.
enum Index : std::size_t {
    du = physical::count,
    dv,
    dt,
    dp,  ///< forecast errors at the balloon (Gauss-Markov in altitude)
    dt_surface,
    dp_surface,  ///< the same errors at the launch site (the ground of the radiative model)
    count
};
inline constexpr std::size_t n_gm = 4;  ///< Gauss-Markov states du, dv, dt, dp
using Matrix = Eigen::Matrix<double, count, count>;

/// exp(m) by scaling and squaring with the [7/7] Pade approximant (Higham 2005: backward error
/// below the double-precision unit roundoff for |m|_1 <= 0.95 after scaling).
Eigen::MatrixXd matrix_exponential(const Eigen::MatrixXd& m);

/// The discrete step of a linear system dX/dt = A X + w whose states `gm` (indices) are
/// first-order Gauss-Markov processes in a coordinate s (altitude) with lengths `length_m` and
/// stationary covariance `stationary` (lag-0, n_gm x n_gm), advanced by ds_m >= 0 of that
/// coordinate in dt_s > 0 of time. The Gauss-Markov rows of `a` are replaced by -ds/(Z dt) on the
/// diagonal (decoupled from the rest). Returns Phi = exp(A dt) with the Gauss-Markov block exactly
/// diag(exp(-ds/Z)), and Q_d = int_0^dt Phi(r) W Phi(r)^T dr with W_ij = S_ij (a_i + a_j), the
/// Gauss-Markov block exactly S_ij (1 - phi_i phi_j) and the rest by Simpson's rule.
struct DiscreteStep {
    Eigen::MatrixXd phi, qd;
};
DiscreteStep discrete_step(Eigen::MatrixXd a, const std::vector<std::size_t>& gm, const std::vector<double>& length_m,
                           const Eigen::MatrixXd& stationary, double ds_m, double dt_s);

/// The Jacobian of the simulator's right-hand side in the augmented state at one nominal point
/// (Gauss-Markov rows left zero: discrete_step sets them), the errors applied as the Monte Carlo
/// applies them (model::ErrorDrawField: density from the perturbed p and T). Analytic: forward-mode
/// differentiation (model/dual.hpp) of the right-hand side the simulator integrates
/// (model/ascent_rates.hpp); differenced are only the atmosphere field's gradient (altitude,
/// latitude, longitude) and the WGS84 radii (docs/dispersion.md, "The analytic Jacobian"). With the thermal model off
/// in venting mode, the difference Jacobian (rhs_jacobian_differences). `sun`: a cache shared across calls
/// (AscentSimulator::rate), or nullptr.
Matrix rhs_jacobian(const AscentSimulator& simulator, const AtmosphereField& atmosphere, double launch_time_s,
                    const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting,
                    SunCache* sun = nullptr);

/// The Jacobian as LinCov took it before the analytic one (LinCovJacobian::central_differences): the
/// altitude row and the wind-error columns analytic, central differences of AscentSimulator::rate for
/// every other column (22 evaluations of the right-hand side).
Matrix rhs_jacobian_differences(const AscentSimulator& simulator, const AtmosphereField& atmosphere,
                                double launch_time_s, const AtmosphereSample& surface, const PhysicalState& state,
                                double time_s, bool venting, SunCache* sun = nullptr);

/// The same Jacobian entirely by central differences (for the tests).
Matrix rhs_jacobian_numeric(const AscentSimulator& simulator, const AtmosphereField& atmosphere, double launch_time_s,
                            const AtmosphereSample& surface, const PhysicalState& state, double time_s, bool venting);

/// a + f (b - a), term by term (the rows between two covariance steps, LinCovOptions::covariance_stride).
PositionErrorTerms interpolate(const PositionErrorTerms& a, const PositionErrorTerms& b, double f);

/// The saltation matrix of a mode switch at the event g(x, t) = 0 (docs/dispersion.md, "The venting
/// phase"): S = I + (f+ - f-) grad_g^T / (grad_g . f- + dg/dt), f- and f+ the right-hand sides of the
/// two modes at the event, so that dX just after the switch = S dX just before it (to first order, the
/// event's time moved by the errors). Throws DataError when the crossing is not transversal
/// (grad_g . f- + dg/dt <= 0).
Eigen::MatrixXd saltation_matrix(const Eigen::VectorXd& f_minus, const Eigen::VectorXd& f_plus,
                                 const Eigen::RowVectorXd& grad_g, double dg_dt = 0.0);

}  // namespace lincov

/// How LinCov takes the Jacobian of the right-hand side at each point.
enum class LinCovJacobian {
    analytic,             ///< lincov::rhs_jacobian (the default)
    central_differences,  ///< lincov::rhs_jacobian_differences (the previous path; kept for the tests)
};

/// How LinCov propagates the covariance along the ascent (docs/dispersion.md, "The propagation on
/// the structure of A"); both give the same rows to rounding (test LinCovPlan.BlockPropagation*).
enum class LinCovPropagation {
    blocks,  ///< each source on its own states, on the block structure of A and Phi (the default)
    dense,   ///< every source on the 13 augmented states (the previous path; kept for the tests)
};

struct LinCovOptions {
    /// Covariance step along the nominal ascent, s (> 0). The nominal ascent is written at this
    /// step; the per-step transition is exact for a frozen Jacobian, so the error is that of
    /// holding A for one step (docs/dispersion.md gives the measured convergence).
    double step_s = 10.0;
    LinCovJacobian jacobian = LinCovJacobian::analytic;
    /// The floor of the ascent rate, m/s (> 0), for the position at a fixed altitude after the
    /// design-volume event: dE_h = dE - (V_E/Vz) dz grows without bound as the balloon decelerates
    /// into float, and a fixed altitude near float is reached by some perturbed balloons and not by
    /// others. The rows end at the first point after the event with Vz below it.
    double min_ascent_rate_m_s = 1.0;
    LinCovPropagation propagation = LinCovPropagation::blocks;
    /// The covariance steps every this many points of the nominal ascent (>= 1): the Jacobians at those
    /// points only, each step covariance_stride x step_s long, and the rows of the points between them linear
    /// in altitude between theirs (the positions stay those of every point). 1 (the default): every point. The
    /// gas-mass mixture's re-flown nodes take GasMassMixtureOptions::node_covariance_stride (docs/dispersion.md,
    /// "The nodes' covariance step").
    int covariance_stride = 1;
};

/// LinCov of one ascent. `rows` start at the first point with Vz > 0 and end where the ascent
/// ends for the linearisation: through the design-volume event (its saltation matrix) and the
/// venting phase, up to where the ascent rate falls below LinCovOptions::min_ascent_rate_m_s into
/// float, or where the ascent ends, said in `note`.
struct LinCovResult {
    Trajectory nominal;               ///< the nominal ascent at options.step_s
    std::vector<DispersionRow> rows;  ///< per-source terms: wind (u, v), p, T, gas mass
    std::string note;
    /// The covariance of (E, N, du, dv) at the last row (m, m, m/s, m/s), where a float phase
    /// starts: the position block at that point's fixed time (dE, dN without the fixed-altitude terms
    /// -(V/Vz) dz: a float row is a fixed time; every source), the rest the wind source's (the only
    /// one that drives the wind-error states du, dv: the wind error at the balloon's altitude).
    /// nullopt when the last point propagated is not a row (Vz <= 0 there).
    std::optional<Eigen::Matrix4d> end_position_wind_cov;
};

/// The nominal ascent and the simulator's Jacobians along it, computed once; propagate() then
/// costs only the covariance steps, for any error models (the parameter-uncertainty band runs it
/// for every draw of R0 and Z). Throws DataError when the balloon cannot start or never ascends.
class LinCovPlan {
public:
    LinCovPlan(const AscentSimulator& simulator, const AtmosphereField& forecast, double launch_time_s,
               const LinCovOptions& options = {});
    /// The rows for `models` (see lincov_dispersion).
    LinCovResult propagate(const PropagationModels& models) const;
    const Trajectory& nominal() const noexcept { return m_nominal; }

private:
    /// One covariance step: from a point (or the event) to the next, with the mean of its two ends'
    /// Jacobians; at the design-volume event first the saltation S = I + u v^T.
    struct Step {
        lincov::Matrix a_mid;
        double dt_s = 0.0, dz_m = 0.0;
        std::size_t point = 0;  // the nominal point the step ends at
        bool ends_at_point = true;
        bool saltation = false;  // apply I + u v^T before the step
        Eigen::Matrix<double, lincov::count, 1> u, v;
    };
    Trajectory m_nominal;
    std::vector<Step> m_steps;
    std::size_t m_last = 0;  // one past the last point used
    bool m_thermal = true;
    LinCovPropagation m_propagation = LinCovPropagation::blocks;
    std::string m_note;
    /// The block propagation's step transitions (exponentials) of the last Gauss-Markov lengths propagated: they
    /// depend on the plan and the lengths Z alone, so a second propagation with the same Z (the gas-mass
    /// mixture's centre node after the nominal's) reuses them. A cache only, shared by copies; thread-safe.
    struct StepCache;
    std::shared_ptr<StepCache> m_step_cache;
};

/// The position-error covariance at every point of the nominal ascent of `simulator` in
/// `forecast` launched at `launch_time_s` (Unix s), for the error models `models` (exponential
/// fits; general kernels are not Gauss-Markov: DataError). Per-source split: the system is linear
/// and the sources (wind u-v, T, p, gas mass) independent, so P = sum of P propagated with one
/// source's initial covariance and noise each; with a T-p correlation the T and p sources are one
/// joint source whose cross part is shared half and half between the T and p terms. Throws
/// DataError when the balloon cannot start or never ascends.
LinCovResult lincov_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast, double launch_time_s,
                               const PropagationModels& models, const LinCovOptions& options = {});

/// The 95% interval of one variable's fitted R0 (SI unit squared) and Z (m), e.g. the catalog's
/// block-bootstrap intervals (db::StoredErrorModel r0_ci_*, z_ci_*).
struct ParameterInterval {
    double r0_lo = 0.0, r0_hi = 0.0, z_lo_m = 0.0, z_hi_m = 0.0;
};

/// The uncertainty of the fitted error models: intervals per variable (nullopt: that variable's
/// parameters are held at the fit), and how many seeded draws.
struct ParameterUncertainty {
    std::optional<ParameterInterval> u, v, t, p;
    int draws = 200;
    std::uint64_t seed = 20101;
};

/// The 5-95% band of sigma_E and sigma_N at every row of plan.propagate(models): each draw takes
/// R0 and Z of each variable independently log-normal with the interval as its central 95%
/// (median sqrt(lo hi), log standard deviation ln(hi/lo)/(2 x 1.96)), the same nominal ascent and
/// Jacobians. Deterministic for a seed. Throws DataError for an interval with lo <= 0 or hi < lo.
struct SigmaBand {
    std::vector<double> east_p05_m, east_p95_m, north_p05_m, north_p95_m;  ///< one per row
    int draws = 0;
};
SigmaBand lincov_sigma_band(const LinCovPlan& plan, const PropagationModels& models,
                            const ParameterUncertainty& uncertainty);

/// How the gas-mass mixture is computed (model/gas_mass_mixture.hpp, docs/dispersion.md "The gas-mass
/// mixture"): balloons re-flown over the gas-mass error (0: none, the LinCov ellipse only).
struct GasMassMixtureOptions {
    int nodes = 9;  ///< the re-flown balloons (model::gas_mass_flight_nodes); 0: no mixture
    /// Of them, those that propagate LinCov of the atmospheric errors (nested among them, gas_mass_covariance_count;
    /// 0, the default: every node); with fewer (3 or 5) the others fly the plain ascent for their offset and take
    /// the covariance interpolated between these, at the error docs/dispersion.md "Covariances from fewer nodes"
    /// measures.
    int covariance_nodes = 0;
    /// The LinCov covariance stride (LinCovOptions::covariance_stride, >= 1) of the re-flown nodes off the centre
    /// (xi = 0, the nominal balloon, takes the caller's LinCovOptions): 3, the default, steps their covariance every
    /// 3 x step_s (30 s), which moves the mixture's sigma and k by < 1e-4 relative against 1 on the demo's window, of
    /// the order of the 10 s step's own error and 1/30 of the 9 nodes' (docs/dispersion.md, "The nodes' covariance
    /// step").
    int node_covariance_stride = 3;
};

/// lincov_dispersion with the ellipses and, beside each LinCov ellipse, the gas-mass mixture's
/// (model::add_gas_mass_mixture; `mixture.nodes` = 0 for none): what `bdisp disperse` and
/// `bdisp montecarlo` use by default.
DispersionResult compute_lincov_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                           double launch_time_s, const PropagationModels& models,
                                           const DispersionOptions& options, const LinCovOptions& lincov = {},
                                           const GasMassMixtureOptions& mixture = {});

}  // namespace bdisp::model
