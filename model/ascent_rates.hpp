#pragma once
// The balloon's right-hand side (docs/model.md; the simulator integrates it, model/ascent_simulator.cpp)
// as a template on the number type: double for the integration, model::Dual for its exact first
// derivatives (LinCov's Jacobian, docs/dispersion.md "The analytic Jacobian"). Both run the same
// formulas, so the derivatives are those of the very function the simulator integrates.

#include "core/constants.hpp"
#include "core/geodesy.hpp"
#include "model/ascent_simulator.hpp"
#include "model/dual.hpp"
#include "model/thermal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace bdisp::model::detail {

// Gas beyond the design volume leaves within this time constant (numerical drift only: the
// venting rate itself keeps vol = vol_max exactly; only when M > M_cap, below it the gas does not vent).
inline constexpr double vent_relax_s = 2.0;

/// What the right-hand side takes: the air at the balloon (errors included), the physical state,
/// the sun's elevation and distance factor, the ground of the radiative model.
template <class T>
struct RateInputs {
    BasicAtmosphereSample<T> air;
    T altitude_m = T(0.0), v_up_m_s = T(0.0), t_gas_k = T(0.0), t_film_k = T(0.0), gas_mass_kg = T(0.0),
      lat_deg = T(0.0), lon_deg = T(0.0);
    T sun_elevation_rad = T(0.0);
    /// sin(sun_elevation_rad) when known (BasicThermalInputs::sin_sun_elevation); NaN: computed.
    T sin_sun_elevation = T(std::numeric_limits<double>::quiet_NaN());
    double sun_distance_factor = 1.0;
    /// sin and cos of lat_deg when the caller has them (it shares them with the sun's elevation), for
    /// the double instantiation; NaN: computed here. Dual always takes them from lat_deg.
    double sin_lat = std::numeric_limits<double>::quiet_NaN(), cos_lat = std::numeric_limits<double>::quiet_NaN();
    T surface_pressure_pa = T(101325.0), ground_temperature_k = T(288.15);
    /// Thermal model off and venting only: dT_air/dz along the path, K/m (the gas follows the air).
    double air_dtdz_k_m = 0.0;
};

/// The rates (d/dt of the physical state) and what the bookkeeping needs.
template <class T>
struct Rates {
    T dz = T(0.0), dvz = T(0.0), dt_gas = T(0.0), dt_film = T(0.0), dm = T(0.0), dlat = T(0.0), dlon = T(0.0);
    T t_gas_k = T(0.0), t_film_k = T(0.0), volume_m3 = T(0.0), dp_dt = T(0.0), film_inflow_w = T(0.0);
    BasicHeatFlows<T> heat;
};

/// The WGS84 radii M(lat) = a (1 - e^2) / w^(3/2) and N(lat) = a / w^(1/2), w = 1 - e^2 sin^2(lat)
/// (core/geodesy.hpp), and cos(lat), with their derivatives per degree of latitude: dN/dlat = e^2 s c N / w,
/// dM/dlat = 3 e^2 s c M / w (times pi/180), from one sine and cosine (the Dual right-hand side; they
/// enter only dlat/dt and dlon/dt, through (M + z) and (N + z) cos lat).
struct WgsRadii {
    double meridional_m, prime_vertical_m, cos_lat;
    double dmeridional_m_per_deg, dprime_vertical_m_per_deg, dcos_lat_per_deg;
};
inline WgsRadii wgs84_radii(double lat_deg) {
    const double phi = lat_deg * constants::deg_to_rad, s = std::sin(phi), c = std::cos(phi);
    const double w = 1.0 - constants::wgs84_e2 * s * s;
    WgsRadii r;
    r.meridional_m = meridional_radius_of_sin_m(s);
    r.prime_vertical_m = prime_vertical_radius_of_sin_m(s);
    r.cos_lat = c;
    const double k = constants::wgs84_e2 * s * c / w * constants::deg_to_rad;
    r.dmeridional_m_per_deg = 3.0 * k * r.meridional_m;
    r.dprime_vertical_m_per_deg = k * r.prime_vertical_m;
    r.dcos_lat_per_deg = -s * constants::deg_to_rad;
    return r;
}

