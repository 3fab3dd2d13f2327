#include "model/sensitivity.hpp"

#include "core/constants.hpp"
#include "model/thermal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace bdisp::model {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// C = 2 g R_air / (C_D k (R_gas T_gas)^(2/3)) of the corrected Eq. (11).
double eq11_c(const SteadyAscentInputs& in) noexcept {
    const double rt = in.r_gas_j_kg_k * in.t_gas_k;
    return 2.0 * in.g_m_s2 * in.r_air_j_kg_k / (in.drag_coefficient * in.geometric_factor_k * std::cbrt(rt * rt));
}

}  // namespace

SteadyAscentInputs steady_inputs(const Balloon& b, const TrajectoryPoint& p) {
    SteadyAscentInputs in;
    in.pressure_pa = p.p_air_pa;
    in.t_air_k = p.t_air_k;
    in.t_gas_k = p.t_gas_k;
    in.gas_mass_kg = p.gas_mass_kg;
    in.gross_mass_kg = b.gross_mass_kg();
    in.drag_coefficient = b.drag_coefficient;
    in.geometric_factor_k = b.geometric_factor_k;
    in.r_gas_j_kg_k = b.gas.r_j_kg_k;
    in.r_air_j_kg_k = constants::r_air_j_kg_k;
    in.g_m_s2 = gravity_m_s2(p.altitude_m);
    return in;
}

double eq11_vz_squared(const SteadyAscentInputs& in) noexcept {
    const double sigma = in.r_gas_j_kg_k / in.r_air_j_kg_k;
    const double m = in.gas_mass_kg;
    return eq11_c(in) / std::cbrt(in.pressure_pa) / std::cbrt(m * m) *
           (sigma * m * in.t_gas_k - (in.gross_mass_kg + m) * in.t_air_k);
}

double eq11_ascent_rate_m_s(const SteadyAscentInputs& in) noexcept {
    const double v2 = eq11_vz_squared(in);
    return v2 > 0.0 ? std::sqrt(v2) : nan;
}

Sensitivity eq12_14(const SteadyAscentInputs& in) noexcept {
    const double vz = eq11_ascent_rate_m_s(in);
    if (!(vz > 0.0)) return {nan, nan, nan};
    const double sigma = in.r_gas_j_kg_k / in.r_air_j_kg_k;
    const double m = in.gas_mass_kg;
    const double c = eq11_c(in) / std::cbrt(in.pressure_pa);
    const double m23 = std::cbrt(m * m);
    Sensitivity s;
    s.dvz_dt = -c / m23 * (in.gross_mass_kg + m) / (2.0 * vz);  // Eq. (12)
    s.dvz_dp = -vz / (6.0 * in.pressure_pa);                    // Eq. (13)
    s.dvz_dm = c *
               ((2.0 / 3.0) * in.gross_mass_kg * in.t_air_k / (m23 * m) +  // Eq. (14)
                (sigma * in.t_gas_k - in.t_air_k) / (3.0 * m23)) /
               (2.0 * vz);
    return s;
}

double eq16_k_prime(const ThermalSteadyInputs& in) noexcept {
    return in.base.t_air_k * in.base.r_air_j_kg_k / (in.cv_gas_j_kg_k * in.base.g_m_s2 * (in.gamma_gas - 1.0));
}

double eq16_t_gas_k(const ThermalSteadyInputs& in, double vz) noexcept {
    const double hk = in.h_w_k * eq16_k_prime(in);
    return hk * in.t_film_k / (in.base.gas_mass_kg * vz + hk);
}

namespace {

struct Eq17Terms {
    double a, b, d, mg, rho;
};

Eq17Terms eq17_terms(const ThermalSteadyInputs& in, double vz, double m) noexcept {
    const SteadyAscentInputs& s = in.base;
    const double rho = s.pressure_pa / (s.r_air_j_kg_k * s.t_air_k);
    const double kp = eq16_k_prime(in);
    Eq17Terms t;
    t.rho = rho;
    t.mg = s.gross_mass_kg;
    t.a = -2.0 * s.gross_mass_kg * s.g_m_s2 / (rho * s.drag_coefficient * s.geometric_factor_k);
    t.b = s.pressure_pa / (s.r_gas_j_kg_k * in.h_w_k * in.t_film_k * kp);
    t.d = vz * m + in.h_w_k * kp;
    return t;
}

}  // namespace

