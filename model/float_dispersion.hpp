#pragma once
// The dispersion at every hour of float (docs/planning.md, "Float phase" and "Float rows' P(target)"): the
// single Gaussian (LinCov's covariance of (E, N, du, dv) at the end of the ascent propagated by the float
// model to each row's time) and the gas-mass mixture carried through the float (each node's own ascent to its
// own float, its own LinCov entry state and float track).

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/dispersion.hpp"
#include "model/float_phase.hpp"
#include "model/lincov.hpp"

#include <Eigen/Dense>

#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

struct FloatDispersionOptions {
    int float_hours = 6;            ///< rows after 1, 2, ..., float_hours h of float (1..240)
    double probability = 0.997;     ///< what the ellipses hold, in (0, 1)
    LinCovOptions lincov;           ///< of the nominal and of every node
    GasMassMixtureOptions mixture;  ///< nodes 0: no mixture
};

/// One hour of float.
struct FloatRow {
    double time_s = 0.0;    ///< since launch: the nominal's float start + h hours
    TrajectoryPoint point;  ///< the nominal's position there (its float drift)
    /// The single Gaussian: LinCov's entry state of the nominal propagated by the float model to time_s, its
    /// (E, N) block, m^2.
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();
    /// The same with the entry's position-wind cross-covariance taken as 0 (the wind block the stationary R0),
    /// for comparison: sigma east and north, m.
    double sigma_east_zero_entry_cross_m = 0.0, sigma_north_zero_entry_cross_m = 0.0;
    /// The gas-mass mixture through float at time_s (components offsets from `point`), when it has one.
    std::optional<MixtureEllipse> mixture;
    /// Why the row has no mixture (empty when it has one, or when none was asked: mixture.nodes 0).
    std::string mixture_missing;
    /// > 0 when a covariance node still in its linearised ascent at time_s has no fixed-time covariance there
    /// (its LinCov stopped at its altitude at time_s failed or ends elsewhere): its covariance is then
    /// extrapolated in xi from the nodes that have one, and this normal weight of the xi beyond those bounds what
    /// that can move any probability of the mixture.
    double covariance_extrapolated_weight = 0.0;
};

struct FloatDispersion {
    Trajectory ascent;                   ///< the nominal ascent (LinCov's, written every lincov.step_s)
    std::vector<TrajectoryPoint> drift;  ///< the nominal's float, one point per row
    std::string note;                    ///< LinCov's note on the nominal ascent
    std::string mixture_note;            ///< how the mixture was computed, and where it is missing
    /// Why there are fewer rows than float_hours (the nominal's drift left the field after as many whole
    /// hours as there are rows); empty when every hour has its row.
    std::string drift_end;
    FloatState entry;           ///< LinCov's cov(E, N, du, dv) at the nominal's last row
    double entry_time_s = 0.0;  ///< that row's time since launch
    std::vector<FloatRow> rows;
};

/// The float rows of `simulator`'s flight launched at launch_time_s (Unix s) in `forecast`, the ascent's
/// errors `models` (models.sigma_gas_mass_kg the gas-mass error), the float's wind error `float_model`
/// (docs/planning.md, "Float phase"). The nominal: LinCov of its ascent (`nominal_plan` when given: the plan
/// of `simulator` with options.lincov), its end_position_wind_cov at the last row carried by propagate_float to
/// each row's time; drift_at_float from its float start. The mixture (options.mixture.nodes > 0 and a gas-mass
/// error): the gas_mass_flight_nodes re-flown whole to their own float with M0 + sigma_M xi; a covariance node's
/// LinCov of the atmospheric errors alone gives its own entry state at its own last row, carried by the float
/// model to the row's time; a node's offset is its own position at the row's time (its float drift, or its
/// ascent while it has not reached float) minus the nominal's; a plain node's covariance interpolated in xi.
/// A covariance node still in its linearised ascent at a row's time (its last row later) takes its position on
/// its ascent and the fixed-time covariance of its LinCov stopped at its altitude at that time (the ascent
/// stopped exactly there: its entry state); should that fail, the covariance interpolated in xi from the nodes
/// that have one (FloatRow::covariance_extrapolated_weight bounds the effect). sigma_M = 0: the mixture is the single
/// Gaussian (one node). Throws DataError when the nominal does not reach float, its ascent is too short for LinCov, or
/// its drift leaves the field within the first hour; a drift that leaves it later keeps the rows of the whole hours
/// before (FloatDispersion::drift_end says so). A node that cannot fly leaves every row without a mixture (the note
/// says why).
FloatDispersion float_dispersion(const AscentSimulator& simulator, const AtmosphereField& forecast,
                                 double launch_time_s, const PropagationModels& models,
                                 const FloatErrorModel& float_model, const FloatDispersionOptions& options,
                                 const LinCovPlan* nominal_plan = nullptr);

}  // namespace bdisp::model
