#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "model/balloon.hpp"
#include "model/monte_carlo.hpp"
#include "model/sensitivity.hpp"
#include "model/target_area.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

using namespace bdisp::model;

namespace {

Balloon sample_balloon() { return load_balloon(std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json"); }

PropagationModels test_models() {
    PropagationModels m;
    m.u = {4.0, 1500.0};
    m.v = {3.0, 1500.0};
    m.t = {0.6, 1200.0};
    m.p = {150.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    return m;
}

}  // namespace

TEST(ErrorDrawField, AddsTheDrawnErrorsAndKeepsTheGasLaw) {
    const StandardAtmosphereField base(WindProfile::constant(10.0, -2.0));
    ErrorDraw d;
    d.coordinate = {0.0, 20000.0};
    d.du_m_s = {1.0, 3.0};
    d.dv_m_s = {0.5, 0.5};
    d.dt_k = {2.0, 2.0};
    d.dp_pa = {-100.0, -10.0};
    const ErrorDrawField f(base, d, 0.0);
    const auto a = base.at(40, 10, 10000, 0), b = f.at(40, 10, 10000, 0);
    EXPECT_NEAR(b.u_m_s, 12.0, 1e-12);
    EXPECT_NEAR(b.v_m_s, -1.5, 1e-12);
    EXPECT_NEAR(b.temperature_k, a.temperature_k + 2.0, 1e-12);
    EXPECT_NEAR(b.pressure_pa, a.pressure_pa - 55.0, 1e-9);
    // rho = p / (R T) for the perturbed air, as for the base.
    EXPECT_NEAR(b.density_kg_m3 / (b.pressure_pa / b.temperature_k),
                a.density_kg_m3 / (a.pressure_pa / a.temperature_k), 1e-12);
}

TEST(MonteCarlo, SameSeedGivesTheSameResultOnOneAndTwoThreads) {
    const Balloon balloon = sample_balloon();
    const StandardAtmosphereField atmosphere(WindProfile::constant(15.0, 5.0));
    const AscentSimulator sim(balloon, SimulationOptions{});
    const double launch = 1172311200.0;  // 2007-02-24T10:00Z
    const Trajectory nominal = sim.run(atmosphere, launch);
    const auto sens = analytic_sensitivities(balloon, nominal.points, 11000.0);
    DispersionOptions dopt;
    dopt.altitudes_m = {10000.0, 25000.0};
    const auto analytic = compute_dispersion(to_table(nominal.points, sens), test_models(), dopt);
    MonteCarloOptions o;
    o.runs = 12;
    o.seed = 42;
    o.altitudes_m = dopt.altitudes_m;
    o.threads = 1;
    const auto one = run_monte_carlo(sim, atmosphere, launch, test_models(), analytic, o);
    o.threads = 2;
    const auto two = run_monte_carlo(sim, atmosphere, launch, test_models(), analytic, o);
    ASSERT_EQ(one.runs.size(), two.runs.size());
    for (std::size_t i = 0; i < one.runs.size(); ++i)
        for (std::size_t k = 0; k < 2; ++k) {
            ASSERT_TRUE(one.runs[i].lat_lon_deg[k].has_value());
            EXPECT_EQ(*one.runs[i].lat_lon_deg[k], *two.runs[i].lat_lon_deg[k]);  // to the bit
        }
    EXPECT_EQ(one.rows[1].inside_frac, two.rows[1].inside_frac);
    EXPECT_NE(one.runs[0].lat_lon_deg[1], one.runs[1].lat_lon_deg[1]);
}

namespace {

// The air of a field without the kinks it lists (the error control alone finds them), counting the calls.
class WithoutKinks final : public AtmosphereField {
public:
    explicit WithoutKinks(const AtmosphereField& base) : m_base(base) {}
    AtmosphereSample at(double lat_deg, double lon_deg, double altitude_m, double time_s) const override {
        ++n_calls;
        return m_base.at(lat_deg, lon_deg, altitude_m, time_s);
    }
    mutable long n_calls = 0;

private:
    const AtmosphereField& m_base;
};

}  // namespace

// docs/model.md, "Steps across the kinks of a field": a dispersed ascent whose steps end just past the
// drawn errors' kinks lands nearer to a reference flown at tolerances of 1e-11 than one left to the
// error control (measured: 0.008 m against 0.64 m over 20 runs), with fewer evaluations of the air.
TEST(MonteCarlo, StepsEndingPastTheDrawnKinksAreMoreAccurateAndCheaper) {
    const Balloon balloon = sample_balloon();
    const StandardAtmosphereField atmosphere(WindProfile::constant(20.0, 5.0));
    const double launch = 1172311200.0;  // 2007-02-24T10:00Z
    SimulationOptions o;
    o.output_altitudes_m = {30000.0};
    o.to_altitude_m = 30000.0;
    SimulationOptions reference = o;
    reference.abs_tol = reference.rel_tol = 1e-11;
    long calls_with = 0, calls_without = 0;
    for (int run = 0; run < 4; ++run) {
        const ErrorDraw draw = draw_errors_along_altitude(test_models(), -100.0, 31000.0, 50.0, 7, run);
        Balloon b = balloon;
        b.gas_mass_kg += draw.dm_kg;
        const ErrorDrawField field(atmosphere, draw, launch);
        ASSERT_EQ(field.kinks().altitude_m.size(), draw.coordinate.size());
        const WithoutKinks hidden(field);
        const WithoutKinks reference_field(field);  // the reference without the kink steps
        const TrajectoryPoint ref = AscentSimulator(b, reference).run(reference_field, launch).points.back();
        const Trajectory without = AscentSimulator(b, o).run(hidden, launch);
        // The same field with its kinks listed, its calls counted through a wrapper that forwards them.
        struct Counting final : AtmosphereField {
            const ErrorDrawField& f;
            mutable long n = 0;
            explicit Counting(const ErrorDrawField& x) : f(x) {}
            AtmosphereSample at(double a, double l, double z, double t) const override {
                ++n;
                return f.at(a, l, z, t);
            }
            FieldKinks kinks() const noexcept override { return f.kinks(); }
        } counted(field);
        const Trajectory with = AscentSimulator(b, o).run(counted, launch);
        ASSERT_TRUE(with.reached_target && without.reached_target);
        auto metres = [&](const TrajectoryPoint& p) {
            return std::hypot((p.lat_deg - ref.lat_deg) * 111132.0,
                              (p.lon_deg - ref.lon_deg) * 111320.0 * std::cos(ref.lat_deg * std::numbers::pi / 180.0));
        };
        EXPECT_LT(metres(with.points.back()), 0.05) << "run " << run;
        EXPECT_LT(metres(with.points.back()), metres(without.points.back())) << "run " << run;
        calls_with += counted.n;
        calls_without += hidden.n_calls;
    }
    EXPECT_LT(static_cast<double>(calls_with), 0.75 * static_cast<double>(calls_without));
}

// A run counts inside the target only where it reached the altitude: four runs at 25 km over a 0.2
// degree square around the nominal point. One reached it inside, one reached it outside, one floated
// below 25 km at a point inside the square (never at 25 km over it), one failed without a position.
TEST(TargetCoverage, ARunThatDidNotReachTheAltitudeIsNotInsideTheTarget) {
    const TargetArea area = parse_target_area(
        R"({"type":"Polygon","coordinates":[[[9.9,39.9],[10.1,39.9],[10.1,40.1],[9.9,40.1],[9.9,39.9]]]})",
        "square.geojson");
    MonteCarloResult mc;
    mc.nominal_lat_lon_deg = {{40.0, 10.0}};
    mc.rows.resize(1);
    mc.rows[0].altitude_m = 25000.0;
    auto run = [](std::optional<std::pair<double, double>> at, bool reached, double stop_m) {
        MonteCarloRun r;
        r.lat_lon_deg = {at};
        r.reached = {reached};
        r.stop_altitude_m = {stop_m};
        return r;
    };
    mc.runs = {run(std::pair{40.0, 10.0}, true, 25000.0), run(std::pair{41.0, 10.0}, true, 25000.0),
               run(std::pair{40.05, 10.05}, false, 23800.0), run(std::nullopt, false, 0.0)};
    mc.runs.back().failure = "impossible atmosphere";
    DispersionResult nominal;
    nominal.ellipses.resize(1);
    DispersionRow& row = nominal.ellipses[0].row;
    row.altitude_m = 25000.0;
    row.lat_deg = 40.0;
    row.lon_deg = 10.0;
    row.terms.east_wind = row.terms.north_wind = 1000.0 * 1000.0;
    const auto c = target_coverage(mc, nominal, area);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0].n_runs, 4);
    EXPECT_EQ(c[0].n_reached, 2);
    EXPECT_EQ(c[0].n_inside, 1);
    EXPECT_DOUBLE_EQ(c[0].inside_frac, 0.25);
    // The square is +-8.5 km east and +-11.1 km north of the point: with sigma 1 km the Gaussian holds ~1.
    EXPECT_GT(c[0].probability, 0.999999);
}

namespace {

// Wind errors only (no T, p or gas-mass error), in a standard atmosphere with a uniform wind and the gas at
// the air's temperature (no sun: the ascent does not depend on where the balloon is), so every run rises
// as the nominal and its float entry differs only by the wind error's push.
struct WindOnlyFloat {
    Balloon balloon = sample_balloon();
    StandardAtmosphereField atmosphere;
    AscentSimulator sim;
    double launch = 1172311200.0;  // 2007-02-24T10:00Z
    PropagationModels models;
    MonteCarloOptions options;

