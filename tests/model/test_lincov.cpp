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
        std::size_t row = 0, n = 0;
        Eigen::MatrixXd a_prev = jac(pts[0]);
        for (std::size_t k = 0; row < fast.rows.size(); ++k) {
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
            if (row >= fast.rows.size()) break;
            ASSERT_LT(k + 1, pts.size());
            const Eigen::MatrixXd a_next = jac(pts[k + 1]);
            const double dz = pts[k + 1].altitude_m - pts[k].altitude_m, dt = pts[k + 1].time_s - pts[k].time_s;
            const auto d = lincov::discrete_step(0.5 * (a_prev + a_next),
                                                 {lincov::du, lincov::dv, lincov::dt, lincov::dp}, lengths, s, dz, dt);
            p = d.phi * p * d.phi.transpose() + d.qd;
            p_gas = d.phi * p_gas * d.phi.transpose();
            a_prev = a_next;
        }
        EXPECT_EQ(n, fast.rows.size());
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
