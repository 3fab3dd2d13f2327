// LinCov (model/lincov.hpp): the discrete Gauss-Markov step, a linear toy system with a closed
// form, the Jacobian blocks against finite differences of the full simulator.

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/balloon.hpp"
#include "model/lincov.hpp"
#include "model/monte_carlo.hpp"
#include "model/sensitivity.hpp"
#include "tests/support/synth_models.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <tuple>

using namespace bdisp::model;

namespace {

const double inf = std::numeric_limits<double>::infinity();

Balloon sample_balloon() {
    return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
}

// Var of y(t) = int_0^t x dt' for x stationary with covariance R0 exp(-|dt|/tau):
// 2 R0 tau^2 (t/tau - 1 + exp(-t/tau)).
double integrated_gm_variance(double r0, double tau_s, double t_s) {
    return 2.0 * r0 * tau_s * tau_s * (t_s / tau_s - 1.0 + std::exp(-t_s / tau_s));
}

}  // namespace

TEST(LinCovMatrixExponential, MatchesClosedFormsOfSmallAndStiffMatrices) {
    Eigen::MatrixXd a(2, 2);
    a << 0.0, 1.0, 0.0, 0.0;  // exp = I + A
    Eigen::MatrixXd e = lincov::matrix_exponential(a * 7.0);
    EXPECT_NEAR(e(0, 1), 7.0, 1e-13);
    EXPECT_NEAR(e(0, 0), 1.0, 1e-13);
    a << -500.0, 0.0, 1.0, -0.01;  // stiff: many squarings
    e = lincov::matrix_exponential(a * 2.0);
    EXPECT_NEAR(e(0, 0), std::exp(-1000.0), 1e-300);
    // e(1,0) = (exp(-0.01 t) - exp(-500 t)) / (500 - 0.01)
    EXPECT_NEAR(e(1, 0), (std::exp(-0.02) - std::exp(-1000.0)) / (500.0 - 0.01), 1e-15);
    EXPECT_NEAR(e(1, 1), std::exp(-0.02), 1e-12);  // 11 squarings: rounding grows
    Eigen::MatrixXd rot(2, 2);
    rot << 0.0, -1.0, 1.0, 0.0;
    e = lincov::matrix_exponential(rot * 3.0);
    EXPECT_NEAR(e(0, 0), std::cos(3.0), 1e-13);
    EXPECT_NEAR(e(1, 0), std::sin(3.0), 1e-13);
}

TEST(LinCovGaussMarkovStep, ReproducesTheExponentialKernelForAnyStep) {
    // State 0 keeps the process's value at z = 0 (A = 0), state 1 is the Gauss-Markov process.
    const double r0 = 6.0, z_m = 1200.0;
    for (const double step_m : {1.0, 50.0, 700.0, 5000.0}) {
        Eigen::MatrixXd p(2, 2);
        p << r0, r0, r0, r0;
        double z = 0.0;
        Eigen::MatrixXd s(1, 1);
        s << r0;
        int i = 0;
        while (z < 9000.0) {
            const double ds = step_m * (1.0 + 0.5 * std::sin(i++));  // irregular steps
            const double dt = 3.0 + (i % 3);                         // any time for the step
            const auto d = lincov::discrete_step(Eigen::MatrixXd::Zero(2, 2), {1}, {z_m}, s, ds, dt);
            EXPECT_DOUBLE_EQ(d.phi(1, 1), std::exp(-ds / z_m));
            EXPECT_NEAR(d.qd(1, 1), r0 * (1.0 - std::exp(-2.0 * ds / z_m)), 1e-12 * r0);
            p = d.phi * p * d.phi.transpose() + d.qd;
            z += ds;
            EXPECT_NEAR(p(1, 1), r0, 1e-12 * r0) << "stationary variance at " << z << " m";
            EXPECT_NEAR(p(0, 1), r0 * std::exp(-z / z_m), 1e-12 * r0) << "lag " << z << " m, step " << step_m << " m";
        }
    }
}

TEST(LinCovToySystem, IntegratedGaussMarkovMatchesTheClosedForm) {
    // y1' = x1, y2' = x2 at a constant climb Vz: x Gauss-Markov in altitude with length Z, so in
    // time with tau = Z/Vz; x1 and x2 correlated rho at lag 0, same Z: cov(y1, y2) = rho sqrt(R1 R2)/R1 Var(y1).
    const double vz = 5.0, z_m = 1200.0, tau = z_m / vz, r1 = 6.0, r2 = 4.0, rho = 0.4;
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4, 4);
    a(0, 2) = 1.0;
    a(1, 3) = 1.0;
    Eigen::MatrixXd s(2, 2);
    s << r1, rho * std::sqrt(r1 * r2), rho * std::sqrt(r1 * r2), r2;
    for (const double dt : {1.0, 10.0, 60.0}) {
        Eigen::MatrixXd p = Eigen::MatrixXd::Zero(4, 4);
        p.bottomRightCorner(2, 2) = s;
        double t = 0.0;
        while (t < 6000.0 - 1e-9) {
            const auto d = lincov::discrete_step(a, {2, 3}, {z_m, z_m}, s, vz * dt, dt);
            p = d.phi * p * d.phi.transpose() + d.qd;
            t += dt;
        }
        const double want = integrated_gm_variance(r1, tau, t);
        // Simpson on the step's noise: fourth order in dt/tau (1.6e-5 measured at dt = tau/4).
        const double tol = dt <= 10.0 ? 1e-6 : 1e-4;
        EXPECT_NEAR(p(0, 0) / want, 1.0, tol) << "dt " << dt;
        EXPECT_NEAR(p(1, 1) / (want * r2 / r1), 1.0, tol) << "dt " << dt;
        EXPECT_NEAR(p(0, 1) / (want * rho * std::sqrt(r2 / r1)), 1.0, tol) << "dt " << dt;
    }
}

// 2007-02-24T10:00Z (daytime) and 22:00Z (night: the sun off, the gas colder than the air, the
// ascent slower): the night launch's Monte Carlo gap (docs/dispersion.md) is not in the Jacobians.
const double day_launch_s = 1172311200.0, night_launch_s = 1172354400.0;

TEST(LinCovJacobian, AnalyticBlocksEqualCentralDifferencesOfTheRightHandSide) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    for (const double launch : {day_launch_s, night_launch_s}) {
        const Trajectory t = sim.run(atm, launch);
        const AtmosphereSample surface = atm.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch);
        for (const double h : {3000.0, 15000.0, 28000.0}) {
            std::size_t k = 0;
            while (t.points[k].altitude_m < h) ++k;
            const auto& p = t.points[k];
            const PhysicalState x{p.altitude_m, p.v_up_m_s, p.t_gas_k, p.t_film_k, p.gas_mass_kg, p.lat_deg, p.lon_deg};
            const lincov::Matrix an = lincov::rhs_jacobian(sim, atm, launch, surface, x, p.time_s, false);
            const lincov::Matrix nu = lincov::rhs_jacobian_numeric(sim, atm, launch, surface, x, p.time_s, false);
            for (int i = 0; i < static_cast<int>(physical::count); ++i)
                for (int j :
                     {static_cast<int>(lincov::du), static_cast<int>(lincov::dv), static_cast<int>(physical::v_up)})
                    EXPECT_NEAR(an(i, j), nu(i, j), 1e-9 * (1.0 + std::abs(nu(i, j))))
                        << i << "," << j << " at " << h << " m, launch " << launch;
            EXPECT_NEAR(an(physical::altitude, physical::v_up), 1.0, 1e-12);
            // The T and p errors drive the ascent rate (buoyancy), the wind errors only the position.
            EXPECT_LT(nu(physical::v_up, lincov::dt), 0.0);
            EXPECT_EQ(nu(physical::v_up, lincov::du), 0.0);
        }
    }
}