    WindOnlyFloat(double u_m_s, const ExponentialModel& u, const ExponentialModel& v, double tau_s, int runs)
        : atmosphere(WindProfile::constant(u_m_s, 0.0)), sim(balloon, [] {
              SimulationOptions o;
              o.thermal = ThermalMode::air;
              return o;
          }()) {
        models.u = u;
        models.v = v;
        models.t = {0.0, 1000.0};
        models.p = {0.0, 1000.0};
        models.sigma_gas_mass_kg = 0.0;
        options.runs = runs;
        options.seed = 5;
        options.altitudes_m = {20000.0};
        options.threads = 2;
        MonteCarloFloatOptions f;
        f.model = {u.r0, v.r0, tau_s, tau_s, 0.0};
        f.after_float_s = {3600.0, 7200.0, 10800.0};
        options.float_phase = f;
    }

    MonteCarloResult run() const {
        const Trajectory nominal = sim.run(atmosphere, launch);
        const auto sens = analytic_sensitivities(balloon, nominal.points, 11000.0);
        DispersionOptions dopt;
        dopt.altitudes_m = options.altitudes_m;
        return run_monte_carlo(sim, atmosphere, launch, models,
                               compute_dispersion(to_table(nominal.points, sens), models, dopt), options);
    }
};

}  // namespace

// With only a wind error and tau -> infinity the float wind error of a run is frozen at its entry value, so
// its float offset grows by exactly (entry error) x (time): here east only (no north error anywhere, so the
// runs stay on the nominal's parallel and the metres per degree are the nominal's). The entry value is the
// run's own ascent draw at its float altitude (continuity), drawn again here from (seed, run).
TEST(MonteCarloThroughFloat, AFrozenWindErrorMovesEachRunByItsEntryErrorTimesTheTime) {
    const WindOnlyFloat s(15.0, {4.0, 1500.0}, {0.0, 1500.0}, std::numeric_limits<double>::infinity(), 8);
    const MonteCarloResult r = s.run();
    ASSERT_TRUE(r.nominal_float_start.has_value());
    ASSERT_EQ(r.float_rows.size(), 3u);
    const TrajectoryPoint& n0 = *r.nominal_float_start;
    EXPECT_GT(n0.altitude_m, 25000.0);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_NEAR(r.float_rows[k].time_s, n0.time_s + 3600.0 * static_cast<double>(k + 1), 1e-9);
        EXPECT_EQ(r.float_rows[k].n_floating, 8);
        // The nominal drifts east at 15 m/s along its parallel.
        EXPECT_NEAR(r.nominal_float[k].lat_deg, n0.lat_deg, 1e-12);
        EXPECT_NEAR(std::remainder(r.nominal_float[k].lon_deg - n0.lon_deg, 360.0) *
                        bdisp::metres_per_degree_lon(n0.lat_deg, n0.altitude_m),
                    15.0 * 3600.0 * static_cast<double>(k + 1), 1e-6);
    }
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
        const MonteCarloRun& run = r.runs[i];
        ASSERT_TRUE(run.reached_float);
        const ErrorDraw draw = draw_errors_along_altitude(s.models, s.balloon.launch_altitude_m - 100.0, 40000.0,
                                                          s.options.draw_step_m, s.options.seed, static_cast<int>(i));
        EXPECT_EQ(run.float_entry_du_m_s, draw.at(run.float_altitude_m).du_m_s) << i;
        EXPECT_EQ(run.float_entry_dv_m_s, 0.0);
        EXPECT_NEAR(run.float_altitude_m, n0.altitude_m, 1e-3);
        EXPECT_NEAR(run.float_entry_time_s, n0.time_s, 1e-3);
        const double m_lon = bdisp::metres_per_degree_lon(n0.lat_deg, n0.altitude_m);
        const double entry_east = std::remainder(run.float_entry_lat_lon_deg.second - n0.lon_deg, 360.0) * m_lon;
        for (std::size_t k = 0; k < 3; ++k) {
            ASSERT_TRUE(run.float_lat_lon_deg[k].has_value());
            const double t = r.float_rows[k].time_s - run.float_entry_time_s;
            const double east =
                std::remainder(run.float_lat_lon_deg[k]->second - r.nominal_float[k].lon_deg, 360.0) * m_lon;
            // The entry offset plus the run's own error times the time since its entry (the nominal's
            // entry a fraction of a millisecond apart: 15 m/s x 1e-3 s at most).
            EXPECT_NEAR(east, entry_east + run.float_entry_du_m_s * t - 15.0 * (run.float_entry_time_s - n0.time_s),
                        1e-6)
                << i << " " << k;
            EXPECT_DOUBLE_EQ(run.float_lat_lon_deg[k]->first, n0.lat_deg);
        }
    }
    // The same on one thread, to the bit.
    WindOnlyFloat one(15.0, {4.0, 1500.0}, {0.0, 1500.0}, std::numeric_limits<double>::infinity(), 8);
    one.options.threads = 1;
    const MonteCarloResult r1 = one.run();
    for (std::size_t i = 0; i < r.runs.size(); ++i)
        for (std::size_t k = 0; k < 3; ++k)
            EXPECT_EQ(*r1.runs[i].float_lat_lon_deg[k], *r.runs[i].float_lat_lon_deg[k]);
}

