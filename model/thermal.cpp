#include "model/thermal.hpp"

#include "core/constants.hpp"

#include <algorithm>
#include <cmath>

namespace bdisp::model {
namespace {

constexpr double pr_air = 0.71;
constexpr double pr_helium = 0.68;

// Transmittance of the atmosphere to direct sunlight along air mass AM (Kreith & Kreider 1974,
// used by Farley 2005): tau = 0.5 (exp(-0.65 AM) + exp(-0.095 AM)),
// AM = (p/p0) (sqrt(1229 + (614 sin el)^2) - 614 sin el).
double solar_transmittance(double pressure_pa, double surface_pressure_pa, double sin_el) noexcept {
    const double s = 614.0 * std::max(sin_el, 0.0);
    const double air_mass = pressure_pa / surface_pressure_pa * (std::sqrt(1229.0 + s * s) - s);
    return 0.5 * (std::exp(-0.65 * air_mass) + std::exp(-0.095 * air_mass));
}

// Transmittance of the air below the balloon to upwelling infrared (Kreith & Kreider 1974, Farley
// 2005): 1.716 - 0.5 (exp(-0.65 p/p0) + exp(-0.095 p/p0)), clamped to [0, 1].
double earth_ir_transmittance(double pressure_pa, double surface_pressure_pa) noexcept {
    const double x = pressure_pa / surface_pressure_pa;
    return std::clamp(1.716 - 0.5 * (std::exp(-0.65 * x) + std::exp(-0.095 * x)), 0.0, 1.0);
}

// Effective absorptivity of a semi-transparent envelope counting the radiation that crosses the
// near side and is absorbed, after multiple internal reflections, by the far side:
// a_eff = a (1 + tau / (1 - r)), r = 1 - a - tau.
double effective_absorptivity(double a, double tau) noexcept {
    const double r = std::max(0.0, 1.0 - a - tau);
    return a * (1.0 + tau / (1.0 - r));
}

}  // namespace

double air_viscosity_pa_s(double t) noexcept { return 1.458e-6 * std::pow(t, 1.5) / (t + 110.4); }
double air_conductivity_w_m_k(double t) noexcept { return 0.0241 * std::pow(t / 273.15, 0.9); }
double helium_viscosity_pa_s(double t) noexcept { return 1.865e-5 * std::pow(t / 273.15, 0.7); }
double helium_conductivity_w_m_k(double t) noexcept { return 0.1422 * std::pow(t / 273.15, 0.7); }

double gravity_m_s2(double altitude_m) noexcept {
    constexpr double r = constants::earth_radius_geopotential_m;
    const double f = r / (r + altitude_m);
    return constants::g0_m_s2 * f * f;
}

double internal_convection_h_w_m2_k(double t_gas, double rho_gas, double delta_t, double g) noexcept {
    const double mu = helium_viscosity_pa_s(t_gas);
    const double k = helium_conductivity_w_m_k(t_gas);
    return 0.13 * k * std::cbrt(rho_gas * rho_gas * g * std::abs(delta_t) * pr_helium / (t_gas * mu * mu));
}

double external_convection_h_w_m2_k(const AtmosphereSample& air, double t_film, double d, double speed,
                                    double g) noexcept {
    const double mu = air_viscosity_pa_s(air.temperature_k);
    const double k = air_conductivity_w_m_k(air.temperature_k);
    const double rho = air.density_kg_m3;
    const double gr = g * rho * rho * std::abs(t_film - air.temperature_k) * d * d * d / (air.temperature_k * mu * mu);
    const double ra = gr * pr_air;
    const double nu_natural = ra < 1.5e8 ? 2.0 + 0.6 * std::pow(ra, 0.25) : 0.1 * std::pow(ra, 0.34);
    const double re = rho * std::abs(speed) * d / mu;
    const double nu_forced = 2.0 + 0.47 * std::sqrt(re) * std::cbrt(pr_air);
    return std::max(nu_natural, nu_forced) * k / d;
}

HeatFlows heat_flows(const Balloon& b, const ThermalInputs& in) noexcept {
    HeatFlows q;
    const double v23 = std::cbrt(in.volume_m3 * in.volume_m3);
    const double area = b.surface_factor * v23;
    const double projected = b.geometric_factor_k * v23;
    const double diameter = std::cbrt(6.0 * in.volume_m3 / constants::pi);
    const double g = gravity_m_s2(in.altitude_m);
    q.surface_m2 = area;

    // View factor of the Earth from a sphere at altitude h: (1 - sqrt(1 - (R/(R+h))^2)) / 2.
    constexpr double r_earth = constants::earth_radius_geopotential_m;
    const double ratio = r_earth / (r_earth + std::max(in.altitude_m, 0.0));
    const double vf_earth = 0.5 * (1.0 - std::sqrt(std::max(0.0, 1.0 - ratio * ratio)));
    // The sun is visible down to the dip of the horizon, acos(R/(R+h)).
    const double dip = std::acos(ratio);
    const double sin_el = std::sin(in.sun_elevation_rad);
    const double a_sun = effective_absorptivity(b.film.solar_absorptivity, b.film.solar_transmissivity);
    const double a_ir = effective_absorptivity(b.film.ir_emissivity, b.film.ir_transmissivity);
    const double sun_top = solar_constant_w_m2 * in.sun_distance_factor;
    if (in.sun_elevation_rad > -dip) {
        const double direct = sun_top * solar_transmittance(in.air.pressure_pa, in.surface_pressure_pa, sin_el);
        q.solar_w = a_sun * projected * direct;
    }
    if (sin_el > 0.0) {
        // Diffuse planetary albedo flux: albedo * I_sun * sin(el), the sunlight through the whole
        // column reflected back up (Farley 2005).
        const double at_ground = sun_top * solar_transmittance(in.surface_pressure_pa, in.surface_pressure_pa, sin_el);
        q.albedo_w = a_sun * area * vf_earth * b.ground_albedo_frac * at_ground * sin_el;
    }
    const double t_g = in.ground_temperature_k;
    const double earth_ir = b.ground_ir_emissivity * stefan_boltzmann_w_m2_k4 * t_g * t_g * t_g * t_g *
                            earth_ir_transmittance(in.air.pressure_pa, in.surface_pressure_pa);
    q.earth_ir_w = a_ir * area * vf_earth * earth_ir;
    // Downwelling sky infrared: an air column above the balloon radiating at the local air
    // temperature with emissivity 0.7 (p/p0)^0.3 (0.7 at the surface, a Brunt-type clear-sky value,
    // ~0.18 at 30 km): our approximation, see docs/model.md.
    const double t_a = in.air.temperature_k;
    const double eps_sky = 0.7 * std::pow(std::max(in.air.pressure_pa / in.surface_pressure_pa, 0.0), 0.3);
    q.sky_ir_w = a_ir * area * (1.0 - vf_earth) * eps_sky * stefan_boltzmann_w_m2_k4 * t_a * t_a * t_a * t_a;
    const double t_f = in.film_temperature_k;
    q.emitted_w = a_ir * area * stefan_boltzmann_w_m2_k4 * t_f * t_f * t_f * t_f;

    const double h_ext = external_convection_h_w_m2_k(in.air, t_f, diameter, in.relative_speed_m_s, g);
    q.external_convection_w = h_ext * area * (t_a - t_f);
    const double rho_gas = in.gas_pressure_pa / (b.gas.r_j_kg_k * in.gas_temperature_k);
    q.internal_h_w_m2_k = b.internal_convection_factor *
                          internal_convection_h_w_m2_k(in.gas_temperature_k, rho_gas, t_f - in.gas_temperature_k, g);
    q.internal_convection_w = q.internal_h_w_m2_k * area * (t_f - in.gas_temperature_k);
    return q;
}

}  // namespace bdisp::model