TEST(LinCovJacobian, StepTransitionsMatchFiniteDifferencesOfTheFullSimulator) {
    // Phi over 120 s of the ascent, from the Jacobians along it, against central differences of
    // two simulator runs from perturbed states (and in an atmosphere with constant error offsets
    // for the error columns: Z = infinity holds them for the segment).
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    for (const double launch : {day_launch_s, night_launch_s})
        for (const ThermalMode mode : {ThermalMode::full, ThermalMode::air}) {
            SimulationOptions so;
            so.thermal = mode;
            so.output_dt_s = 5.0;
            so.abs_tol = so.rel_tol = 1e-10;
            const AscentSimulator sim(b, so);
            const Trajectory full = sim.run(atm, launch);
            ASSERT_TRUE(full.complete) << full.stop_reason;
            const AtmosphereSample surface = atm.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch);
            std::size_t k0 = 0;
            while (k0 < full.points.size() && full.points[k0].altitude_m < 12000.0) ++k0;
            const std::size_t k1 = k0 + 24;  // 120 s
            ASSERT_LT(k1, full.points.size()) << "the flight does not rise 120 s above 12 km";
            auto state = [](const TrajectoryPoint& p) {
                return PhysicalState{p.altitude_m,  p.v_up_m_s, p.t_gas_k, p.t_film_k,
                                     p.gas_mass_kg, p.lat_deg,  p.lon_deg};
            };
            Eigen::MatrixXd phi = Eigen::MatrixXd::Identity(lincov::count, lincov::count);
            const std::vector<double> lengths(4, inf);
            const Eigen::MatrixXd s0 = Eigen::MatrixXd::Zero(4, 4);
            for (std::size_t k = k0; k < k1; ++k) {
                const auto& p = full.points[k];
                const auto& q = full.points[k + 1];
                const Eigen::MatrixXd a =
                    0.5 * (lincov::rhs_jacobian(sim, atm, launch, surface, state(p), p.time_s, false) +
                           lincov::rhs_jacobian(sim, atm, launch, surface, state(q), q.time_s, false));
                const auto d = lincov::discrete_step(a, {lincov::du, lincov::dv, lincov::dt, lincov::dp}, lengths, s0,
                                                     q.altitude_m - p.altitude_m, q.time_s - p.time_s);
                phi = d.phi * phi;
            }
            const BalloonState start = state_of(full.points[k0], false);
            const double t_end = full.points[k1].time_s;
            auto end_state = [&](const BalloonState& s, const AtmosphereField& field) {
                // Output exactly at t_end (the first output after the start), the flight cut soon after.
                SimulationOptions o = so;
                o.output_dt_s = t_end - s.time_s;
                o.max_duration_s = t_end + 30.0;
                const AscentSimulator s2(b, o);
                const Trajectory tr = s2.run_from(field, launch, s, &surface);
                EXPECT_GE(tr.points.size(), 2u);
                const auto& at = tr.points[1];
                EXPECT_NEAR(at.time_s, t_end, 1e-9);
                return state(at);
            };
            // Physical columns.
            struct Col {
                std::size_t j;
                double h;
            };
            const bool thermal = mode != ThermalMode::air;
            std::vector<Col> cols{{physical::altitude, 2.0}, {physical::v_up, 0.05}, {physical::gas_mass, 0.5}};
            if (thermal) {
                cols.push_back({physical::t_gas, 0.2});
                cols.push_back({physical::t_film, 0.2});
            }
            for (const Col& c : cols) {
                BalloonState up = start, dn = start;
                double* fu = c.j == physical::altitude ? &up.altitude_m
                             : c.j == physical::v_up   ? &up.v_up_m_s
                             : c.j == physical::t_gas  ? &up.t_gas_k
                             : c.j == physical::t_film ? &up.t_film_k
                                                       : &up.gas_mass_kg;
                double* fd = c.j == physical::altitude ? &dn.altitude_m
                             : c.j == physical::v_up   ? &dn.v_up_m_s
                             : c.j == physical::t_gas  ? &dn.t_gas_k
                             : c.j == physical::t_film ? &dn.t_film_k
                                                       : &dn.gas_mass_kg;
                *fu += c.h;
                *fd -= c.h;
                const PhysicalState a = end_state(up, atm), z = end_state(dn, atm);
                for (std::size_t i = 0; i < physical::count; ++i) {
                    const double fdiff = (a[i] - z[i]) / (2.0 * c.h);
                    EXPECT_NEAR(phi(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c.j)), fdiff,
                                0.01 * std::abs(fdiff) + 1e-12)
                        << "launch " << launch << " mode " << static_cast<int>(mode) << " Phi(" << i << "," << c.j
                        << ")";
                }
            }
            // Error columns: constant offsets of u, v, T, p over the segment.
            for (const Col& c :
                 std::vector<Col>{{lincov::du, 0.5}, {lincov::dv, 0.5}, {lincov::dt, 0.5}, {lincov::dp, 20.0}}) {
                auto draw = [&](double sign) {
                    ErrorDraw d;
                    d.coordinate = {0.0};
                    d.du_m_s = {c.j == lincov::du ? sign * c.h : 0.0};
                    d.dv_m_s = {c.j == lincov::dv ? sign * c.h : 0.0};
                    d.dt_k = {c.j == lincov::dt ? sign * c.h : 0.0};
                    d.dp_pa = {c.j == lincov::dp ? sign * c.h : 0.0};
                    return d;
                };
                const ErrorDraw du = draw(1.0), dd = draw(-1.0);
                const ErrorDrawField fu(atm, du, launch), fd(atm, dd, launch);
                const PhysicalState a = end_state(start, fu), z = end_state(start, fd);
                for (std::size_t i = 0; i < physical::count; ++i) {
                    // Thermal off: the trajectory reports T_air as the gas and film temperature (no states).
                    if (!thermal && (i == physical::t_gas || i == physical::t_film)) continue;
                    const double fdiff = (a[i] - z[i]) / (2.0 * c.h);
                    EXPECT_NEAR(phi(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c.j)), fdiff,
                                0.01 * std::abs(fdiff) + 1e-12)
                        << "launch " << launch << " mode " << static_cast<int>(mode) << " Phi(" << i << "," << c.j
                        << ")";
                }
            }
        }
}

namespace {

// The synth lead-18 h statistics, sigma_M the paper's 2% (3 sigma) of 792 kg.
PropagationModels synth_models() { return bdisp::test::synth_lead18_models(792.0 * 0.02 / 3.0); }

// Linear interpolation of a row's variances in altitude.
PositionErrorTerms terms_at(const std::vector<DispersionRow>& rows, double h) {
    std::size_t i = 1;
    while (i + 1 < rows.size() && rows[i].altitude_m < h) ++i;
    const double f = (h - rows[i - 1].altitude_m) / (rows[i].altitude_m - rows[i - 1].altitude_m);
    const auto& a = rows[i - 1].terms;
    const auto& b = rows[i].terms;
    PositionErrorTerms t;
    t.east_wind = a.east_wind + f * (b.east_wind - a.east_wind);
    t.north_wind = a.north_wind + f * (b.north_wind - a.north_wind);
    t.east_p = a.var_east_m2() + f * (b.var_east_m2() - a.var_east_m2());  // total, in east_p
    t.north_p = a.var_north_m2() + f * (b.var_north_m2() - a.var_north_m2());
    return t;
}

}  // namespace

