#include "model/ascent_simulator.hpp"

#include "core/geodesy.hpp"

#include "core/constants.hpp"
#include "core/cube_root.hpp"
#include "core/error.hpp"
#include "core/physical_limits.hpp"
#include "core/sorted_search.hpp"
#include "model/ascent_rates.hpp"
#include "model/sun.hpp"
#include "model/thermal.hpp"

#include <fmt/core.h>
#include <boost/numeric/odeint.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

namespace bdisp::model {
namespace {

namespace odeint = boost::numeric::odeint;

// State vector: the seven physical states, then the bookkeeping integrals.
enum Index : std::size_t {
    Z,
    VZ,
    TG,
    TF,
    MG,
    LAT,
    LON,  // altitude, vertical speed, gas and film temperature, gas mass, position
    VENT,
    ERAD,
    EEMIT,
    EEXT,
    EINT,
    EVDP,
    EFILM,
    N_STATE
};
using State = std::array<double, N_STATE>;

// Whatever field the air comes from (a CSV, a forecast, a program of its own), values outside
// their physical ranges end the flight here, before they reach the equations.
void check_air(const AtmosphereSample& a, double lat_deg, double lon_deg, double altitude_m) {
    if (limits::wind_m_s.contains(a.u_m_s) && limits::wind_m_s.contains(a.v_m_s) &&
        limits::temperature_k.contains(a.temperature_k) && limits::pressure_pa.contains(a.pressure_pa))
        return;  // the usual case, without building the messages
    for (const std::string& problem :
         {out_of_range_text("u_m_s", a.u_m_s, limits::wind_m_s), out_of_range_text("v_m_s", a.v_m_s, limits::wind_m_s),
          out_of_range_text("temperature_k", a.temperature_k, limits::temperature_k),
          out_of_range_text("pressure_pa", a.pressure_pa, limits::pressure_pa)})
        if (!problem.empty())
            throw DataError(fmt::format("the atmosphere at {:.4f}N {:.4f}E, altitude {:.0f} m: {}", lat_deg, lon_deg,
                                        altitude_m, problem));
}

struct Derived {
    AtmosphereSample air;
    double t_gas_k = 0.0;
    double t_film_k = 0.0;
    double volume_m3 = 0.0;
    bool capped = false;
    HeatFlows heat;
    double accel_m_s2 = 0.0;
};

class System {
public:
    System(const Balloon& b, const SimulationOptions& o, const AtmosphereField& atm, double launch_time_s,
           double launch_altitude_m, AtmosphereSample surface)
        : m_b(b),
          m_o(o),
          m_atm(atm),
          m_launch_time_s(launch_time_s),
          m_launch_altitude_m(launch_altitude_m),
          m_surface(surface) {}

    // The right-hand side, from the last call when it asked for the same state and time (compared bit
    // for bit; the mode is part of the key by set_capped): a step restarted just past a kink
    // (KinkSteps) begins where the last one ended, at the state whose derivative the step's last stage
    // took (Dormand-Prince's first-same-as-last), and odeint's initialize() forgets it; the venting
    // check asks for it too.
    void operator()(const State& x, State& dxdt, double t) const {
        const auto same = [](double a, double b) {
            return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
        };
        if (m_rate_valid && same(t, m_rate_t) && std::equal(x.begin(), x.end(), m_rate_x.begin(), same)) {
            dxdt = m_rate;
            return;
        }
        m_rate_valid = false;  // stays so when evaluate() throws
        evaluate(x, dxdt, t, nullptr);
        m_rate_x = x;
        m_rate_t = t;
        m_rate = dxdt;
        m_rate_valid = true;
    }

