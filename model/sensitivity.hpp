#pragma once
// Sensitivities of the ascent rate to air pressure, air temperature and gas mass
// (docs/model.md, "Sensitivities"): analytic by the corrected Eqs. (11)-(14) below the tropopause
// and Eqs. (16)-(18) above it, and numeric by central differences of the simulator itself.

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"

#include <vector>

namespace bdisp::model {

/// The quantities Eq. (11) depends on, SI units.
struct SteadyAscentInputs {
    double pressure_pa = 0.0;  ///< p_air = p_gas
    double t_air_k = 0.0;
    double t_gas_k = 0.0;
    double gas_mass_kg = 0.0;         ///< M_gas
    double gross_mass_kg = 0.0;       ///< M_gross: everything but the gas
    double drag_coefficient = 0.0;    ///< C_D
    double geometric_factor_k = 0.0;  ///< k in A = k vol^(2/3)
    double r_gas_j_kg_k = 0.0;
    double r_air_j_kg_k = 0.0;
    double g_m_s2 = 0.0;
};

/// The inputs of Eq. (11) for `balloon` at a trajectory point.
SteadyAscentInputs steady_inputs(const Balloon& balloon, const TrajectoryPoint& p);

/// Eq. (11), exponent corrected: V_z^2 = C p^(-1/3) M^(-2/3) [sigma M T_gas - (M_gross + M) T_air],
/// C = 2 g R_air / (C_D k (R_gas T_gas)^(2/3)), sigma = R_gas/R_air. m^2/s^2; negative = sinking.
double eq11_vz_squared(const SteadyAscentInputs& in) noexcept;
/// sqrt of Eq. (11) (m/s), NaN where Eq. (11) is negative.
double eq11_ascent_rate_m_s(const SteadyAscentInputs& in) noexcept;

struct Sensitivity {
    double dvz_dp = 0.0;  ///< (m/s)/Pa
    double dvz_dt = 0.0;  ///< (m/s)/K
    double dvz_dm = 0.0;  ///< (m/s)/kg
};

/// Eqs. (12)-(14) at fixed T_gas, at the V_z of Eq. (11):
///   dVz/dT = -C p^(-1/3) M^(-2/3) (M_gross + M) / (2 Vz),   dVz/dp = -Vz / (6 p),
///   dVz/dM = C p^(-1/3) [(2/3) M_gross T_air M^(-5/3) + (1/3) M^(-2/3) (sigma T_gas - T_air)] / (2 Vz).
/// NaN where Eq. (11) gives no ascent.
Sensitivity eq12_14(const SteadyAscentInputs& in) noexcept;

/// The quantities of Eqs. (16)-(18) beyond Eq. (11)'s.
struct ThermalSteadyInputs {
    SteadyAscentInputs base;  ///< t_gas_k is not used: Eq. (16) gives it
    double h_w_k = 0.0;       ///< H = h_conv A_eff, W/K
    double t_film_k = 0.0;
    double cv_gas_j_kg_k = 0.0;
    double gamma_gas = 0.0;
};

/// K' = T_air R_air / (c_v g (gamma - 1)) of Eq. (16), K s^2/m (so that H K' is in kg m/s, like M V_z).
double eq16_k_prime(const ThermalSteadyInputs& in) noexcept;
/// Eq. (16): T_gas = H T_film K' / (M V_z + H K'), K.
double eq16_t_gas_k(const ThermalSteadyInputs& in, double vz_m_s) noexcept;
/// G(V_z, M) of Eq. (17) with its sign corrected (the rho_air term is subtracted):
///   G = A M^(-2/3) (B D)^(2/3) + A M^(1/3)/M_gross (B D)^(2/3) - A M^(1/3)/M_gross rho (B D)^(-1/3),
///   D = V_z M + H K', A = -2 M_gross g / (rho C_D k), B = p / (R_gas H T_film K').
double eq17_g(const ThermalSteadyInputs& in, double vz_m_s, double gas_mass_kg) noexcept;
/// dG/dV_z and dG/dM of Eq. (17), analytic.
double eq17_dg_dvz(const ThermalSteadyInputs& in, double vz_m_s, double gas_mass_kg) noexcept;
double eq17_dg_dm(const ThermalSteadyInputs& in, double vz_m_s, double gas_mass_kg) noexcept;
/// Eq. (18): dVz/dM = (dG/dM / (2 Vz)) / (1 - dG/dVz / (2 Vz)), at (vz, M).
double eq18_dvz_dm(const ThermalSteadyInputs& in, double vz_m_s) noexcept;

/// Analytic sensitivities along a trajectory: Eqs. (12)-(14) at and below `tropopause_m`,
/// Eqs. (12), (13) and (18) above it (Eq. 18 needs internal convection: with H = 0, e.g. thermal
/// mode off, Eq. 14 is kept). Evaluated at each point's simulated state, with V_z from Eq. (11).
std::vector<Sensitivity> analytic_sensitivities(const Balloon& balloon, const std::vector<TrajectoryPoint>& points,
                                                double tropopause_m);

/// Perturbation sizes of the numeric sensitivities.
struct NumericSteps {
    double dt_k = 0.5;       ///< temperature shift, K
    double dp_frac = 1e-3;   ///< relative pressure change
    double dm_frac = 5e-3;   ///< relative gas mass change
    double layer_m = 600.0;  ///< depth of the perturbed layer below each altitude (T and p)
};

/// Numeric sensitivities at the altitudes of `points` (an ascent of `simulator` in `atmosphere`):
/// T and p by central differences of V_z after flying through a layer `layer_m` deep just below
/// the altitude with the air temperature shifted by +-dt_k (pressure scaled by 1 +- dp_frac), the
/// simulator restarted from the nominal state at the bottom of the layer; M by central differences
/// of two complete ascents with M_gas (1 +- dm_frac), compared at the same altitude. Within
/// `layer_m` of the launch the layer starts at the launch (thinner). NaN where a perturbed run does
/// not reach the altitude.
std::vector<Sensitivity> numeric_sensitivities(const AscentSimulator& simulator, const AtmosphereField& atmosphere,
                                               double launch_time_s, const std::vector<TrajectoryPoint>& points,
                                               const NumericSteps& steps = {});

}  // namespace bdisp::model