TEST(LinCovJacobian, GasMassResponseAtAFixedAltitudeEqualsReflownAscentsAtNight) {
    // The gas-mass error is most of sigma_E at night (about 70% of the variance at 20 km): the whole
    // chain (Jacobians, Phi along the ascent, the map to a fixed altitude) against central
    // differences of two complete ascents with the gas mass moved by +-0.05 sigma_M.
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    const PropagationModels models = synth_models();
    const LinCovResult l = lincov_dispersion(sim, atm, night_launch_s, models);
    const double dm = 0.05 * models.sigma_gas_mass_kg;
    for (const double h : {10000.0, 20000.0, 28000.0}) {
        auto fly = [&](double sign) {
            Balloon bb = b;
            bb.gas_mass_kg += sign * dm;
            SimulationOptions o;
            o.output_altitudes_m = {h};
            o.to_altitude_m = h;
            const Trajectory t = AscentSimulator(bb, o).run(atm, night_launch_s);
            for (const auto& p : t.points)
                if (std::abs(p.altitude_m - h) < 1e-6) return p;
            ADD_FAILURE() << "no point at " << h << " m";
            return t.points.back();
        };
        const TrajectoryPoint up = fly(1.0), dn = fly(-1.0);
        const double de_dm = (up.lon_deg - dn.lon_deg) * bdisp::metres_per_degree_lon(up.lat_deg, h) / (2.0 * dm);
        const double dn_dm = (up.lat_deg - dn.lat_deg) * bdisp::metres_per_degree_lat(up.lat_deg, h) / (2.0 * dm);
        std::size_t i = 1;
        while (l.rows[i].altitude_m < h) ++i;
        const auto& r0 = l.rows[i - 1];
        const auto& r1 = l.rows[i];
        const double f = (h - r0.altitude_m) / (r1.altitude_m - r0.altitude_m);
        const double var_e = r0.terms.east_m + f * (r1.terms.east_m - r0.terms.east_m);
        const double var_n = r0.terms.north_m + f * (r1.terms.north_m - r0.terms.north_m);
        const double cov = r0.terms.cross_m + f * (r1.terms.cross_m - r0.terms.cross_m);
        const double s2 = models.sigma_gas_mass_kg * models.sigma_gas_mass_kg;
        EXPECT_NEAR(std::sqrt(var_e / s2), std::abs(de_dm), 0.005 * std::abs(de_dm)) << h << " m";
        EXPECT_NEAR(std::sqrt(var_n / s2), std::abs(dn_dm), 0.01 * std::abs(dn_dm) + 1.0) << h << " m";
        EXPECT_NEAR(cov / s2, de_dm * dn_dm, 0.01 * std::abs(de_dm * dn_dm) + 1.0) << h << " m";
        std::printf("night %5.0f m: dE/dM LinCov %.1f, re-flown %.1f m/kg; dN/dM %.1f, %.1f m/kg\n", h,
                    std::sqrt(var_e / s2), de_dm, std::sqrt(var_n / s2), dn_dm);
    }
}

TEST(LinCovAcceptance, WithTheThermalModelOffLinCovEqualsEq10WithNumericSensitivities) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    SimulationOptions so;
    so.thermal = ThermalMode::air;
    const AscentSimulator sim(b, so);
    const double launch = 1172311200.0;
    const PropagationModels models = synth_models();
    LinCovOptions lo;
    if (std::getenv("BDISP_LINCOV_STEP")) lo.step_s = std::atof(std::getenv("BDISP_LINCOV_STEP"));
    const LinCovResult l = lincov_dispersion(sim, atm, launch, models, lo);
    // Eq. (10) starts at the first point with Vz > 0: a fine output step so that it leaves out only
    // the first second of the launch from rest (LinCov starts at t = 0).
    SimulationOptions fine = so;
    fine.output_dt_s = std::getenv("BDISP_EQ10_STEP") ? std::atof(std::getenv("BDISP_EQ10_STEP")) : 1.0;
    const AscentSimulator fine_sim(b, fine);
    const Trajectory nominal = fine_sim.run(atm, launch);
    const auto sens = numeric_sensitivities(fine_sim, atm, launch, nominal.points);
    const DispersionResult eq = compute_dispersion(to_table(nominal.points, sens), models, DispersionOptions{});
    int n = 0;
    double worst = 0.0;
    for (const auto& r : l.rows) {
        if (r.altitude_m < 2000.0 || r.altitude_m > eq.rows.back().altitude_m) continue;
        const PositionErrorTerms e = terms_at(eq.rows, r.altitude_m);
        const double re = std::sqrt(r.terms.var_east_m2() / e.east_p),
                     rn = std::sqrt(r.terms.var_north_m2() / e.north_p);
        worst = std::max({worst, std::abs(re - 1.0), std::abs(rn - 1.0)});
        if (std::getenv("BDISP_LINCOV_PROFILE"))
            std::printf("%8.0f %.4f %.4f wind %.4f\n", r.altitude_m, re, rn,
                        std::sqrt(r.terms.east_wind / e.east_wind));
        EXPECT_NEAR(re, 1.0, 0.005) << r.altitude_m << " m east";
        EXPECT_NEAR(rn, 1.0, 0.005) << r.altitude_m << " m north";
        EXPECT_NEAR(std::sqrt(r.terms.east_wind / e.east_wind), 1.0, 0.005) << r.altitude_m << " m wind";
        ++n;
    }
    EXPECT_GT(n, 300);
    std::printf("thermal off: worst |LinCov/Eq10 numeric - 1| above 2 km = %.4f over %d altitudes\n", worst, n);
}

TEST(LinCovSigmaBand, CollapsedIntervalsGiveTheFitAndWideOnesBracketIt) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile::constant(15.0, 5.0));
    SimulationOptions so;
    so.thermal = ThermalMode::air;  // fast: the band's cost is the propagation, not the thermal model
    const AscentSimulator sim(b, so);
    const LinCovPlan plan(sim, atm, 1172311200.0, LinCovOptions{20.0});
    const PropagationModels m = synth_models();
    const LinCovResult nominal = plan.propagate(m);
    ParameterUncertainty pu;
    pu.draws = 20;
    pu.u = ParameterInterval{m.u.r0, m.u.r0, m.u.z_m, m.u.z_m};
    SigmaBand band = lincov_sigma_band(plan, m, pu);
    ASSERT_EQ(band.east_p05_m.size(), nominal.rows.size());
    for (std::size_t i = 0; i < nominal.rows.size(); i += 50) {
        EXPECT_NEAR(band.east_p05_m[i], nominal.rows[i].sigma_east_m(), 1e-9 * nominal.rows[i].sigma_east_m());
        EXPECT_NEAR(band.north_p95_m[i], nominal.rows[i].sigma_north_m(), 1e-9 * nominal.rows[i].sigma_north_m());
    }
    // R0_u within a factor 2 around the fit: sigma_E's wind part scales with sqrt(R0_u), so the band
    // brackets the fit and lies within sqrt(2) of it; sigma_N (v held) does not move.
    pu.u = ParameterInterval{m.u.r0 / 2.0, m.u.r0 * 2.0, m.u.z_m, m.u.z_m};
    pu.draws = 200;
    band = lincov_sigma_band(plan, m, pu);
    const std::size_t top = nominal.rows.size() - 1;
    const double s = nominal.rows[top].sigma_east_m();
    EXPECT_LT(band.east_p05_m[top], s);
    EXPECT_GT(band.east_p95_m[top], s);
    EXPECT_GT(band.east_p05_m[top], s / std::sqrt(2.0));
    EXPECT_LT(band.east_p95_m[top], s * std::sqrt(2.0));
    EXPECT_NEAR(band.north_p05_m[top], nominal.rows[top].sigma_north_m(), 1e-6 * nominal.rows[top].sigma_north_m());
    // The same seed gives the same band.
    const SigmaBand again = lincov_sigma_band(plan, m, pu);
    EXPECT_EQ(again.east_p95_m, band.east_p95_m);
}