    void evaluate(const State& x, State& dxdt, double t, Derived* out) const {
        const double z = x[Z];
        const double vz = x[VZ];
        const double m_gas = x[MG];
        const double lat = x[LAT];
        const double lon = x[LON];
        const double time_s = m_launch_time_s + t;
        const AtmosphereSample air = air_at(lat, lon, z, time_s);
        check_air(air, lat, lon, z);
        const bool thermal_off = m_o.thermal == ThermalMode::air;
        detail::RateInputs<double> in;
        in.air = air;
        in.altitude_m = z;
        in.v_up_m_s = vz;
        in.t_gas_k = x[TG];
        in.t_film_k = x[TF];
        in.gas_mass_kg = m_gas;
        in.lat_deg = lat;
        in.lon_deg = lon;
        in.surface_pressure_pa = m_surface.pressure_pa;
        in.ground_temperature_k = m_surface.temperature_k;
        // One sin and cos of the latitude for the sun's elevation and the radii of curvature.
        const double lat_rad = lat * constants::deg_to_rad;
        in.sin_lat = std::sin(lat_rad);
        in.cos_lat = std::cos(lat_rad);
        if (!thermal_off) {
            // The orbital terms once per 10 min of flight time (model/sun.hpp states the error). The
            // double right-hand side takes the sine of the elevation only (heat_flows), not its asin.
            const SunPosition sun = (m_shared_sun != nullptr ? *m_shared_sun : m_sun)
                                        .without_elevation(in.sin_lat, in.cos_lat, lon, time_s);
            in.sun_elevation_rad = sun.elevation_rad;
            in.sin_sun_elevation = sun.sin_elevation;
            in.sun_distance_factor = sun.distance_factor;
        } else if (m_capped) {
            // T_gas = T_air(z): its rate along the path, for the venting rate.
            const double h = 0.5;
            const double t_up = m_atm.at(lat, lon, z + h, time_s).temperature_k;
            const double t_dn = m_atm.at(lat, lon, z - h, time_s).temperature_k;
            in.air_dtdz_k_m = (t_up - t_dn) / (2.0 * h);
        }
        const detail::Rates<double> r = detail::balloon_rates(m_b, m_o.thermal, m_capped, m_launch_altitude_m, in);
        const HeatFlows& heat = r.heat;
        const double vol = r.volume_m3;
        const double dz = r.dz, dvz = r.dvz, dt_gas = r.dt_gas, dt_film = r.dt_film, dm = r.dm;
        const double dp_dt = r.dp_dt, film_inflow_w = r.film_inflow_w;
        const double t_gas = r.t_gas_k, t_film = r.t_film_k;
        const bool capped = m_capped;
        dxdt[Z] = dz;
        dxdt[VZ] = dvz;
        dxdt[TG] = dt_gas;
        dxdt[TF] = dt_film;
        dxdt[MG] = dm;
        dxdt[LAT] = r.dlat;
        dxdt[LON] = r.dlon;
        dxdt[VENT] = -dm;
        dxdt[ERAD] = heat.solar_w + heat.albedo_w + heat.earth_ir_w + heat.sky_ir_w;
        dxdt[EEMIT] = heat.emitted_w;
        dxdt[EEXT] = heat.external_convection_w;
        dxdt[EINT] = heat.internal_convection_w;
        dxdt[EVDP] = vol * dp_dt;
        dxdt[EFILM] = film_inflow_w;
        if (out != nullptr) {
            out->air = air;
            out->t_gas_k = t_gas;
            out->t_film_k = t_film;
            out->volume_m3 = vol;
            out->capped = capped;
            out->heat = heat;
            out->accel_m_s2 = dvz;
        }
    }

    TrajectoryPoint point(const State& x, double t) const {
        State dxdt{};
        Derived d;
        evaluate(x, dxdt, t, &d);
        TrajectoryPoint p;
        p.time_s = t;
        p.altitude_m = x[Z];
        p.lat_deg = x[LAT];
        p.lon_deg = x[LON];
        p.v_east_m_s = d.air.u_m_s;
        p.v_north_m_s = d.air.v_m_s;
        p.v_up_m_s = x[VZ];
        p.t_air_k = d.air.temperature_k;
        p.p_air_pa = d.air.pressure_pa;
        p.rho_air_kg_m3 = d.air.density_kg_m3;
        p.t_gas_k = d.t_gas_k;
        p.t_film_k = d.t_film_k;
        p.volume_m3 = d.volume_m3;
        p.gas_mass_kg = x[MG];
        p.vented_kg = x[VENT];
        p.internal_h_w_m2_k = d.heat.internal_h_w_m2_k;
        p.surface_m2 = m_b.surface_factor * bdisp::cube_root(d.volume_m3 * d.volume_m3);
        p.accel_m_s2 = d.accel_m_s2;
        p.gas_heat_w = d.heat.internal_convection_w;
        p.e_radiation_in_j = x[ERAD];
        p.e_emitted_j = x[EEMIT];
        p.e_external_j = x[EEXT];
        p.e_internal_j = x[EINT];
        p.e_pressure_work_j = x[EVDP];
        p.e_film_inflow_j = x[EFILM];
        return p;
    }