// With vol = M / (B D) (Eq. 16 in vol = M R_gas T_gas / p), Eq. (11) reads
// V^2 = (A/M_gross) [(M_gross + M) vol^(-2/3) - rho vol^(1/3)], which is G below.
double eq17_g(const ThermalSteadyInputs& in, double vz, double m) noexcept {
    const Eq17Terms t = eq17_terms(in, vz, m);
    const double bd = t.b * t.d;
    const double bd13 = std::cbrt(bd);
    return t.a / t.mg * ((t.mg + m) / std::cbrt(m * m) * bd13 * bd13 - t.rho * std::cbrt(m) / bd13);
}

double eq17_dg_dvz(const ThermalSteadyInputs& in, double vz, double m) noexcept {
    // dD/dV = M.
    const Eq17Terms t = eq17_terms(in, vz, m);
    const double bd = t.b * t.d;
    const double bd13 = std::cbrt(bd);
    const double term1 = (t.mg + m) / std::cbrt(m * m) * (2.0 / 3.0) * t.b / bd13 * m;
    const double term2 = t.rho * std::cbrt(m) * (1.0 / 3.0) * t.b / (bd13 * bd) * m;
    return t.a / t.mg * (term1 + term2);
}

double eq17_dg_dm(const ThermalSteadyInputs& in, double vz, double m) noexcept {
    // dD/dM = V.
    const Eq17Terms t = eq17_terms(in, vz, m);
    const double bd = t.b * t.d;
    const double bd13 = std::cbrt(bd);
    const double m13 = std::cbrt(m);
    const double m23 = m13 * m13;
    const double explicit1 = (1.0 / m23 - (2.0 / 3.0) * (t.mg + m) / (m23 * m)) * bd13 * bd13;
    const double through_d1 = (t.mg + m) / m23 * (2.0 / 3.0) * t.b / bd13 * vz;
    const double explicit2 = -t.rho * (1.0 / 3.0) / m23 / bd13;
    const double through_d2 = t.rho * m13 * (1.0 / 3.0) * t.b / (bd13 * bd) * vz;
    return t.a / t.mg * (explicit1 + through_d1 + explicit2 + through_d2);
}

double eq18_dvz_dm(const ThermalSteadyInputs& in, double vz) noexcept {
    const double m = in.base.gas_mass_kg;
    const double two_v = 2.0 * vz;
    return (eq17_dg_dm(in, vz, m) / two_v) / (1.0 - eq17_dg_dvz(in, vz, m) / two_v);
}

std::vector<Sensitivity> analytic_sensitivities(const Balloon& balloon, const std::vector<TrajectoryPoint>& points,
                                                double tropopause_m) {
    std::vector<Sensitivity> out;
    out.reserve(points.size());
    for (const auto& p : points) {
        const SteadyAscentInputs in = steady_inputs(balloon, p);
        Sensitivity s = eq12_14(in);
        const double h_w_k = p.internal_h_w_m2_k * p.surface_m2;
        if (p.altitude_m > tropopause_m && h_w_k > 0.0 && std::isfinite(s.dvz_dm)) {
            ThermalSteadyInputs t;
            t.base = in;
            t.h_w_k = h_w_k;
            t.t_film_k = p.t_film_k;
            t.cv_gas_j_kg_k = balloon.gas.cv_j_kg_k;
            t.gamma_gas = balloon.gas.gamma();
            s.dvz_dm = eq18_dvz_dm(t, eq11_ascent_rate_m_s(in));
        }
        out.push_back(s);
    }
    return out;
}

