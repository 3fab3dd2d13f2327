#pragma once
// The zero-pressure balloon ascent simulator (docs/model.md): vertical motion with buoyancy,
// weight, quadratic drag and added mass; gas temperature by the paper's Eq. (15); film temperature
// by a radiative/convective heat balance; venting at the design volume; horizontal drift with the
// wind by Eq. (1) on WGS84. Integrated by Boost.Odeint's Dormand-Prince 5(4) with error control
// and dense output.

#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"
#include "model/sun.hpp"

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

enum class ThermalMode {
    full,       ///< film heat balance + Eq. (15) with internal convection
    adiabatic,  ///< Eq. (15) with Q_IntConv = 0 (film still computed, decoupled)
    air,        ///< "thermal off": T_gas = T_film = T_air at every instant
};

/// Parses "full", "adiabatic" or "off"/"air". Throws DataError.
ThermalMode parse_thermal_mode(const std::string& text);

struct SimulationOptions {
    ThermalMode thermal = ThermalMode::full;
    /// Stop when this altitude (m) is reached; unset: stop at float.
    std::optional<double> to_altitude_m;
    /// Float: once the envelope has reached the design volume, the first instant the ascent rate
    /// falls to this value (m/s).
    double float_speed_m_s = 0.1;
    double max_duration_s = 8.0 * 3600.0;
    /// Output every output_dt_s seconds of flight (plus the last point), unless
    /// output_altitudes_m is given: then exactly at those altitudes (m, increasing) on the ascent.
    double output_dt_s = 10.0;
    std::vector<double> output_altitudes_m;
    /// With output_altitudes_m: also write the point where the flight stops (float, target).
    bool output_stop_point = false;
    double abs_tol = 1e-7;
    double rel_tol = 1e-7;
    double max_step_s = 30.0;
    /// The run ends with an error when max_short_steps accepted steps in a row are shorter than
    /// this (s): a collapsing step is how absurd inputs show up (1e-62 s, for ever). A
    /// few short steps are legitimate: the error control shrinks the step across a kink of the
    /// right-hand side and grows it again within a few steps (the convection's |dT|^(1/3) and
    /// max(natural, forced) near lift-off take 4 steps down to 6e-6 s at a tolerance of 1e-10;
    /// docs/model.md section 4.5).
    double min_step_s = 1e-4;
    /// How many accepted steps in a row may be shorter than min_step_s.
    std::size_t max_short_steps = 100;
    /// The run ends with an error after this many accepted steps (a flight of the reference
    /// balloon takes a few thousand).
    std::size_t max_steps = 200000;
    /// Initial gas temperature minus air temperature at launch, K.
    double initial_gas_superheat_k = 0.0;
};

/// One sample of the flight, SI units, degrees for latitude/longitude.
struct TrajectoryPoint {
    double time_s = 0.0;  ///< since launch
    double altitude_m = 0.0;
    double lat_deg = 0.0;
    double lon_deg = 0.0;
    double v_east_m_s = 0.0;
    double v_north_m_s = 0.0;
    double v_up_m_s = 0.0;
    double t_air_k = 0.0;
    double p_air_pa = 0.0;
    double rho_air_kg_m3 = 0.0;
    double t_gas_k = 0.0;
    double t_film_k = 0.0;
    double volume_m3 = 0.0;
    double gas_mass_kg = 0.0;
    double vented_kg = 0.0;          ///< gas vented so far
    double internal_h_w_m2_k = 0.0;  ///< internal convection coefficient (Eq. 16's h_conv)
    double surface_m2 = 0.0;         ///< film area (Eq. 16's A_eff)
    double accel_m_s2 = 0.0;         ///< dV_z/dt
    double gas_heat_w = 0.0;         ///< Q_IntConv
    // Energy bookkeeping, J, integrated since launch:
    double e_radiation_in_j = 0.0;  ///< solar + albedo + Earth and sky IR absorbed by the film
    double e_emitted_j = 0.0;
    double e_external_j = 0.0;       ///< air to film
    double e_internal_j = 0.0;       ///< film to gas
    double e_pressure_work_j = 0.0;  ///< integral of vol dp (enthalpy form of the gas first law)
    double e_film_inflow_j = 0.0;    ///< enthalpy of the film joining (leaving) the bubble
};