// With a finite tau, the float offset since entry is the integral of a stationary Gauss-Markov process started
// at its stationary variance (the ascent draw's R0 at the float altitude): its variance is the closed form
// 2 R0 tau^2 (t/tau - 1 + e^(-t/tau)) (float_position_variance_m2). 600 runs: the sample sigma within 3 of
// its standard errors, 1/sqrt(2 n) = 2.9 % relative.
TEST(MonteCarloThroughFloat, TheFloatSpreadSinceEntryIsTheGaussMarkovClosedForm) {
    const double tau_s = 2.0 * 3600.0;
    const WindOnlyFloat s(0.0, {4.0, 3000.0}, {2.25, 3000.0}, tau_s, 600);
    const MonteCarloResult r = s.run();
    ASSERT_EQ(r.float_rows.size(), 3u);
    const TrajectoryPoint& n0 = *r.nominal_float_start;
    const double m_lon = bdisp::metres_per_degree_lon(n0.lat_deg, n0.altitude_m);
    const double m_lat = bdisp::metres_per_degree_lat(n0.lat_deg, n0.altitude_m);
    const double n = static_cast<double>(r.runs.size());
    for (std::size_t k = 0; k < 3; ++k) {
        double see = 0.0, snn = 0.0;
        for (const MonteCarloRun& run : r.runs) {
            ASSERT_TRUE(run.float_lat_lon_deg[k].has_value());
            const double de =
                std::remainder(run.float_lat_lon_deg[k]->second - run.float_entry_lat_lon_deg.second, 360.0) * m_lon;
            const double dn = (run.float_lat_lon_deg[k]->first - run.float_entry_lat_lon_deg.first) * m_lat;
            see += de * de;
            snn += dn * dn;
        }
        const double t = r.float_rows[k].after_float_s;
        const double ratio_e = std::sqrt(see / n / float_position_variance_m2(4.0, tau_s, t));
        const double ratio_n = std::sqrt(snn / n / float_position_variance_m2(2.25, tau_s, t));
        EXPECT_NEAR(ratio_e, 1.0, 3.0 / std::sqrt(2.0 * n)) << t;
        EXPECT_NEAR(ratio_n, 1.0, 3.0 / std::sqrt(2.0 * n)) << t;
        std::printf("float +%.0f h: sample/closed-form sigma since entry E %.4f N %.4f\n", t / 3600.0, ratio_e,
                    ratio_n);
    }
}