std::vector<Sensitivity> numeric_sensitivities(const AscentSimulator& simulator, const AtmosphereField& atmosphere,
                                               double launch_time_s, const std::vector<TrajectoryPoint>& points,
                                               const NumericSteps& steps) {
    const Balloon& b = simulator.balloon();
    std::vector<Sensitivity> out(points.size(), Sensitivity{nan, nan, nan});
    if (points.empty()) return out;

    // Altitudes to compare at: each point's, where the nominal flight is still climbing.
    std::vector<double> altitudes;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (points[i].v_up_m_s > 0.0 && (altitudes.empty() || points[i].altitude_m > altitudes.back()))
            altitudes.push_back(points[i].altitude_m);
    auto vz_at = [](const Trajectory& t) {
        std::map<double, double> m;
        for (const auto& p : t.points) m[p.altitude_m] = p.v_up_m_s;
        return m;
    };

    // Gas mass: two whole ascents.
    SimulationOptions by_alt = simulator.options();
    by_alt.output_altitudes_m = altitudes;
    by_alt.to_altitude_m.reset();
    by_alt.output_stop_point = false;
    std::map<double, double> vz_m[2];
    for (int k = 0; k < 2; ++k) {
        Balloon pb = b;
        pb.gas_mass_kg *= 1.0 + (k == 0 ? steps.dm_frac : -steps.dm_frac);
        const AscentSimulator sim(pb, by_alt);
        vz_m[k] = vz_at(sim.run(atmosphere, launch_time_s));
    }

    // T and p: restarts at the bottom of a layer below each altitude.
    std::vector<double> bottoms;
    // Within a layer of the launch the layer starts at the launch (and is thinner).
    auto bottom_of = [&](double z) { return std::max(z - steps.layer_m, b.launch_altitude_m); };
    for (double z : altitudes)
        if (bottoms.empty() || bottom_of(z) > bottoms.back()) bottoms.push_back(bottom_of(z));
    SimulationOptions nominal_opt = simulator.options();
    nominal_opt.output_altitudes_m = bottoms;
    nominal_opt.to_altitude_m.reset();
    nominal_opt.output_stop_point = false;
    const Trajectory nominal = AscentSimulator(b, nominal_opt).run(atmosphere, launch_time_s);
    std::map<double, TrajectoryPoint> start_at;
    for (const auto& p : nominal.points) start_at[p.altitude_m] = p;  // keys: exactly the bottoms

    const PerturbedAtmosphereField t_plus(atmosphere, steps.dt_k, 0.0), t_minus(atmosphere, -steps.dt_k, 0.0);
    const PerturbedAtmosphereField p_plus(atmosphere, 0.0, steps.dp_frac), p_minus(atmosphere, 0.0, -steps.dp_frac);
    // The layer perturbation is aloft: the ground of the radiative model stays nominal.
    const AtmosphereSample surface =
        atmosphere.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch_time_s);
    auto restart_vz = [&](const TrajectoryPoint& start, double z, const AtmosphereField& field) {
        SimulationOptions o = simulator.options();
        o.output_altitudes_m = {z};
        o.to_altitude_m = z;
        o.output_stop_point = false;
        const bool venting = start.vented_kg > 0.0 || start.volume_m3 >= b.design_volume_m3;
        const Trajectory t = AscentSimulator(b, o).run_from(field, launch_time_s, state_of(start, venting), &surface);
        return t.points.size() == 1 && t.points[0].altitude_m == z ? t.points[0].v_up_m_s : nan;
    };

    for (std::size_t i = 0; i < points.size(); ++i) {
        const double z = points[i].altitude_m;
        if (!(points[i].v_up_m_s > 0.0)) continue;
        Sensitivity s{nan, nan, nan};
        const auto mp = vz_m[0].find(z), mm = vz_m[1].find(z);
        if (mp != vz_m[0].end() && mm != vz_m[1].end())
            s.dvz_dm = (mp->second - mm->second) / (2.0 * steps.dm_frac * b.gas_mass_kg);
        const auto st = start_at.find(bottom_of(z));
        if (st != start_at.end()) {
            s.dvz_dt = (restart_vz(st->second, z, t_plus) - restart_vz(st->second, z, t_minus)) / (2.0 * steps.dt_k);
            s.dvz_dp = (restart_vz(st->second, z, p_plus) - restart_vz(st->second, z, p_minus)) /
                       (2.0 * steps.dp_frac * points[i].p_air_pa);
        }
        out[i] = s;
    }
    return out;
}

}  // namespace bdisp::model