struct Trajectory {
    std::vector<TrajectoryPoint> points;
    bool reached_float = false;
    bool reached_target = false;
    bool complete = false;                  ///< stopped at float or target, not by an error or the time limit
    double float_altitude_m = 0.0;          ///< where the float criterion fired (if reached_float)
    double venting_start_altitude_m = 0.0;  ///< where the envelope first reached the design volume
    /// The state at that event (the ascent mode's right-hand side; its time_s is the event's), when
    /// there was one: where LinCov applies the mode switch's saltation matrix.
    std::optional<TrajectoryPoint> venting_start;
    std::string stop_reason;       ///< one sentence
    std::size_t n_steps = 0;       ///< accepted integrator steps
    double shortest_step_s = 0.0;  ///< the shortest accepted step (0 when none was taken)
};

/// The state the integration needs to start from (restarts of the numeric sensitivities).
struct BalloonState {
    double time_s = 0.0;
    double altitude_m = 0.0;
    double v_up_m_s = 0.0;
    double t_gas_k = 0.0;
    double t_film_k = 0.0;
    double gas_mass_kg = 0.0;
    double lat_deg = 0.0;
    double lon_deg = 0.0;
    bool venting = false;
};

/// The physical state the simulator integrates (its energy and venting bookkeeping left out), in
/// the order of the integration: altitude (m), ascent rate (m/s), gas and film temperature (K), gas
/// mass (kg), latitude and longitude (deg). The linear covariance analysis (model/lincov.hpp)
/// linearises the simulator's own right-hand side in this state.
namespace physical {
enum Index : std::size_t { altitude, v_up, t_gas, t_film, gas_mass, lat, lon, count };
}
using PhysicalState = std::array<double, physical::count>;

class AscentSimulator {
public:
    /// Checks that the balloon fits the simulator; throws DataError.
    AscentSimulator(Balloon balloon, SimulationOptions options);

    /// Flies from the balloon's launch site at `launch_time_s` (Unix seconds) until float or the
    /// target altitude. Throws DataError when the balloon cannot start (the gas overfills the design
    /// volume at launch); a failure later (leaving the atmosphere field, time limit) ends the
    /// trajectory early with complete = false and the reason.
    Trajectory run(const AtmosphereField& atmosphere, double launch_time_s) const;

    /// Same from an arbitrary state (launch at launch_time_s, state.time_s after it). The ground
    /// temperature and surface pressure of the radiative model come from `surface` when given (a
    /// restart in a perturbed field keeps the nominal ground), else from `atmosphere` at the launch.
    Trajectory run_from(const AtmosphereField& atmosphere, double launch_time_s, const BalloonState& start,
                        const AtmosphereSample* surface = nullptr) const;

    /// d/dt of the physical state at `time_s` seconds after the launch at `launch_time_s`: the
    /// right-hand side run() integrates, in `atmosphere`, with the ground of the radiative model
    /// from `surface` and the envelope at its design volume (venting) when `venting`. Throws
    /// DataError outside the atmosphere field. `sun`: a SunCache shared by many calls (its values
    /// depend on (lat, lon, time) alone, so sharing it changes only the cost); nullptr: a fresh one.
    PhysicalState rate(const AtmosphereField& atmosphere, double launch_time_s, const AtmosphereSample& surface,
                       const PhysicalState& state, double time_s, bool venting, SunCache* sun = nullptr) const;

    /// The launch state in `atmosphere`.
    BalloonState launch_state(const AtmosphereField& atmosphere, double launch_time_s) const;

    const Balloon& balloon() const noexcept { return m_balloon; }
    const SimulationOptions& options() const noexcept { return m_options; }

private:
    Balloon m_balloon;
    SimulationOptions m_options;
};

/// The state at a trajectory point (for restarts).
BalloonState state_of(const TrajectoryPoint& p, bool venting);

/// Mass of the film in the inflated bubble, kg: m_film (vol/vol_max)^(2/3) (area share).
double bubble_film_mass_kg(const Balloon& balloon, double volume_m3) noexcept;

/// WGS84 meridional radius of curvature M(phi), m.
double wgs84_meridional_radius_m(double lat_deg) noexcept;
/// WGS84 prime-vertical radius of curvature N(phi), m.
double wgs84_prime_vertical_radius_m(double lat_deg) noexcept;

}  // namespace bdisp::model
