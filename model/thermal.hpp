#pragma once
// Heat flows of the balloon film and lift gas (docs/model.md, "Thermal model"): direct solar,
// albedo, infrared from Earth and sky, film emission, external natural/forced convection, internal
// natural convection between film and gas. After Farley (2005, BalloonAscent) and Kreith & Kreider
// (1974); each correlation is cited at its function.
//
// Each function is a template on the number type T: double for the simulator, model::Dual
// (model/dual.hpp) for the exact derivatives of the same formulas that LinCov's Jacobian takes
// (docs/dispersion.md, "The analytic Jacobian"). Unqualified math calls with `using std::...` pick
// std:: for double and the Dual overloads by argument-dependent lookup; the cube root likewise with
// `using bdisp::cube_root` (core/cube_root.hpp: an inline cube root within 1 ulp, docs/model.md).

#include "core/constants.hpp"
#include "core/cube_root.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace bdisp::model {

inline constexpr double stefan_boltzmann_w_m2_k4 = 5.670374419e-8;
inline constexpr double solar_constant_w_m2 = 1361.0;  ///< Kopp & Lean (2011)

/// The larger of a and b (std::max's rule: a unless a < b), for double and Dual alike.
template <class T>
T larger(const T& a, const T& b) {
    return a < b ? b : a;
}

/// Dynamic viscosity of air by Sutherland's law, Pa s (USSA 1976: beta 1.458e-6, S 110.4 K).
template <class T>
T air_viscosity_pa_s(const T& t) noexcept {
    using std::sqrt;
    return 1.458e-6 * t * sqrt(t) / (t + 110.4);  // T^1.5 as T sqrt(T): no pow
}
/// The power law c (T/273.15)^e of the gas properties below, in SI units.
template <class T>
T power_law_of_temperature(const T& t, double c, double e) noexcept {
    using std::pow;
    return c * pow(t / 273.15, e);
}
/// Thermal conductivity of air, W/(m K): 0.0241 (T/273.15)^0.9.
template <class T>
T air_conductivity_w_m_k(const T& t) noexcept {
    return power_law_of_temperature(t, 0.0241, 0.9);
}
/// Helium viscosity, Pa s: 1.865e-5 (T/273.15)^0.7.
template <class T>
T helium_viscosity_pa_s(const T& t) noexcept {
    return power_law_of_temperature(t, 1.865e-5, 0.7);
}
/// Helium conductivity, W/(m K): 0.1422 (T/273.15)^0.7.
template <class T>
T helium_conductivity_w_m_k(const T& t) noexcept {
    return power_law_of_temperature(t, 0.1422, 0.7);
}

/// Gravity at geometric altitude h, m/s^2: g0 (R/(R+h))^2 with the USSA 1976 radius.
template <class T>
T gravity_m_s2(const T& altitude_m) noexcept {
    constexpr double r = constants::earth_radius_geopotential_m;
    const T f = r / (r + altitude_m);
    return constants::g0_m_s2 * f * f;
}

/// The environment and state the heat flows depend on.
template <class T>
struct BasicThermalInputs {
    T altitude_m = T(0.0);
    T volume_m3 = T(0.0);
    /// cbrt(volume_m3) when the caller has it (the right-hand side's drag takes the same); NaN: computed.
    T cbrt_volume = T(std::numeric_limits<double>::quiet_NaN());
    T film_temperature_k = T(0.0);
    T gas_temperature_k = T(0.0);
    T gas_pressure_pa = T(0.0);     ///< = p_air (zero-pressure)
    T relative_speed_m_s = T(0.0);  ///< |V_z| (the balloon drifts with the horizontal wind)
    BasicAtmosphereSample<T> air;
    T sun_elevation_rad = T(0.0);
    /// sin(sun_elevation_rad) when the caller has it (the sun's position gives it before its asin; for
    /// Dual with its gradient, SunCache::with_gradient); NaN: taken from sun_elevation_rad.
    T sin_sun_elevation = T(std::numeric_limits<double>::quiet_NaN());
    double sun_distance_factor = 1.0;
    T surface_pressure_pa = T(101325.0);
    T ground_temperature_k = T(288.15);
};
using ThermalInputs = BasicThermalInputs<double>;