    /// Venting mode: the envelope is at its design volume (set by the integration loop at events).
    void set_capped(bool c) noexcept {
        m_capped = c;
        m_rate_valid = false;
    }
    void share_sun(SunCache* sun) noexcept { m_shared_sun = sun; }
    bool is_capped() const noexcept { return m_capped; }

    /// True when the gas in state x would more than fill the design volume.
    bool overfull(const State& x, double t) const {
        const AtmosphereSample air = air_at(x[LAT], x[LON], x[Z], m_launch_time_s + t);
        const double t_gas = m_o.thermal == ThermalMode::air ? air.temperature_k : x[TG];
        return x[MG] >= air.pressure_pa * m_b.design_volume_m3 / (m_b.gas.r_j_kg_k * t_gas);
    }

    /// In venting mode, the rate at which gas would have to enter to keep vol = vol_max (> 0 when
    /// the balloon sinks and the envelope starts to slacken).
    double vent_rate(const State& x, double t) const {
        State dxdt{};
        (*this)(x, dxdt, t);
        return dxdt[MG];
    }

private:
    // The air at a point and time, from the last call when it asked for the same point and time
    // (compared bit for bit): the check for a full envelope after each step asks for the air at the
    // state where the step's last stage took it.
    AtmosphereSample air_at(double lat, double lon, double z, double time_s) const {
        const std::array<std::uint64_t, 4> key{std::bit_cast<std::uint64_t>(lat), std::bit_cast<std::uint64_t>(lon),
                                               std::bit_cast<std::uint64_t>(z), std::bit_cast<std::uint64_t>(time_s)};
        if (m_air_valid && key == m_air_key) return m_air;
        m_air_valid = false;  // stays so when at() throws
        m_air = m_atm.at(lat, lon, z, time_s);
        m_air_key = key;
        m_air_valid = true;
        return m_air;
    }

    const Balloon& m_b;
    const SimulationOptions& m_o;
    const AtmosphereField& m_atm;
    double m_launch_time_s;
    double m_launch_altitude_m;
    AtmosphereSample m_surface;
    bool m_capped = false;
    mutable SunCache m_sun;                            // a cache only: at() depends on (lat, lon, time) alone
    mutable AtmosphereSample m_air;                    // air_at's last sample, at m_air_key, a cache only (fields are
    mutable std::array<std::uint64_t, 4> m_air_key{};  // functions of the point and time)
    mutable bool m_air_valid = false;
    mutable State m_rate_x{};  // operator()'s last state, time and derivative, a cache only
    mutable double m_rate_t = 0.0;
    mutable State m_rate{};
    mutable bool m_rate_valid = false;
    SunCache* m_shared_sun = nullptr;  // the caller's, when given (AscentSimulator::rate)
};

// The time in [t0, t1] where f(state(t)) crosses zero (f(t0) < 0 <= f(t1)), by bisection on the
// dense output.
template <class Stepper, class F>
double bisect(const Stepper& stepper, double t0, double t1, F f) {
    State x{};
    for (int i = 0; i < 60 && t1 - t0 > 1e-9; ++i) {
        const double tm = 0.5 * (t0 + t1);
        stepper.calc_state(tm, x);
        if (f(x, tm) < 0.0)
            t0 = tm;
        else
            t1 = tm;
    }
    return t1;
}

// Ends the run (DataError) when options.max_short_steps accepted steps in a row are shorter than
// options.min_step_s (`n_short` counts them), the step budget is spent, or the state is no longer
// finite.
void check_step(const State& x, double t0, double t1, std::size_t n_steps, std::size_t& n_short,
                const SimulationOptions& o) {
    if (!std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); }))
        throw DataError(
            fmt::format("the state is not finite at t = {:.1f} s; check the wind, temperature and "
                        "pressure inputs",
                        t0));
    n_short = t1 - t0 >= o.min_step_s ? 0 : n_short + 1;
    if (n_short > o.max_short_steps)
        throw DataError(
            fmt::format("the integration step stayed below {:g} s for more than {} steps in a row (the last {:.2g} s "
                        "at t = {:.1f} s, altitude {:.0f} m): the forces are not physical; check the wind, "
                        "temperature and pressure inputs",
                        o.min_step_s, o.max_short_steps, t1 - t0, t0, x[Z]));
    if (n_steps > o.max_steps)
        throw DataError(fmt::format("the integration took more than {} steps (t = {:.1f} s, altitude {:.0f} m)",
                                    o.max_steps, t1, x[Z]));
}

