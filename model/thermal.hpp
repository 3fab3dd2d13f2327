#pragma once
// Heat flows of the balloon film and lift gas (docs/model.md, "Thermal model"): direct solar,
// albedo, infrared from Earth and sky, film emission, external natural/forced convection, internal
// natural convection between film and gas. After Farley (2005, BalloonAscent) and Kreith & Kreider
// (1974); each correlation is cited at its function.

#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"

namespace bdisp::model {

inline constexpr double stefan_boltzmann_w_m2_k4 = 5.670374419e-8;
inline constexpr double solar_constant_w_m2 = 1361.0;  ///< Kopp & Lean (2011)

/// Dynamic viscosity of air by Sutherland's law, Pa s (USSA 1976: beta 1.458e-6, S 110.4 K).
double air_viscosity_pa_s(double temperature_k) noexcept;
/// Thermal conductivity of air, W/(m K): 0.0241 (T/273.15)^0.9.
double air_conductivity_w_m_k(double temperature_k) noexcept;
/// Helium viscosity, Pa s: 1.865e-5 (T/273.15)^0.7.
double helium_viscosity_pa_s(double temperature_k) noexcept;
/// Helium conductivity, W/(m K): 0.1422 (T/273.15)^0.7.
double helium_conductivity_w_m_k(double temperature_k) noexcept;

/// The environment and state the heat flows depend on.
struct ThermalInputs {
    double altitude_m = 0.0;
    double volume_m3 = 0.0;
    double film_temperature_k = 0.0;
    double gas_temperature_k = 0.0;
    double gas_pressure_pa = 0.0;     ///< = p_air (zero-pressure)
    double relative_speed_m_s = 0.0;  ///< |V_z| (the balloon drifts with the horizontal wind)
    AtmosphereSample air;
    double sun_elevation_rad = 0.0;
    double sun_distance_factor = 1.0;
    double surface_pressure_pa = 101325.0;
    double ground_temperature_k = 288.15;
};

/// Heat flows in W; positive values heat the film (radiation, external convection) or the gas
/// (internal convection).
struct HeatFlows {
    double solar_w = 0.0;                ///< direct sun absorbed by the film
    double albedo_w = 0.0;               ///< sunlight reflected by the Earth, absorbed
    double earth_ir_w = 0.0;             ///< upwelling infrared absorbed
    double sky_ir_w = 0.0;               ///< downwelling infrared absorbed
    double emitted_w = 0.0;              ///< film emission (a loss: subtract it)
    double external_convection_w = 0.0;  ///< air to film
    double internal_convection_w = 0.0;  ///< film to gas (Q_IntConv of Eq. 15)
    double internal_h_w_m2_k = 0.0;      ///< internal convection coefficient h
    double surface_m2 = 0.0;             ///< film area A_eff
    /// Net heating of the film, W.
    double film_net_w() const noexcept {
        return solar_w + albedo_w + earth_ir_w + sky_ir_w - emitted_w + external_convection_w - internal_convection_w;
    }
};

/// All heat flows for `balloon` in state `in`.
HeatFlows heat_flows(const Balloon& balloon, const ThermalInputs& in) noexcept;

/// Internal natural-convection coefficient, W/(m^2 K) (Carlson & Horn 1983 as implemented by
/// EarthSHAB): h = 0.13 k (rho^2 g |dT| Pr / (T mu^2))^(1/3), gas properties at T_gas.
double internal_convection_h_w_m2_k(double gas_temperature_k, double gas_density_kg_m3, double delta_t_k,
                                    double g_m_s2) noexcept;

/// External convection coefficient, W/(m^2 K), the larger of natural (Nu = 2 + 0.6 Ra^0.25 for
/// Ra < 1.5e8, else 0.1 Ra^0.34) and forced (Nu = 2 + 0.47 Re^0.5 Pr^(1/3)) on diameter D.
double external_convection_h_w_m2_k(const AtmosphereSample& air, double film_temperature_k, double diameter_m,
                                    double relative_speed_m_s, double g_m_s2) noexcept;

/// Gravity at geometric altitude h, m/s^2: g0 (R/(R+h))^2 with the USSA 1976 radius.
double gravity_m_s2(double altitude_m) noexcept;

}  // namespace bdisp::model
