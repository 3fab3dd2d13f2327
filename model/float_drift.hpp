#pragma once
// The float phase of the nominal flight: after the ascent the balloon drifts with the wind at the
// float altitude for a given time.

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"

#include <vector>

namespace bdisp::model {

/// From the last point of an ascent (`start`, time since launch), drift for `duration_s` at
/// start.altitude_m with the wind of `atmosphere` (WGS84 radii at the altitude, Eq. 1), classical
/// Runge-Kutta 4 with steps of at most `step_s`. Points every `output_dt_s` after `start` (the last
/// at start.time_s + duration_s), air state filled in, vertical speed 0. Throws DataError when the
/// drift leaves the field (the message says at which time since launch).
std::vector<TrajectoryPoint> drift_at_float(const AtmosphereField& atmosphere, double launch_time_s,
                                            const TrajectoryPoint& start, double duration_s, double output_dt_s = 600.0,
                                            double step_s = 60.0);

}  // namespace bdisp::model