// LinCovPlan::propagate takes shortcuts (fixed-size matrices, the gas-mass source as a vector, one
// sun cache for all right-hand sides): it must equal the definition step by step (docs/dispersion.md,
// "The discrete propagation"), here written with the public pieces, dynamic matrices, a fresh sun cache
// per right-hand side and all sources in one covariance, to 1e-9.
TEST(LinCovPlan, PropagationEqualsTheStepByStepDefinitionTo1e9) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    PropagationModels models = synth_models();
    models.uv_correlation = 0.3;
    for (const double launch : {day_launch_s, night_launch_s}) {
        const LinCovPlan plan(sim, atm, launch);
        const LinCovResult fast = plan.propagate(models);
        const auto& pts = plan.nominal().points;
        const AtmosphereSample surface = atm.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch);
        auto state = [](const TrajectoryPoint& p) {
            return PhysicalState{p.altitude_m, p.v_up_m_s, p.t_gas_k, p.t_film_k, p.gas_mass_kg, p.lat_deg, p.lon_deg};
        };
        // Lag-0 covariance of (du, dv, dT, dp); P(0) = L S L^T + sigma_M^2 e_M e_M^T with the launch
        // state's dT_gas = dT_film = dT_s = dT and dp_s = dp.
        Eigen::MatrixXd s = Eigen::MatrixXd::Zero(4, 4);
        s(0, 0) = models.u.r0;
        s(1, 1) = models.v.r0;
        s(0, 1) = s(1, 0) = models.uv_correlation * std::sqrt(models.u.r0 * models.v.r0);
        s(2, 2) = models.t.r0;
        s(3, 3) = models.p.r0;
        Eigen::MatrixXd l = Eigen::MatrixXd::Zero(lincov::count, 4);
        l(lincov::du, 0) = l(lincov::dv, 1) = 1.0;
        l(lincov::dt, 2) = l(lincov::dt_surface, 2) = l(physical::t_gas, 2) = l(physical::t_film, 2) = 1.0;
        l(lincov::dp, 3) = l(lincov::dp_surface, 3) = 1.0;
        Eigen::MatrixXd p = l * s * l.transpose();
        p(physical::gas_mass, physical::gas_mass) += models.sigma_gas_mass_kg * models.sigma_gas_mass_kg;
        Eigen::MatrixXd p_gas = Eigen::MatrixXd::Zero(lincov::count, lincov::count);
        p_gas(physical::gas_mass, physical::gas_mass) = models.sigma_gas_mass_kg * models.sigma_gas_mass_kg;
        const std::vector<double> lengths{models.u.z_m, models.v.z_m, models.t.z_m, models.p.z_m};
        auto jac = [&](const TrajectoryPoint& q) {
            return Eigen::MatrixXd(lincov::rhs_jacobian(sim, atm, launch, surface, state(q), q.time_s, false));
        };
        // The rows in the ascent mode (before the design-volume event; the venting phase:
        // LinCovVenting.ThroughTheDesignVolumeEventEqualsReflownAscents).
        std::size_t n_rows = 0;
        while (n_rows < fast.rows.size() &&
               (!plan.nominal().venting_start || fast.rows[n_rows].time_s <= plan.nominal().venting_start->time_s))
            ++n_rows;
        std::size_t row = 0, n = 0;
        Eigen::MatrixXd a_prev = jac(pts[0]);
        for (std::size_t k = 0; row < n_rows; ++k) {
            if (std::abs(pts[k].altitude_m - fast.rows[row].altitude_m) < 1e-9 && pts[k].v_up_m_s > 0.0) {
                const auto& pt = pts[k];
                Eigen::MatrixXd j = Eigen::MatrixXd::Zero(2, lincov::count);
                j(0, physical::lon) = bdisp::metres_per_degree_lon(pt.lat_deg, pt.altitude_m);
                j(0, physical::altitude) = -pt.v_east_m_s / pt.v_up_m_s;
                j(1, physical::lat) = bdisp::metres_per_degree_lat(pt.lat_deg, pt.altitude_m);
                j(1, physical::altitude) = -pt.v_north_m_s / pt.v_up_m_s;
                const Eigen::MatrixXd c = j * p * j.transpose(), g = j * p_gas * j.transpose();
                const auto& t = fast.rows[row].terms;
                EXPECT_NEAR(t.var_east_m2(), c(0, 0), 1e-9 * c(0, 0)) << pt.altitude_m;
                EXPECT_NEAR(t.var_north_m2(), c(1, 1), 1e-9 * c(1, 1)) << pt.altitude_m;
                EXPECT_NEAR(t.cov_east_north_m2(), c(0, 1), 1e-9 * std::sqrt(c(0, 0) * c(1, 1))) << pt.altitude_m;
                EXPECT_NEAR(t.east_m, g(0, 0), 1e-9 * g(0, 0)) << pt.altitude_m;
                EXPECT_NEAR(t.cross_m, g(0, 1), 1e-9 * std::sqrt(g(0, 0) * g(1, 1))) << pt.altitude_m;
                ++row;
                ++n;
            }
            if (row >= n_rows) break;
            ASSERT_LT(k + 1, pts.size());
            const Eigen::MatrixXd a_next = jac(pts[k + 1]);
            const double dz = pts[k + 1].altitude_m - pts[k].altitude_m, dt = pts[k + 1].time_s - pts[k].time_s;
            const auto d = lincov::discrete_step(0.5 * (a_prev + a_next),
                                                 {lincov::du, lincov::dv, lincov::dt, lincov::dp}, lengths, s, dz, dt);
            p = d.phi * p * d.phi.transpose() + d.qd;
            p_gas = d.phi * p_gas * d.phi.transpose();
            a_prev = a_next;
        }
        EXPECT_EQ(n, n_rows);
        EXPECT_GT(n, 500u);
    }
}

TEST(LinCovSources, PerSourceTermsSumToTheTotalWithATpCorrelation) {
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile::constant(15.0, 5.0));
    const AscentSimulator sim(b, SimulationOptions{});
    const LinCovPlan plan(sim, atm, 1172311200.0, LinCovOptions{20.0});
    PropagationModels m = synth_models();
    const LinCovResult independent = plan.propagate(m);
    m.tp_correlation = 0.5;
    m.uv_correlation = 0.3;
    const LinCovResult correlated = plan.propagate(m);
    // Wind alone does not see the T-p correlation; the gas-mass term sees neither.
    const auto& a = independent.rows.back().terms;
    const auto& c = correlated.rows.back().terms;
    EXPECT_NEAR(c.east_m, a.east_m, 1e-9 * a.east_m);
    EXPECT_NE(c.east_t + c.east_p, a.east_t + a.east_p);
    // A perfectly correlated pair propagated as one source equals the sum of its parts plus the cross
    // part: check the decomposition against the variance of a T-p source with rho = 1, where the
    // position response is a + b with var a = east_t, var b = east_p: var = (sqrt(t) + sqrt(p))^2
    // only when the responses are proportional along the path, so check the weaker bound instead.
    m.tp_correlation = 1.0;
    m.uv_correlation = 0.0;  // (u-v moves the east wind term a little: dlon/dt depends on the latitude)
    const LinCovResult full = plan.propagate(m);
    const auto& f = full.rows.back().terms;
    const double bound = std::pow(std::sqrt(a.east_t) + std::sqrt(a.east_p), 2);
    EXPECT_LE(f.east_t + f.east_p, bound * (1 + 1e-9));
    EXPECT_NEAR(f.var_east_m2() - (f.east_t + f.east_p), a.var_east_m2() - (a.east_t + a.east_p),
                1e-6 * a.var_east_m2());
}