/// The right-hand side of the balloon in mode `thermal`, in venting mode when `capped`.
template <class T>
Rates<T> balloon_rates(const Balloon& b, ThermalMode thermal, bool capped, double launch_altitude_m,
                       const RateInputs<T>& in) {
    using bdisp::cube_root;
    using std::abs;
    using std::cos;
    const BasicAtmosphereSample<T>& air = in.air;
    const T& z = in.altitude_m;
    const T& vz = in.v_up_m_s;
    const T& m_gas = in.gas_mass_kg;
    const T g = gravity_m_s2(z);
    const bool thermal_off = thermal == ThermalMode::air;
    const T t_gas = thermal_off ? air.temperature_k : in.t_gas_k;
    const T t_film = thermal_off ? air.temperature_k : in.t_film_k;
    const double r_gas = b.gas.r_j_kg_k;
    const double cp_gas = b.gas.cp_j_kg_k();
    const double v_max = b.design_volume_m3;
    Rates<T> r;

    // Zero-pressure envelope: p_gas = p_air, vol = M R T / p up to the design volume.
    const T m_cap = air.pressure_pa * v_max / (r_gas * t_gas);
    const T vol = capped ? T(v_max) : m_gas * r_gas * t_gas / air.pressure_pa;
    const T rho_gas = air.pressure_pa / (r_gas * t_gas);
    const T cbrt_vol = cube_root(vol);  // one cube root for the heat balance's area and diameter and the drag's area

    if (!thermal_off) {
        BasicThermalInputs<T> ti;
        ti.altitude_m = z;
        ti.volume_m3 = vol;
        ti.cbrt_volume = cbrt_vol;
        ti.film_temperature_k = t_film;
        ti.gas_temperature_k = t_gas;
        ti.gas_pressure_pa = air.pressure_pa;
        ti.relative_speed_m_s = vz;
        ti.air = air;
        ti.sun_elevation_rad = in.sun_elevation_rad;
        ti.sin_sun_elevation = in.sin_sun_elevation;
        ti.sun_distance_factor = in.sun_distance_factor;
        ti.surface_pressure_pa = in.surface_pressure_pa;
        ti.ground_temperature_k = in.ground_temperature_k;
        r.heat = heat_flows(b, ti);
        if (thermal == ThermalMode::adiabatic) r.heat.internal_convection_w = T(0.0);
    }

    // Following the balloon, dp/dt = -rho_air g V_z (hydrostatic).
    const T dp_dt = -air.density_kg_m3 * g * vz;
    // Eq. (15), enthalpy form of the first law for the gas at p_gas = p_air:
    // M c_p dT = Q dt + vol dp, i.e. dT/dt = Q/(gamma c_v M) + dp/dt / (rho_gas c_p).
    T dt_gas = T(0.0);
    T dt_film = T(0.0);
    T film_inflow_w = T(0.0);  // enthalpy the film brings into (or takes out of) the bubble
    if (!thermal_off) {
        dt_gas = r.heat.internal_convection_w / (cp_gas * m_gas) + dp_dt / (rho_gas * cp_gas);
        // Only the film of the inflated bubble exchanges heat with the gas (Farley 2005's "mass
        // of film material in the inflated bubble"; Dwyer 1985 on the common error of using the
        // whole film): m_b = m_film (vol/vol_max)^(2/3), the bubble's share of the area. As the
        // bubble grows, film joins it from the slack tail at the air temperature:
        // d(m_b c T_f)/dt = Q + c (dm_b/dt) T_air (growing), c (dm_b/dt) T_f (shrinking).
        const double c_film = b.film.specific_heat_j_kg_k;
        const T share_raw = vol / b.design_volume_m3;
        const T share = share_raw < 1.0 ? share_raw : T(1.0);  // std::min(1, share): bubble_film_mass_kg
        const T m_bubble = b.film_mass_kg * cube_root(share * share);
        const T dvol_dt = capped ? T(0.0) : vol * (dt_gas / t_gas - dp_dt / air.pressure_pa);  // M fixed
        const T dm_bubble = (2.0 / 3.0) * m_bubble * dvol_dt / vol;
        film_inflow_w = c_film * dm_bubble * (dm_bubble > 0.0 ? air.temperature_k : t_film);
        dt_film = (r.heat.film_net_w() + film_inflow_w - c_film * dm_bubble * t_film) / (m_bubble * c_film);
    } else if (capped) {
        // T_gas = T_air(z): its rate along the path, for the venting rate below.
        dt_gas = in.air_dtdz_k_m * vz;
    }

    // Vertical motion: (M_gross + M_gas + C_a rho vol) dV_z/dt = rho vol g - (M_gross + M_gas) g
    //                  - 1/2 rho C_D k vol^(2/3) |V_z| V_z.
    const T m_total = b.gross_mass_kg() + m_gas;
    const T m_eff = m_total + b.added_mass_coefficient * air.density_kg_m3 * vol;
    const T area = b.geometric_factor_k * cbrt_vol * cbrt_vol;
    const T force =
        (air.density_kg_m3 * vol - m_total) * g - 0.5 * air.density_kg_m3 * b.drag_coefficient * area * abs(vz) * vz;
    T dz = vz;
    T dvz = force / m_eff;
    if (z <= launch_altitude_m && vz <= 0.0 && force <= 0.0) {  // resting on the ground
        dz = T(0.0);
        dvz = T(0.0);
    }

    // Venting: at the cap, M = p vol_max / (R T_gas) is what stays inside.
    T dm = T(0.0);
    if (capped) {
        // d/dt [p vol_max / (R T_gas)]; the relaxation only removes integration drift.
        const T excess = m_gas - m_cap;
        T vented = 0.0 < excess ? excess : T(0.0);
        // Linearised, the relaxation is taken on its venting side whatever the sign of the nominal's
        // integration drift (M - M_cap ~ 1e-7 kg either way): a perturbed balloon in this mode with more
        // gas than fills the envelope vents it; one with less has left the mode (the event, not this
        // mode's Jacobian).
        if constexpr (!std::is_same_v<T, double>) vented.d = excess.d;
        dm = m_cap * (dp_dt / air.pressure_pa - dt_gas / t_gas) - vented / vent_relax_s;
    }

    // Eq. (1) with the WGS84 radii at the balloon's altitude.
    // The double path from the caller's sin and cos of the latitude when given (the same values).
    T rm, rn;
    if constexpr (std::is_same_v<T, double>) {
        if (!std::isnan(in.sin_lat)) {
            rm = meridional_radius_of_sin_m(in.sin_lat) + z;
            rn = (prime_vertical_radius_of_sin_m(in.sin_lat) + z) * in.cos_lat;
        } else {
            rm = meridional_radius_m(in.lat_deg) + z;
            rn = (prime_vertical_radius_m(in.lat_deg) + z) * cos(in.lat_deg * constants::deg_to_rad);
        }
    } else {
        const WgsRadii radii = wgs84_radii(value_of(in.lat_deg));
        rm = chain(in.lat_deg, radii.meridional_m, radii.dmeridional_m_per_deg) + z;
        rn = (chain(in.lat_deg, radii.prime_vertical_m, radii.dprime_vertical_m_per_deg) + z) *
             chain(in.lat_deg, radii.cos_lat, radii.dcos_lat_per_deg);
    }
    r.dz = dz;
    r.dvz = dvz;
    r.dt_gas = dt_gas;
    r.dt_film = dt_film;
    r.dm = dm;
    r.dlat = air.v_m_s / rm / constants::deg_to_rad;
    r.dlon = air.u_m_s / rn / constants::deg_to_rad;
    r.t_gas_k = t_gas;
    r.t_film_k = t_film;
    r.volume_m3 = vol;
    r.dp_dt = dp_dt;
    r.film_inflow_w = film_inflow_w;
    return r;
}

}  // namespace bdisp::model::detail