// Steps across the kinks of a field (docs/model.md, "Steps across the kinks of a field"). A kink
// inside a Dormand-Prince step at a time delta before its end puts an error of order h delta (f's
// jump of slope) into the step's error estimate: a step that straddles a kink is rejected and
// retried smaller until the kink is near its end, and after it the error control takes several steps
// to grow the step back. Here the step is ended just past the next kink ahead instead: for a kink
// in time exactly, for one in altitude at the time that the present ascent rate and acceleration
// predict (z + vz tau + a tau^2 / 2; the acceleration from the last step), both passed by
// 0.1% + 0.1 ms. After the kink the step restarts at 0.7 of the step the error control had asked for
// before it (the kink's own step proposes a step too short; the transient after a kink rejects the full one).
class KinkSteps {
public:
    KinkSteps(const FieldKinks& kinks, double launch_time_s) : m_k(kinks), m_launch_time_s(launch_time_s) {}

    /// The time from state x at time t (s since the launch) to just past the next kink ahead, or infinity.
    double time_past_next(const State& x, double accel_m_s2, double t) const noexcept {
        constexpr double pass_frac = 1e-3, pass_s = 1e-4;
        double tau = std::numeric_limits<double>::infinity();
        if (!m_k.time_s.empty()) {
            const double tk = t + m_launch_time_s - m_k.time_offset_s;
            const auto& ts = m_k.time_s;
            if (const std::size_t i = upper_bound_from(ts, tk, even_guess(ts.front(), ts.back(), ts.size(), tk));
                i < ts.size())
                tau = ts[i] - tk;
        }
        const double vz = x[VZ];
        if (!m_k.altitude_m.empty() && vz != 0.0) {
            const auto& a = m_k.altitude_m;
            const double z = x[Z];
            // The draws' samples are evenly spaced: the first above z in a step or two.
            const std::size_t above = upper_bound_from(a, z, even_guess(a.front(), a.back(), a.size(), z));
            const double* next = nullptr;
            if (vz > 0.0 && above < a.size()) next = &a[above];
            if (vz < 0.0) {
                std::size_t below = above;  // the first sample at or above z: below - 1 is the next one down
                while (below > 0 && a[below - 1] >= z) --below;
                if (below > 0) next = &a[below - 1];
            }
            if (next != nullptr) {
                // The smallest positive root of dz = vz tau + a tau^2 / 2 (in the form without cancellation);
                // linear when the balloon would turn before the kink.
                const double dz = *next - z;
                const double disc = vz * vz + 2.0 * accel_m_s2 * dz;
                const double t_z = disc > 0.0 ? 2.0 * dz / (vz + std::copysign(std::sqrt(disc), vz)) : dz / vz;
                if (t_z > 0.0) tau = std::min(tau, t_z);
            }
        }
        return (1.0 + pass_frac) * tau + pass_s;
    }

    /// The first step from a (re)start at (x, t) where the error control would take dt.
    double first(const State& x, double t, double dt) noexcept {
        m_crossing = false;
        const double d = time_past_next(x, 0.0, t);
        return d <= dt ? d : dt;
    }

    /// After an accepted step from (x0, t0) to (x1, t1), with the error control proposing dt: the step
    /// to take next, when it is not dt.
    std::optional<double> next(const State& x0, double t0, const State& x1, double t1, double dt) noexcept {
        std::optional<double> out;
        if (m_crossing && restore_frac * m_asked_dt > dt) out = dt = restore_frac * m_asked_dt;
        m_crossing = false;
        const double d = time_past_next(x1, (x1[VZ] - x0[VZ]) / (t1 - t0), t1);
        m_asked_dt = dt;
        if (d <= dt) {
            out = d;
            m_crossing = true;
        }
        return out;
    }

private:
    static constexpr double restore_frac = 0.7;
    FieldKinks m_k;
    double m_launch_time_s;
    double m_asked_dt = 0.0;  // what the error control asked for before the step that crosses a kink
    bool m_crossing = false;  // the step being taken ends just past a kink
};