namespace {

// The standard atmosphere with the three-point wind and smooth horizontal gradients of every field
// (0.5 K and 40 Pa per degree of latitude, 1 m/s per degree of longitude), so that the latitude and
// longitude columns of the Jacobian are exercised as a forecast field would exercise them.
class SlopedAtmosphere final : public AtmosphereField {
public:
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override {
        AtmosphereSample s = m_base.at(lat_deg, lon_deg, altitude_m, time_s);
        const double dlat = lat_deg - 39.9, dlon = lon_deg - 9.7;
        const double t = s.temperature_k + 0.5 * dlat, p = s.pressure_pa * (1.0 + 40.0 * dlat / 101325.0);
        s.density_kg_m3 *= (p / s.pressure_pa) * (s.temperature_k / t);
        s.temperature_k = t;
        s.pressure_pa = p;
        s.u_m_s += 1.0 * dlon;
        s.v_m_s -= 0.7 * dlat;
        return s;
    }

private:
    StandardAtmosphereField m_base{WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}})};
};

// Central differences of the whole right-hand side (AscentSimulator::rate in the perturbed field) in
// one augmented state, Richardson-extrapolated from the steps h and h/2 ((4 D(h/2) - D(h)) / 3, error
// O(h^4)): the independent truth for the analytic Jacobian.
Eigen::Matrix<double, physical::count, 1> refined_column(const AscentSimulator& sim, const AtmosphereField& atm,
                                                         double launch, const AtmosphereSample& surface,
                                                         const PhysicalState& x, double time_s, bool venting,
                                                         std::size_t j, double h) {
    auto rate = [&](double delta) {
        PhysicalState s = x;
        ErrorDraw d;
        d.coordinate = {0.0};
        d.du_m_s = {j == lincov::du ? delta : 0.0};
        d.dv_m_s = {j == lincov::dv ? delta : 0.0};
        d.dt_k = {j == lincov::dt ? delta : 0.0};
        d.dp_pa = {j == lincov::dp ? delta : 0.0};
        AtmosphereSample ground = surface;
        if (j == lincov::dt_surface) ground.temperature_k += delta;
        if (j == lincov::dp_surface) ground.pressure_pa += delta;
        if (j < physical::count) s[j] += delta;
        const ErrorDrawField field(atm, d, launch);
        const PhysicalState r = sim.rate(field, launch, ground, s, time_s, venting);
        Eigen::Matrix<double, physical::count, 1> v;
        for (std::size_t i = 0; i < physical::count; ++i) v(static_cast<Eigen::Index>(i)) = r[i];
        return v;
    };
    const auto diff = [&](double step) {
        return Eigen::Matrix<double, physical::count, 1>((rate(step) - rate(-step)) / (2.0 * step));
    };
    return (4.0 * diff(0.5 * h) - diff(h)) / 3.0;
}

double refined_step(std::size_t j, const PhysicalState& x, double p_air_pa, double p_surface_pa) {
    switch (j) {
        case physical::altitude:
            return 2.0;
        case physical::v_up:
            return 0.02;
        case physical::t_gas:
        case physical::t_film:
        case lincov::dt:
        case lincov::dt_surface:
            return 0.05;
        case physical::gas_mass:
            return 1e-4 * x[physical::gas_mass];
        case physical::lat:
        case physical::lon:
            return 1e-3;
        case lincov::du:
        case lincov::dv:
            return 0.1;
        case lincov::dp:
            return 1e-4 * p_air_pa;
        default:
            return 1e-4 * p_surface_pa;
    }
}

}  // namespace

TEST(LinCovJacobian, EveryAnalyticBlockEqualsRefinedDifferencesOfTheRightHandSideDayAndNight) {
    // Every entry of the analytic Jacobian (forward-mode differentiation of the simulator's
    // right-hand side) against Richardson-refined central differences of AscentSimulator::rate,
    // by day and at night, at 6 altitudes of the ascent and, in venting mode, at the top of it,
    // in a field with horizontal gradients. Bound: 1e-6 of the entry plus 1e-6 of the row's scale
    // divided by the column's step, the row's scale being the largest change of that rate over the
    // difference step of any state (max_j |a_ij| h_j): an entry that is zero or tiny next to the
    // row's others is held to what moves the rate, not to its own rounding.
    const Balloon b = sample_balloon();
    const SlopedAtmosphere atm;
    const AscentSimulator sim(b, SimulationOptions{});
    double worst = 0.0;
    for (const double launch : {day_launch_s, night_launch_s}) {
        const Trajectory t = sim.run(atm, launch);
        ASSERT_TRUE(t.complete) << t.stop_reason;
        const AtmosphereSample surface = atm.at(b.launch_lat_deg, b.launch_lon_deg, b.launch_altitude_m, launch);
        struct Where {
            double h;
            bool venting;
        };
        std::vector<Where> where{{500.0, false},   {3000.0, false},  {10000.0, false},
                                 {15000.0, false}, {20000.0, false}, {28000.0, false}};
        where.push_back({t.venting_start_altitude_m + 5.0, true});
        for (const Where& w : where) {
            std::size_t k = 0;
            while (k + 1 < t.points.size() && t.points[k].altitude_m < w.h) ++k;
            const auto& p = t.points[k];
            PhysicalState x{p.altitude_m, p.v_up_m_s, p.t_gas_k, p.t_film_k, p.gas_mass_kg, p.lat_deg, p.lon_deg};
            // Venting: 1 kg more gas than fills the envelope, so that no difference step crosses the
            // relaxation's kink at M = M_cap (the analytic Jacobian takes its venting side, lincov.hpp).
            if (w.venting) x[physical::gas_mass] += 1.0;
            const lincov::Matrix an = lincov::rhs_jacobian(sim, atm, launch, surface, x, p.time_s, w.venting);
            // The scale of each row: the largest change of that rate over the difference steps of all states.
            Eigen::Matrix<double, physical::count, lincov::count> fd;
            for (std::size_t j = 0; j < lincov::count; ++j)
                fd.col(static_cast<Eigen::Index>(j)) =
                    refined_column(sim, atm, launch, surface, x, p.time_s, w.venting, j,
                                   refined_step(j, x, p.p_air_pa, surface.pressure_pa));
            for (int i = 0; i < static_cast<int>(physical::count); ++i) {
                double row_scale = 0.0;
                for (std::size_t j = 0; j < lincov::count; ++j)
                    row_scale = std::max(row_scale, std::abs(fd(i, static_cast<Eigen::Index>(j))) *
                                                        refined_step(j, x, p.p_air_pa, surface.pressure_pa));
                for (int j = 0; j < static_cast<int>(lincov::count); ++j) {
                    const double h = refined_step(static_cast<std::size_t>(j), x, p.p_air_pa, surface.pressure_pa);
                    const double err = std::abs(an(i, j) - fd(i, j));
                    const double bound = 1e-6 * std::abs(fd(i, j)) + 1e-6 * row_scale / h;
                    worst = std::max(worst, err / (std::abs(fd(i, j)) + row_scale / h));
                    EXPECT_LE(err, bound)
                        << "A(" << i << "," << j << ") analytic " << an(i, j) << ", differences " << fd(i, j) << " at "
                        << p.altitude_m << " m, venting " << w.venting << ", launch " << launch;
                }
            }
        }
    }
    std::printf("analytic Jacobian against refined differences: worst relative error %.2e\n", worst);
}