/// Heat flows in W; positive values heat the film (radiation, external convection) or the gas
/// (internal convection).
template <class T>
struct BasicHeatFlows {
    T solar_w = T(0.0);                ///< direct sun absorbed by the film
    T albedo_w = T(0.0);               ///< sunlight reflected by the Earth, absorbed
    T earth_ir_w = T(0.0);             ///< upwelling infrared absorbed
    T sky_ir_w = T(0.0);               ///< downwelling infrared absorbed
    T emitted_w = T(0.0);              ///< film emission (a loss: subtract it)
    T external_convection_w = T(0.0);  ///< air to film
    T internal_convection_w = T(0.0);  ///< film to gas (Q_IntConv of Eq. 15)
    T internal_h_w_m2_k = T(0.0);      ///< internal convection coefficient h
    T surface_m2 = T(0.0);             ///< film area A_eff
    /// Net heating of the film, W.
    T film_net_w() const noexcept {
        return solar_w + albedo_w + earth_ir_w + sky_ir_w - emitted_w + external_convection_w - internal_convection_w;
    }
};
using HeatFlows = BasicHeatFlows<double>;

/// Internal natural-convection coefficient, W/(m^2 K) (Carlson & Horn 1983 as implemented by
/// EarthSHAB): h = 0.13 k (rho^2 g |dT| Pr / (T mu^2))^(1/3), gas properties at T_gas.
template <class T>
T internal_convection_h_w_m2_k(const T& t_gas, const T& rho_gas, const T& delta_t, const T& g) noexcept {
    using bdisp::cube_root;
    using std::abs;
    using std::pow;
    constexpr double pr_helium = 0.68;
    // helium_viscosity_pa_s and helium_conductivity_w_m_k share (T/273.15)^0.7: one pow for both.
    const T power = pow(t_gas / 273.15, 0.7);
    const T mu = 1.865e-5 * power;
    const T k = 0.1422 * power;
    return 0.13 * k * cube_root(rho_gas * rho_gas * g * abs(delta_t) * pr_helium / (t_gas * mu * mu));
}

/// External convection coefficient, W/(m^2 K), the larger of natural (Nu = 2 + 0.6 Ra^0.25 for
/// Ra < 1.5e8, else 0.1 Ra^0.34) and forced (Nu = 2 + 0.47 Re^0.5 Pr^(1/3)) on diameter D.
template <class T>
T external_convection_h_w_m2_k(const BasicAtmosphereSample<T>& air, const T& t_film, const T& d,
                               const T& relative_speed_m_s, const T& g) noexcept {
    using std::abs;
    using std::pow;
    using std::sqrt;
    constexpr double pr_air = 0.71;
    const T mu = air_viscosity_pa_s(air.temperature_k);
    const T k = air_conductivity_w_m_k(air.temperature_k);
    const T& rho = air.density_kg_m3;
    const T gr = g * rho * rho * abs(t_film - air.temperature_k) * d * d * d / (air.temperature_k * mu * mu);
    const T ra = gr * pr_air;
    const T nu_natural = ra < 1.5e8 ? 2.0 + 0.6 * sqrt(sqrt(ra)) : 0.1 * pow(ra, 0.34);  // Ra^0.25 by two sqrt
    const T re = rho * abs(relative_speed_m_s) * d / mu;
    const T nu_forced = 2.0 + 0.47 * sqrt(re) * std::cbrt(pr_air);
    return larger(nu_natural, nu_forced) * k / d;
}

namespace detail {

// Transmittance of the atmosphere to direct sunlight along air mass AM (Kreith & Kreider 1974,
// used by Farley 2005): tau = 0.5 (exp(-0.65 AM) + exp(-0.095 AM)),
// AM = (p/p0) (sqrt(1229 + (614 sin el)^2) - 614 sin el).
template <class T>
T solar_transmittance(const T& pressure_pa, const T& surface_pressure_pa, const T& sin_el) noexcept {
    using std::exp;
    using std::sqrt;
    const T s = 614.0 * larger(sin_el, T(0.0));
    const T air_mass = pressure_pa / surface_pressure_pa * (sqrt(1229.0 + s * s) - s);
    return 0.5 * (exp(-0.65 * air_mass) + exp(-0.095 * air_mass));
}

// Transmittance of the air below the balloon to upwelling infrared (Kreith & Kreider 1974, Farley
// 2005): 1.716 - 0.5 (exp(-0.65 p/p0) + exp(-0.095 p/p0)), clamped to [0, 1].
template <class T>
T earth_ir_transmittance(const T& pressure_pa, const T& surface_pressure_pa) noexcept {
    using std::exp;
    const T x = pressure_pa / surface_pressure_pa;
    const T t = 1.716 - 0.5 * (exp(-0.65 * x) + exp(-0.095 * x));
    return t < 0.0 ? T(0.0) : (1.0 < t ? T(1.0) : t);
}

// Effective absorptivity of a semi-transparent envelope counting the radiation that crosses the
// near side and is absorbed, after multiple internal reflections, by the far side:
// a_eff = a (1 + tau / (1 - r)), r = 1 - a - tau.
inline double effective_absorptivity(double a, double tau) noexcept {
    const double r = std::max(0.0, 1.0 - a - tau);
    return a * (1.0 + tau / (1.0 - r));
}

}  // namespace detail