bool all_finite(const TrajectoryPoint& p) {
    for (double v :
         {p.time_s,         p.altitude_m,       p.lat_deg,     p.lon_deg,           p.v_east_m_s,   p.v_north_m_s,
          p.v_up_m_s,       p.t_air_k,          p.p_air_pa,    p.rho_air_kg_m3,     p.t_gas_k,      p.t_film_k,
          p.volume_m3,      p.gas_mass_kg,      p.vented_kg,   p.internal_h_w_m2_k, p.surface_m2,   p.accel_m_s2,
          p.gas_heat_w,     p.e_radiation_in_j, p.e_emitted_j, p.e_external_j,      p.e_internal_j, p.e_pressure_work_j,
          p.e_film_inflow_j})
        if (!std::isfinite(v)) return false;
    return true;
}

}  // namespace

ThermalMode parse_thermal_mode(const std::string& text) {
    if (text == "full") return ThermalMode::full;
    if (text == "adiabatic") return ThermalMode::adiabatic;
    if (text == "off" || text == "air") return ThermalMode::air;
    throw DataError(fmt::format("thermal mode '{}' is not one of full, adiabatic, off", text));
}

double bubble_film_mass_kg(const Balloon& b, double volume_m3) noexcept {
    const double share = std::min(1.0, volume_m3 / b.design_volume_m3);
    return b.film_mass_kg * bdisp::cube_root(share * share);
}

double wgs84_meridional_radius_m(double lat_deg) noexcept { return meridional_radius_m(lat_deg); }

double wgs84_prime_vertical_radius_m(double lat_deg) noexcept { return prime_vertical_radius_m(lat_deg); }

BalloonState state_of(const TrajectoryPoint& p, bool venting) {
    return {p.time_s, p.altitude_m, p.v_up_m_s, p.t_gas_k, p.t_film_k, p.gas_mass_kg, p.lat_deg, p.lon_deg, venting};
}

AscentSimulator::AscentSimulator(Balloon balloon, SimulationOptions options)
    : m_balloon(std::move(balloon)), m_options(std::move(options)) {
    if (!(m_options.abs_tol > 0.0) || !(m_options.rel_tol > 0.0))
        throw DataError("the integration tolerances must be positive");
    if (!(m_options.max_duration_s > 0.0)) throw DataError("the maximum flight duration must be positive");
    if (m_options.output_altitudes_m.empty() && !(m_options.output_dt_s > 0.0))
        throw DataError("the output time step must be positive");
    if (!std::is_sorted(m_options.output_altitudes_m.begin(), m_options.output_altitudes_m.end()))
        throw DataError("the output altitudes must be increasing");
}

BalloonState AscentSimulator::launch_state(const AtmosphereField& atmosphere, double launch_time_s) const {
    const Balloon& b = m_balloon;
    const AtmosphereSample air = atmosphere.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch_time_s);
    BalloonState s;
    s.altitude_m = b.launch_altitude_m;
    s.t_gas_k = air.temperature_k + m_options.initial_gas_superheat_k;
    s.t_film_k = air.temperature_k;
    s.gas_mass_kg = b.gas_mass_kg;
    s.lat_deg = b.launch_lat_deg;
    s.lon_deg = b.launch_lon_deg;
    const double vol = b.gas_mass_kg * b.gas.r_j_kg_k * s.t_gas_k / air.pressure_pa;
    if (vol >= b.design_volume_m3)
        throw DataError(fmt::format(
            "the balloon is full at launch: {:.0f} kg of gas fill {:.0f} m^3 at {:.1f} K and {:.0f} Pa, more than "
            "the design volume of {:.0f} m^3 (design_volume_m3)",
            b.gas_mass_kg, vol, s.t_gas_k, air.pressure_pa, b.design_volume_m3));
    return s;
}

PhysicalState AscentSimulator::rate(const AtmosphereField& atmosphere, double launch_time_s,
                                    const AtmosphereSample& surface, const PhysicalState& state, double time_s,
                                    bool venting, SunCache* sun) const {
    System system(m_balloon, m_options, atmosphere, launch_time_s, m_balloon.launch_altitude_m, surface);
    system.set_capped(venting);
    system.share_sun(sun);
    State x{};
    using I = std::size_t;
    static_assert(I{Z} == I{physical::altitude} && I{VZ} == I{physical::v_up} && I{TG} == I{physical::t_gas} &&
                  I{TF} == I{physical::t_film} && I{MG} == I{physical::gas_mass} && I{LAT} == I{physical::lat} &&
                  I{LON} == I{physical::lon});
    std::copy(state.begin(), state.end(), x.begin());
    State dxdt{};
    system(x, dxdt, time_s);
    PhysicalState out{};
    std::copy(dxdt.begin(), dxdt.begin() + physical::count, out.begin());
    return out;
}