TEST(LinCovPlan, AnalyticJacobianGivesTheDifferencePathsSigmaTo1e6) {
    // The whole LinCov result with the analytic Jacobian against the previous path (central
    // differences of the right-hand side, LinCovJacobian::central_differences), day and night,
    // at every row of the ascent mode (the previous path's range: it ended at the design-volume
    // event; in the venting mode its differences straddle the relaxation's kink at M = M_cap, which
    // the analytic Jacobian takes on its venting side): sigma_E and sigma_N within 1e-6 relative.
    const Balloon b = sample_balloon();
    for (const bool sloped : {false, true}) {
        const StandardAtmosphereField standard(
            WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
        const SlopedAtmosphere slope;
        const AtmosphereField& atm = sloped ? static_cast<const AtmosphereField&>(slope) : standard;
        const AscentSimulator sim(b, SimulationOptions{});
        PropagationModels models = synth_models();
        models.uv_correlation = 0.3;
        for (const double launch : {day_launch_s, night_launch_s}) {
            LinCovOptions o;
            const LinCovResult an = lincov_dispersion(sim, atm, launch, models, o);
            o.jacobian = LinCovJacobian::central_differences;
            const LinCovResult fd = lincov_dispersion(sim, atm, launch, models, o);
            ASSERT_EQ(an.rows.size(), fd.rows.size());
            double worst_e = 0.0, worst_n = 0.0;
            for (std::size_t r = 0; r < an.rows.size(); ++r) {
                if (fd.rows[r].altitude_m < 100.0 + b.launch_altitude_m) continue;  // sigma ~ 0 at the start
                if (an.nominal.venting_start && fd.rows[r].time_s > an.nominal.venting_start->time_s) break;
                worst_e = std::max(worst_e, std::abs(an.rows[r].sigma_east_m() / fd.rows[r].sigma_east_m() - 1.0));
                worst_n = std::max(worst_n, std::abs(an.rows[r].sigma_north_m() / fd.rows[r].sigma_north_m() - 1.0));
            }
            EXPECT_LT(worst_e, 1e-6) << "launch " << launch << " sloped " << sloped;
            EXPECT_LT(worst_n, 1e-6) << "launch " << launch << " sloped " << sloped;
            std::printf("%s, %s: analytic/differences - 1, worst over %zu rows: sigma_E %.2e, sigma_N %.2e\n",
                        launch == day_launch_s ? "day" : "night", sloped ? "sloped field" : "standard", an.rows.size(),
                        worst_e, worst_n);
        }
    }
}

TEST(LinCovSaltation, ToyHybridSystemMatchesItsClosedForm) {
    // x1' = 1; x2' = -k x2 + a until the guard g = x1 - c - beta t crosses zero, then x2' = -k x2 + b.
    // The crossing time t_e = (c - x1(0)) / (1 - beta) moves with x1(0), so
    // dx2(T)/dx1(0) = (b - a) exp(-k (T - t_e)) / (1 - beta), dx2(T)/dx2(0) = exp(-k T): the closed form
    // of Phi+ S Phi-, S = I + (f+ - f-) grad_g^T / (grad_g . f- + dg/dt), and of the covariance
    // J P0 J^T. Also against central differences of the explicit flow.
    const double k = 0.02, a = 3.0, b = -1.5, c = 40.0, beta = 0.2, t_end = 120.0;
    const auto flow = [&](double x1, double x2) {  // x(T) from x(0), exactly
        const double te = (c - x1) / (1.0 - beta);
        const double x2e = a / k + (x2 - a / k) * std::exp(-k * te);
        return Eigen::Vector2d(x1 + t_end, b / k + (x2e - b / k) * std::exp(-k * (t_end - te)));
    };
    const double x10 = 2.0, x20 = 5.0, te = (c - x10) / (1.0 - beta);
    Eigen::Matrix2d closed;
    closed << 1.0, 0.0, (b - a) * std::exp(-k * (t_end - te)) / (1.0 - beta), std::exp(-k * t_end);
    Eigen::Matrix2d fd;
    for (int j = 0; j < 2; ++j) {
        const double h = 1e-4;
        const Eigen::Vector2d up = flow(x10 + (j == 0 ? h : 0.0), x20 + (j == 1 ? h : 0.0));
        const Eigen::Vector2d dn = flow(x10 - (j == 0 ? h : 0.0), x20 - (j == 1 ? h : 0.0));
        fd.col(j) = (up - dn) / (2.0 * h);
    }
    EXPECT_LT((fd - closed).cwiseAbs().maxCoeff(), 1e-8);
    // LinCov's pieces: discrete steps in each mode (no Gauss-Markov state), the event split out.
    Eigen::MatrixXd am = Eigen::MatrixXd::Zero(2, 2);
    am(1, 1) = -k;
    const Eigen::MatrixXd none = Eigen::MatrixXd::Zero(0, 0);
    Eigen::MatrixXd phi = Eigen::MatrixXd::Identity(2, 2);
    double t = 0.0;
    const double dt = 7.0;  // the event falls inside a step
    bool switched = false;
    while (t < t_end - 1e-12) {
        double h = std::min(dt, t_end - t);
        if (!switched && t + h > te) h = te - t;
        phi = lincov::discrete_step(am, {}, {}, none, 0.0, h).phi * phi;
        t += h;
        if (!switched && std::abs(t - te) < 1e-12) {
            const double x2e = a / k + (x20 - a / k) * std::exp(-k * te);
            Eigen::VectorXd f_minus(2), f_plus(2);
            f_minus << 1.0, -k * x2e + a;
            f_plus << 1.0, -k * x2e + b;
            Eigen::RowVectorXd grad(2);
            grad << 1.0, 0.0;
            phi = lincov::saltation_matrix(f_minus, f_plus, grad, -beta) * phi;
            switched = true;
        }
    }
    EXPECT_TRUE(switched);
    EXPECT_LT((phi - closed).cwiseAbs().maxCoeff(), 1e-12) << phi;
    Eigen::Matrix2d p0;
    p0 << 4.0, 0.5, 0.5, 1.0;
    const Eigen::Matrix2d p = phi * p0 * phi.transpose(), want = closed * p0 * closed.transpose();
    EXPECT_LT((p - want).cwiseAbs().maxCoeff(), 1e-11 * want.cwiseAbs().maxCoeff());
    // Not a crossing: grad_g . f- + dg/dt <= 0.
    Eigen::VectorXd f(2);
    f << 1.0, 0.0;
    Eigen::RowVectorXd grad(2);
    grad << 1.0, 0.0;
    EXPECT_THROW(lincov::saltation_matrix(f, f, grad, -1.0), bdisp::DataError);
}

TEST(LinCovVenting, ThroughTheDesignVolumeEventEqualsReflownAscents) {
    // LinCov through the switch into venting (its saltation matrix) and the venting phase, against
    // central differences of whole re-flown ascents at altitudes above the event: the gas mass moved by
    // +-0.05 sigma_M, and a constant temperature error of +-0.05 K (Z infinite: the error held for the
    // whole flight, at the launch too). A gas-mass error moves the event itself (more gas fills the
    // envelope lower), which the saltation matrix carries.
    const Balloon b = sample_balloon();
    const StandardAtmosphereField atm(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const AscentSimulator sim(b, SimulationOptions{});
    for (const double launch : {day_launch_s, night_launch_s}) {
        const double sigma_m = 792.0 * 0.02 / 3.0, r0_t = 1.0;
        PropagationModels gas;
        gas.u = gas.v = {0.0, 1500.0};
        gas.t = {0.0, 1200.0};
        gas.p = {0.0, 3000.0};
        gas.sigma_gas_mass_kg = sigma_m;
        PropagationModels temp = gas;
        temp.sigma_gas_mass_kg = 0.0;
        temp.t = {r0_t, inf};
        const LinCovResult lg = lincov_dispersion(sim, atm, launch, gas);
        const LinCovResult lt = lincov_dispersion(sim, atm, launch, temp);
        const Trajectory& nominal = lg.nominal;
        ASSERT_TRUE(nominal.venting_start) << lg.note;
        const double z_event = nominal.venting_start->altitude_m, z_top = lg.rows.back().altitude_m;
        ASSERT_GT(z_top, z_event + 50.0) << lg.note;
        EXPECT_NE(lg.note.find("saltation"), std::string::npos) << lg.note;
        for (const double frac : {0.3, 0.8}) {
            const double h = z_event + frac * (z_top - z_event);
            auto position = [&](const Balloon& bb, const AtmosphereField& field) {
                SimulationOptions o;
                o.output_altitudes_m = {h};
                o.to_altitude_m = h;
                const Trajectory t = AscentSimulator(bb, o).run(field, launch);
                for (const auto& p : t.points)
                    if (std::abs(p.altitude_m - h) < 1e-6) return p;
                ADD_FAILURE() << "no point at " << h << " m";
                return t.points.back();
            };
            const auto offsets = [&](const TrajectoryPoint& up, const TrajectoryPoint& dn, double span) {
                return Eigen::Vector2d((up.lon_deg - dn.lon_deg) * bdisp::metres_per_degree_lon(up.lat_deg, h) / span,
                                       (up.lat_deg - dn.lat_deg) * bdisp::metres_per_degree_lat(up.lat_deg, h) / span);
            };
            const double dm = 0.05 * sigma_m;
            Balloon more = b, less = b;
            more.gas_mass_kg += dm;
            less.gas_mass_kg -= dm;
            const Eigen::Vector2d dgas = offsets(position(more, atm), position(less, atm), 2.0 * dm);
            const double dtk = 0.05;
            auto warmer = [&](double sign) {
                ErrorDraw d;
                d.coordinate = {0.0};
                d.du_m_s = d.dv_m_s = d.dp_pa = {0.0};
                d.dt_k = {sign * dtk};
                return d;
            };
            const ErrorDraw wu = warmer(1.0), wd = warmer(-1.0);
            const ErrorDrawField fu(atm, wu, launch), fd(atm, wd, launch);
            const Eigen::Vector2d dtemp = offsets(position(b, fu), position(b, fd), 2.0 * dtk);
            const auto at = [&](const LinCovResult& l) {
                std::size_t i = 1;
                while (l.rows[i].altitude_m < h) ++i;
                const auto& r0 = l.rows[i - 1];
                const auto& r1 = l.rows[i];
                const double f = (h - r0.altitude_m) / (r1.altitude_m - r0.altitude_m);
                return Eigen::Vector3d(
                    r0.terms.var_east_m2() + f * (r1.terms.var_east_m2() - r0.terms.var_east_m2()),
                    r0.terms.var_north_m2() + f * (r1.terms.var_north_m2() - r0.terms.var_north_m2()),
                    r0.terms.cov_east_north_m2() + f * (r1.terms.cov_east_north_m2() - r0.terms.cov_east_north_m2()));
            };
            const Eigen::Vector3d cg = at(lg) / (sigma_m * sigma_m), ct = at(lt) / r0_t;
            std::printf(
                "%s, %.0f m (event %.0f m, top %.0f m): dE/dM LinCov %.1f re-flown %.1f m/kg, dN/dM %.1f %.1f; "
                "dE/dT LinCov %.1f re-flown %.1f m/K, dN/dT %.1f %.1f\n",
                launch == day_launch_s ? "day" : "night", h, z_event, z_top, std::sqrt(cg(0)), dgas(0),
                std::sqrt(cg(1)), dgas(1), std::sqrt(ct(0)), dtemp(0), std::sqrt(ct(1)), dtemp(1));
            EXPECT_NEAR(std::sqrt(cg(0)), std::abs(dgas(0)), 0.01 * std::abs(dgas(0))) << h << " m";
            EXPECT_NEAR(std::sqrt(cg(1)), std::abs(dgas(1)), 0.01 * std::abs(dgas(1)) + 1.0) << h << " m";
            EXPECT_NEAR(cg(2), dgas(0) * dgas(1), 0.02 * std::abs(dgas(0) * dgas(1)) + 1.0) << h << " m";
            EXPECT_NEAR(std::sqrt(ct(0)), std::abs(dtemp(0)), 0.01 * std::abs(dtemp(0)) + 1.0) << h << " m";
            EXPECT_NEAR(std::sqrt(ct(1)), std::abs(dtemp(1)), 0.01 * std::abs(dtemp(1)) + 1.0) << h << " m";
        }
        // The rows end above the event where the ascent rate falls below the floor, all finite.
        for (const auto& r : lg.rows) EXPECT_TRUE(std::isfinite(r.sigma_east_m())) << r.altitude_m;
        const auto& top = lg.nominal.points;
        std::size_t k = 0;
        while (top[k].altitude_m < z_top) ++k;
        EXPECT_GE(top[k].v_up_m_s, LinCovOptions{}.min_ascent_rate_m_s);
        EXPECT_LT(top[k + 1].v_up_m_s, LinCovOptions{}.min_ascent_rate_m_s);
    }
}

TEST(LinCovPlan, BlockPropagationEqualsTheDensePathTo1e9) {
    // The default propagation (each source on its own states, the block structure of A:
    // LinCovPropagation::blocks) against the previous one on the 13 augmented states
    // (LinCovPropagation::dense), on the same plan's steps: day and night, thermal model on and off,
    // the standard and the sloped field, with and without the u-v and T-p correlations (the joint T-p
    // source), through the design-volume event and the venting phase. At every row sigma_E, sigma_N
    // and every per-source term within 1e-9 relative (a term against its axis's total variance, a
    // cross term against sigma_E sigma_N), the float phase's start covariance likewise, and the
    // parameter band's quantiles.
    const Balloon b = sample_balloon();
    const StandardAtmosphereField standard(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const SlopedAtmosphere slope;
    const double tol = 1e-9;
    double worst = 0.0;
    const auto rel = [&worst](double x, double y, double scale) {
        const double v = std::abs(x - y) / scale;
        worst = std::max(worst, v);
        return v;
    };
    for (const ThermalMode thermal : {ThermalMode::full, ThermalMode::air})
        for (const bool sloped : {false, true})
            for (const double launch : {day_launch_s, night_launch_s}) {
                const AtmosphereField& atm = sloped ? static_cast<const AtmosphereField&>(slope) : standard;
                SimulationOptions so;
                so.thermal = thermal;
                const AscentSimulator sim(b, so);
                LinCovOptions o;
                const LinCovPlan blocks(sim, atm, launch, o);
                o.propagation = LinCovPropagation::dense;
                const LinCovPlan dense(sim, atm, launch, o);
                for (const double rho : {0.0, 0.4}) {
                    PropagationModels models = synth_models();
                    models.uv_correlation = 0.75 * rho;
                    models.tp_correlation = -rho;
                    const LinCovResult f = blocks.propagate(models), d = dense.propagate(models);
                    const std::string where = std::string(thermal == ThermalMode::full ? "thermal" : "air") +
                                              (sloped ? " sloped" : " standard") +
                                              (launch == day_launch_s ? " day" : " night") +
                                              (rho != 0.0 ? " correlated" : "");
                    ASSERT_EQ(f.rows.size(), d.rows.size()) << where;
                    ASSERT_GT(f.rows.size(), 300u) << where;
                    EXPECT_EQ(f.note, d.note);
                    for (std::size_t r = 0; r < f.rows.size(); ++r) {
                        const auto& a = f.rows[r].terms;
                        const auto& e = d.rows[r].terms;
                        ASSERT_EQ(f.rows[r].altitude_m, d.rows[r].altitude_m);
                        const double ve = e.var_east_m2(), vn = e.var_north_m2(), ven = std::sqrt(ve * vn);
                        if (!(ve > 0.0) || !(vn > 0.0)) continue;  // the first row: no error yet
                        EXPECT_LE(rel(f.rows[r].sigma_east_m(), d.rows[r].sigma_east_m(), d.rows[r].sigma_east_m()),
                                  tol)
                            << where << " row " << r;
                        EXPECT_LE(rel(f.rows[r].sigma_north_m(), d.rows[r].sigma_north_m(), d.rows[r].sigma_north_m()),
                                  tol)
                            << where << " row " << r;
                        for (const auto& [x, y, s] : {std::tuple{a.east_wind, e.east_wind, ve},
                                                      {a.east_p, e.east_p, ve},
                                                      {a.east_t, e.east_t, ve},
                                                      {a.east_m, e.east_m, ve},
                                                      {a.north_wind, e.north_wind, vn},
                                                      {a.north_p, e.north_p, vn},
                                                      {a.north_t, e.north_t, vn},
                                                      {a.north_m, e.north_m, vn},
                                                      {a.cross_wind, e.cross_wind, ven},
                                                      {a.cross_p, e.cross_p, ven},
                                                      {a.cross_t, e.cross_t, ven},
                                                      {a.cross_m, e.cross_m, ven}})
                            EXPECT_LE(rel(x, y, s), tol) << where << " row " << r;
                    }
                    ASSERT_EQ(f.end_position_wind_cov.has_value(), d.end_position_wind_cov.has_value()) << where;
                    if (d.end_position_wind_cov) {
                        const Eigen::Matrix4d& x = *f.end_position_wind_cov;
                        const Eigen::Matrix4d& y = *d.end_position_wind_cov;
                        for (int i = 0; i < 4; ++i)
                            for (int j = 0; j < 4; ++j)
                                EXPECT_LE(rel(x(i, j), y(i, j), std::sqrt(y(i, i) * y(j, j))), tol)
                                    << where << " (" << i << ", " << j << ")";
                    }
                    if (rho == 0.0 && !sloped) {
                        ParameterUncertainty u;
                        u.draws = 20;
                        u.u = u.v = ParameterInterval{0.5 * models.u.r0, 2.0 * models.u.r0, 1000.0, 2500.0};
                        u.t = ParameterInterval{0.5 * models.t.r0, 2.0 * models.t.r0, 800.0, 2000.0};
                        u.p = ParameterInterval{0.5 * models.p.r0, 2.0 * models.p.r0, 2000.0, 5000.0};
                        const SigmaBand bf = lincov_sigma_band(blocks, models, u),
                                        bd = lincov_sigma_band(dense, models, u);
                        ASSERT_EQ(bf.east_p05_m.size(), bd.east_p05_m.size());
                        for (std::size_t r = 1; r < bd.east_p05_m.size(); ++r) {
                            EXPECT_LE(rel(bf.east_p05_m[r], bd.east_p05_m[r], bd.east_p05_m[r]), tol) << where;
                            EXPECT_LE(rel(bf.east_p95_m[r], bd.east_p95_m[r], bd.east_p95_m[r]), tol) << where;
                            EXPECT_LE(rel(bf.north_p05_m[r], bd.north_p05_m[r], bd.north_p05_m[r]), tol) << where;
                            EXPECT_LE(rel(bf.north_p95_m[r], bd.north_p95_m[r], bd.north_p95_m[r]), tol) << where;
                        }
                    }
                }
            }
    std::printf("blocks against dense: the worst relative difference over every row, term and case: %.2e\n", worst);
}

TEST(LinCovPlan, ACovarianceStrideOf3StaysWithinItsBoundOfAConvergedStep) {
    // LinCovOptions::covariance_stride = 3 (the gas-mass mixture's nodes off the centre: the covariance stepped
    // every 30 s, the rows between linear in altitude) against a converged step (1.25 s), with the atmospheric
    // errors alone (as the nodes propagate them): day and night, the standard and the sloped field. The rows are
    // those of every point of the 10 s nominal (the same points and positions as stride 1); sigma_E and sigma_N
    // at 3-29 km within 1e-3 relative of the converged step (measured up to 3.3e-4, the 10 s step's own error up to
    // 6.5e-5: second order in the step). In the mixture its share is far smaller (GasMassMixture.TheNodesCovariance*).
    const Balloon b = sample_balloon();
    const StandardAtmosphereField standard(WindProfile({{0.0, 3.0, -1.0}, {12000.0, 25.0, 8.0}, {30000.0, -5.0, 2.0}}));
    const SlopedAtmosphere slope;
    PropagationModels models = synth_models();
    models.sigma_gas_mass_kg = 0.0;
    models.tp_correlation = -0.3;
    const AscentSimulator sim(b, SimulationOptions{});
    double worst_stride = 0.0, worst_step = 0.0;
    for (const bool sloped : {false, true})
        for (const double launch : {day_launch_s, night_launch_s}) {
            const AtmosphereField& atm = sloped ? static_cast<const AtmosphereField&>(slope) : standard;
            LinCovOptions o;
            const LinCovResult every = LinCovPlan(sim, atm, launch, o).propagate(models);
            o.covariance_stride = 3;
            const LinCovResult strided = LinCovPlan(sim, atm, launch, o).propagate(models);
            o.covariance_stride = 1;
            o.step_s = 1.25;
            const LinCovResult fine = LinCovPlan(sim, atm, launch, o).propagate(models);
            ASSERT_EQ(strided.rows.size(), every.rows.size());
            for (std::size_t r = 0; r < every.rows.size(); ++r) {
                ASSERT_EQ(strided.rows[r].altitude_m, every.rows[r].altitude_m) << r;
                ASSERT_EQ(strided.rows[r].lat_deg, every.rows[r].lat_deg) << r;
                ASSERT_EQ(strided.rows[r].lon_deg, every.rows[r].lon_deg) << r;
            }
            EXPECT_EQ(strided.note, every.note);
            ASSERT_TRUE(strided.end_position_wind_cov && every.end_position_wind_cov);
            for (double h = 3000.0; h <= 29000.0; h += 1000.0) {
                const PositionErrorTerms s = terms_at(strided.rows, h), e = terms_at(every.rows, h),
                                         f = terms_at(fine.rows, h);
                const double fe = std::sqrt(f.east_p), fn = std::sqrt(f.north_p);
                const double ds = std::max(std::abs(std::sqrt(s.east_p) - fe) / fe,
                                           std::abs(std::sqrt(s.north_p) - fn) / fn),
                             de = std::max(std::abs(std::sqrt(e.east_p) - fe) / fe,
                                           std::abs(std::sqrt(e.north_p) - fn) / fn);
                worst_stride = std::max(worst_stride, ds);
                worst_step = std::max(worst_step, de);
                EXPECT_LT(ds, 1e-3) << (sloped ? "sloped" : "standard") << " launch " << launch << " at " << h << " m";
            }
        }
    std::printf("sigma against the 1.25 s step: stride 3 up to %.1e, the 10 s step up to %.1e relative\n", worst_stride,
                worst_step);
}