/// All heat flows for `balloon` in state `in`.
template <class T>
BasicHeatFlows<T> heat_flows(const Balloon& b, const BasicThermalInputs<T>& in) noexcept {
    using bdisp::cube_root;
    using std::pow;
    using std::sin;
    using std::sqrt;
    BasicHeatFlows<T> q;
    // One cube root for vol^(2/3) and the diameter (6 vol / pi)^(1/3).
    const T cbrt_volume = std::isnan(value_of(in.cbrt_volume)) ? T(cube_root(in.volume_m3)) : in.cbrt_volume;
    const T v23 = cbrt_volume * cbrt_volume;
    const T area = b.surface_factor * v23;
    const T projected = b.geometric_factor_k * v23;
    constexpr double cbrt_6_over_pi = 1.2407009817988000333;  // (6/pi)^(1/3)
    const T diameter = cbrt_6_over_pi * cbrt_volume;
    const T g = gravity_m_s2(in.altitude_m);
    q.surface_m2 = area;

    // View factor of the Earth from a sphere at altitude h: (1 - sqrt(1 - (R/(R+h))^2)) / 2.
    constexpr double r_earth = constants::earth_radius_geopotential_m;
    const T ratio = r_earth / (r_earth + larger(in.altitude_m, T(0.0)));
    const T sin_dip = sqrt(larger(T(0.0), 1.0 - ratio * ratio));
    const T vf_earth = 0.5 * (1.0 - sin_dip);
    const T sin_el = std::isnan(value_of(in.sin_sun_elevation)) ? T(sin(in.sun_elevation_rad)) : in.sin_sun_elevation;
    const double a_sun = detail::effective_absorptivity(b.film.solar_absorptivity, b.film.solar_transmissivity);
    const double a_ir = detail::effective_absorptivity(b.film.ir_emissivity, b.film.ir_transmissivity);
    const double sun_top = solar_constant_w_m2 * in.sun_distance_factor;
    // The sun is visible down to the dip of the horizon, acos(R/(R+h)) (a switch: its value only):
    // el > -dip, i.e. sin(el) > -sin(dip) = -sqrt(1 - (R/(R+h))^2), both angles in [-pi/2, pi/2].
    if (value_of(sin_el) > -value_of(sin_dip)) {
        const T direct = sun_top * detail::solar_transmittance(in.air.pressure_pa, in.surface_pressure_pa, sin_el);
        q.solar_w = a_sun * projected * direct;
    }
    if (sin_el > 0.0) {
        // Diffuse planetary albedo flux: albedo * I_sun * sin(el), the sunlight through the whole
        // column reflected back up (Farley 2005).
        const T at_ground =
            sun_top * detail::solar_transmittance(in.surface_pressure_pa, in.surface_pressure_pa, sin_el);
        q.albedo_w = a_sun * area * vf_earth * b.ground_albedo_frac * at_ground * sin_el;
    }
    const T& t_g = in.ground_temperature_k;
    const T earth_ir = b.ground_ir_emissivity * stefan_boltzmann_w_m2_k4 * t_g * t_g * t_g * t_g *
                       detail::earth_ir_transmittance(in.air.pressure_pa, in.surface_pressure_pa);
    q.earth_ir_w = a_ir * area * vf_earth * earth_ir;
    // Downwelling sky infrared: an air column above the balloon radiating at the local air
    // temperature with emissivity 0.7 (p/p0)^0.3 (0.7 at the surface, a Brunt-type clear-sky value,
    // ~0.18 at 30 km): our approximation, see docs/model.md.
    const T& t_a = in.air.temperature_k;
    const T eps_sky = 0.7 * pow(larger(in.air.pressure_pa / in.surface_pressure_pa, T(0.0)), 0.3);
    q.sky_ir_w = a_ir * area * (1.0 - vf_earth) * eps_sky * stefan_boltzmann_w_m2_k4 * t_a * t_a * t_a * t_a;
    const T& t_f = in.film_temperature_k;
    q.emitted_w = a_ir * area * stefan_boltzmann_w_m2_k4 * t_f * t_f * t_f * t_f;

    const T h_ext = external_convection_h_w_m2_k(in.air, t_f, diameter, in.relative_speed_m_s, g);
    q.external_convection_w = h_ext * area * (t_a - t_f);
    const T rho_gas = in.gas_pressure_pa / (b.gas.r_j_kg_k * in.gas_temperature_k);
    q.internal_h_w_m2_k = b.internal_convection_factor *
                          internal_convection_h_w_m2_k(in.gas_temperature_k, rho_gas, t_f - in.gas_temperature_k, g);
    q.internal_convection_w = q.internal_h_w_m2_k * area * (t_f - in.gas_temperature_k);
    return q;
}

}  // namespace bdisp::model