Trajectory AscentSimulator::run(const AtmosphereField& atmosphere, double launch_time_s) const {
    return run_from(atmosphere, launch_time_s, launch_state(atmosphere, launch_time_s));
}

Trajectory AscentSimulator::run_from(const AtmosphereField& atmosphere, double launch_time_s, const BalloonState& start,
                                     const AtmosphereSample* surface_in) const {
    const Balloon& b = m_balloon;
    const SimulationOptions& o = m_options;
    const AtmosphereSample surface =
        surface_in != nullptr ? *surface_in
                              : atmosphere.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch_time_s);
    System system(b, o, atmosphere, launch_time_s, b.launch_altitude_m, surface);

    State x{};
    x[Z] = start.altitude_m;
    x[VZ] = start.v_up_m_s;
    x[TG] = start.t_gas_k;
    x[TF] = start.t_film_k;
    x[MG] = start.gas_mass_kg;
    x[LAT] = start.lat_deg;
    x[LON] = start.lon_deg;

    Trajectory traj;
    bool venting = start.venting;
    system.set_capped(start.venting);
    bool lifted = start.altitude_m > b.launch_altitude_m + 1.0;
    const bool by_altitude = !o.output_altitudes_m.empty();
    std::size_t next_alt = 0;
    if (by_altitude)
        while (next_alt < o.output_altitudes_m.size() && o.output_altitudes_m[next_alt] < start.altitude_m) ++next_alt;
    double next_time = start.time_s;
    const double t_end = o.max_duration_s;

    auto stepper = odeint::make_dense_output(o.abs_tol, o.rel_tol, o.max_step_s, odeint::runge_kutta_dopri5<State>());
    try {
        if (!by_altitude) {
            traj.points.push_back(system.point(x, start.time_s));
            next_time += o.output_dt_s;
        } else if (next_alt < o.output_altitudes_m.size() && o.output_altitudes_m[next_alt] == start.altitude_m) {
            traj.points.push_back(system.point(x, start.time_s));
            ++next_alt;
        }
        KinkSteps kinks(atmosphere.kinks(), launch_time_s);
        stepper.initialize(x, start.time_s, kinks.first(x, start.time_s, 0.5));
        State xs{};
        std::size_t n_short = 0;  // accepted steps in a row shorter than o.min_step_s
        while (true) {
            const auto [t0, t1_step] = stepper.do_step(std::ref(system));
            ++traj.n_steps;
            traj.shortest_step_s = traj.n_steps == 1 ? t1_step - t0 : std::min(traj.shortest_step_s, t1_step - t0);
            check_step(stepper.current_state(), t0, t1_step, traj.n_steps, n_short, o);
            State x0{};
            stepper.calc_state(t0, x0);
            // Envelope events: full (start venting) or slack again (stop venting). The step is cut at
            // the event and the integration restarted there, so no step straddles the switch.
            bool restart = false;
            double t1 = t1_step;
            {
                const State& xe = stepper.current_state();
                if (!system.is_capped() && system.overfull(xe, t1)) {
                    t1 = bisect(stepper, t0, t1,
                                [&](const State& s, double t) { return system.overfull(s, t) ? 1.0 : -1.0; });
                    restart = true;
                } else if (system.is_capped() && system.vent_rate(xe, t1) > 0.0) {
                    t1 = bisect(stepper, t0, t1, [&](const State& s, double t) { return system.vent_rate(s, t); });
                    restart = true;
                }
            }
            State x1{};
            stepper.calc_state(t1, x1);

            // Does the flight end in (t0, t1]?
            double t_stop = t1;
            bool stop = false;
            if (x1[Z] > b.launch_altitude_m + 1.0) lifted = true;
            if (o.to_altitude_m && x1[Z] >= *o.to_altitude_m) {
                t_stop = bisect(stepper, t0, t1, [&](const State& s, double) { return s[Z] - *o.to_altitude_m; });
                traj.reached_target = true;
                traj.stop_reason = fmt::format("reached the target altitude of {:.0f} m", *o.to_altitude_m);
                stop = true;
            } else if (venting && x1[VZ] <= o.float_speed_m_s) {
                t_stop =
                    x0[VZ] > o.float_speed_m_s
                        ? bisect(stepper, t0, t1, [&](const State& s, double) { return o.float_speed_m_s - s[VZ]; })
                        : t0;
                traj.reached_float = true;
                stop = true;
            } else if (lifted && x1[Z] < b.launch_altitude_m) {
                traj.stop_reason = "the balloon fell back to the launch altitude before reaching float";
                stop = true;
            } else if (t1 >= t_end) {
                traj.stop_reason = fmt::format("the balloon did not reach float within {:.1f} h (altitude {:.0f} m)",
                                               o.max_duration_s / 3600.0, x1[Z]);
                stop = true;
            }

            // Output inside (t0, t_stop].
            if (by_altitude) {
                while (next_alt < o.output_altitudes_m.size()) {
                    stepper.calc_state(t_stop, xs);
                    const double za = o.output_altitudes_m[next_alt];
                    if (xs[Z] < za) break;
                    const double ta = bisect(stepper, t0, t_stop, [&](const State& s, double) { return s[Z] - za; });
                    stepper.calc_state(ta, xs);
                    xs[Z] = za;
                    traj.points.push_back(system.point(xs, ta));
                    ++next_alt;
                }
                if (stop && o.output_stop_point && (traj.points.empty() || traj.points.back().time_s < t_stop)) {
                    stepper.calc_state(t_stop, xs);
                    traj.points.push_back(system.point(xs, t_stop));
                }
            } else {
                while (next_time <= t_stop) {
                    stepper.calc_state(next_time, xs);
                    traj.points.push_back(system.point(xs, next_time));
                    next_time += o.output_dt_s;
                }
                if (stop && (traj.points.empty() || traj.points.back().time_s < t_stop)) {
                    stepper.calc_state(t_stop, xs);
                    traj.points.push_back(system.point(xs, t_stop));
                }
            }
            if (stop) {
                if (traj.reached_float) {
                    stepper.calc_state(t_stop, xs);
                    traj.float_altitude_m = xs[Z];
                    traj.stop_reason = fmt::format("reached float at {:.0f} m", xs[Z]);
                }
                traj.complete = traj.reached_float || traj.reached_target;
                break;
            }
            if (restart) {
                if (!system.is_capped() && !venting) {
                    traj.venting_start_altitude_m = x1[Z];
                    traj.venting_start = system.point(x1, t1);
                }
                venting = true;
                system.set_capped(!system.is_capped());
                stepper.initialize(x1, t1, kinks.first(x1, t1, 0.5));
            } else if (const auto dt = kinks.next(stepper.previous_state(), t0, stepper.current_state(), t1,
                                                  stepper.current_time_step())) {
                const State xk = stepper.current_state();
                stepper.initialize(xk, t1, *dt);
            }
        }
    } catch (const DataError& e) {
        traj.complete = false;
        traj.stop_reason = fmt::format("the flight stopped early: {}", e.what());
    } catch (const odeint::odeint_error& e) {
        // 500 rejected steps in a row (Boost's failed_step_checker): the same collapse as above.
        traj.complete = false;
        traj.stop_reason = fmt::format(
            "the flight stopped early: the integrator could not find a step ({}) at "
            "altitude {:.0f} m; check the wind, temperature and pressure inputs",
            e.what(), stepper.current_state()[Z]);
    }
    // Only finite points leave the simulator: a point with a NaN or infinity ends the trajectory
    // before it (nothing downstream can use it, and no output file should show "nan").
    const auto bad =
        std::find_if(traj.points.begin(), traj.points.end(), [](const TrajectoryPoint& p) { return !all_finite(p); });
    if (bad != traj.points.end()) {
        const double t_bad = bad->time_s;
        traj.points.erase(bad, traj.points.end());
        traj.complete = traj.reached_float = traj.reached_target = false;
        traj.stop_reason = fmt::format("the flight stopped early: the state is not finite at t = {:.1f} s", t_bad);
    }
    return traj;
}

}  // namespace bdisp::model