// A run that has not reached float at a float row's time is taken where its ascent is then: against the same
// run flown here from its own (seed, run) draws with an output every second, interpolated linearly in time to
// the row's time (within 10 cm: the drawn wind changes the drift's speed by up to ~0.05 m/s^2, which a
// linear interpolation over 1 s misses by ~1 cm, and the integrator's tolerance is 1e-7). 30 s after the nominal's
// float the gas-mass error leaves some runs still ascending and others floating.
TEST(MonteCarloThroughFloat, ARunStillAscendingAtAFloatTimeIsTakenOnItsAscent) {
    const Balloon balloon = sample_balloon();
    const StandardAtmosphereField atmosphere(WindProfile::constant(15.0, 5.0));
    const AscentSimulator sim(balloon, SimulationOptions{});
    const double launch = 1172311200.0;  // 2007-02-24T10:00Z
    const PropagationModels models = test_models();
    MonteCarloOptions o;
    o.runs = 16;
    o.seed = 9;
    o.altitudes_m = {20000.0};
    o.threads = 2;
    MonteCarloFloatOptions f;
    f.model = {models.u.r0, models.v.r0, 6 * 3600.0, 6 * 3600.0, 0.0};
    f.after_float_s = {30.0, 600.0};
    o.float_phase = f;
    const Trajectory nominal = sim.run(atmosphere, launch);
    DispersionOptions dopt;
    dopt.altitudes_m = o.altitudes_m;
    const auto analytic = compute_dispersion(
        to_table(nominal.points, analytic_sensitivities(balloon, nominal.points, 11000.0)), models, dopt);
    const MonteCarloResult r = run_monte_carlo(sim, atmosphere, launch, models, analytic, o);
    ASSERT_EQ(r.float_rows.size(), 2u);
    const double t_row = r.float_rows[0].time_s;
    EXPECT_GT(r.float_rows[0].n_ascending, 0);
    EXPECT_GT(r.float_rows[0].n_floating, 0);
    EXPECT_EQ(r.float_rows[0].n_ascending + r.float_rows[0].n_floating, o.runs);
    int checked = 0;
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
        const MonteCarloRun& run = r.runs[i];
        ASSERT_TRUE(run.reached_float);
        ASSERT_TRUE(run.float_lat_lon_deg[0].has_value());
        EXPECT_EQ(run.float_drifting[0], run.float_entry_time_s <= t_row) << i;
        if (run.float_drifting[0]) continue;
        Balloon b = balloon;
        b.gas_mass_kg += run.gas_mass_error_kg;
        const ErrorDraw draw = draw_errors_along_altitude(models, balloon.launch_altitude_m - 100.0, 40000.0,
                                                          o.draw_step_m, o.seed, static_cast<int>(i));
        EXPECT_EQ(draw.dm_kg, run.gas_mass_error_kg);
        const ErrorDrawField field(atmosphere, draw, launch);
        SimulationOptions dense;
        dense.output_dt_s = 1.0;
        const Trajectory t = AscentSimulator(b, dense).run(field, launch);
        std::size_t k = 1;
        while (k < t.points.size() && t.points[k].time_s < t_row) ++k;
        ASSERT_LT(k, t.points.size());
        const TrajectoryPoint &p0 = t.points[k - 1], &p1 = t.points[k];
        const double w = (t_row - p0.time_s) / (p1.time_s - p0.time_s);
        const double lat = p0.lat_deg + w * (p1.lat_deg - p0.lat_deg), lon = p0.lon_deg + w * (p1.lon_deg - p0.lon_deg);
        EXPECT_NEAR(run.float_lat_lon_deg[0]->first, lat, 1e-6) << i;
        EXPECT_NEAR(run.float_lat_lon_deg[0]->second, lon, 1e-6) << i;
        EXPECT_LT(run.float_point_altitude_m[0], run.float_altitude_m) << i;
        ++checked;
    }
    EXPECT_EQ(checked, r.float_rows[0].n_ascending);
    std::printf("still ascending 30 s and 600 s after the nominal's float: %d and %d of %d runs\n",
                r.float_rows[0].n_ascending, r.float_rows[1].n_ascending, o.runs);
    // Ten minutes on, fewer still ascend.
    EXPECT_LT(r.float_rows[1].n_ascending, r.float_rows[0].n_ascending);
    EXPECT_EQ(r.float_rows[1].n_ascending + r.float_rows[1].n_floating, o.runs);
}
