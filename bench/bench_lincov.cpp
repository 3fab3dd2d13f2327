// LinCov for the sample balloon's ascent (model/lincov.hpp) against its two baselines in the same
// run: the Eq. (10) recursion on the same nominal ascent (sensitivities given) and one simulated
// ascent (the unit a Monte Carlo pays per run). Standard atmosphere with the Arbatax wind
// profile, launch 2007-02-24 10 UTC, the synth lead-18 h statistics.

#include "model/balloon.hpp"
#include "model/lincov.hpp"
#include "model/profile_csv.hpp"
#include "model/sensitivity.hpp"

#include <benchmark/benchmark.h>

#include <filesystem>

using namespace bdisp::model;

namespace {

const double launch_s = 1172311200.0;  // 2007-02-24T10:00Z

struct Scenario {
    Balloon balloon = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    StandardAtmosphereField atmosphere{
        read_wind_profile_csv(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/wind-profile-arbatax.csv")};
    AscentSimulator simulator{balloon, SimulationOptions{}};
    PropagationModels models;
    Scenario() {
        const double l = 18, w = 1.3 + 0.085 * l, t = 0.5 + 0.012 * l, p = 8 + 0.25 * l;
        models.u = {w * w / 2, 1500 + 10 * l};
        models.v = {w * w / 2, 1500 + 10 * l};
        models.t = {t * t, 1200 + 8 * l};
        models.p = {p * p, 3000 + 20 * l};
        models.sigma_gas_mass_kg = balloon.gas_mass_kg * 0.02 / 3.0;
    }
};

const Scenario& scenario() {
    static const Scenario s;
    return s;
}

// range(0): the step, s; range(1): 0 the analytic Jacobian (the default), 1 the previous central
// differences of the right-hand side (LinCovJacobian::central_differences); range(2), where given: 0 the
// block propagation (the default), 1 the previous dense one on the 13 states (LinCovPropagation::dense),
// measured in the same run.
LinCovOptions options_of(const benchmark::State& state) {
    LinCovOptions o;
    o.step_s = static_cast<double>(state.range(0));
    o.jacobian = state.range(1) == 0 ? LinCovJacobian::analytic : LinCovJacobian::central_differences;
    if (state.range(2) != 0) o.propagation = LinCovPropagation::dense;
    return o;
}

void BM_LinCov(benchmark::State& state) {
    const Scenario& s = scenario();
    const LinCovOptions o = options_of(state);
    for (auto _ : state) benchmark::DoNotOptimize(lincov_dispersion(s.simulator, s.atmosphere, launch_s, s.models, o));
}

// The two parts of BM_LinCov: the nominal ascent and its Jacobians (LinCovPlan), then the covariance
// steps for one set of error models (what the parameter band repeats per draw).
void BM_LinCovPlan(benchmark::State& state) {
    const Scenario& s = scenario();
    const LinCovOptions o = options_of(state);
    for (auto _ : state) benchmark::DoNotOptimize(LinCovPlan(s.simulator, s.atmosphere, launch_s, o));
}

void BM_LinCovPropagate(benchmark::State& state) {
    const Scenario& s = scenario();
    LinCovOptions o;
    o.step_s = static_cast<double>(state.range(0));
    if (state.range(1) != 0) o.propagation = LinCovPropagation::dense;
    const LinCovPlan plan(s.simulator, s.atmosphere, launch_s, o);
    for (auto _ : state) benchmark::DoNotOptimize(plan.propagate(s.models));
}

// What a launch of the window's sweep pays for the dispersion (tools/cmd_window.cpp, disperse, montecarlo):
// LinCov and the gas-mass mixture's 16 re-flown LinCov nodes (compute_lincov_dispersion), the ellipse at
// 25 km; range(0) as range(2) above, 0 blocks, 1 dense.
void BM_LinCovWithMixture(benchmark::State& state) {
    const Scenario& s = scenario();
    LinCovOptions o;
    if (state.range(0) != 0) o.propagation = LinCovPropagation::dense;
    DispersionOptions d;
    d.altitudes_m = {25000.0};
    for (auto _ : state)
        benchmark::DoNotOptimize(compute_lincov_dispersion(s.simulator, s.atmosphere, launch_s, s.models, d, o));
}

void BM_Eq10Recursion(benchmark::State& state) {
    const Scenario& s = scenario();
    const Trajectory t = s.simulator.run(s.atmosphere, launch_s);
    const auto sens = analytic_sensitivities(s.balloon, t.points, 11000.0);
    const TrajectoryTable table = to_table(t.points, sens);
    for (auto _ : state) benchmark::DoNotOptimize(compute_dispersion(table, s.models, DispersionOptions{}));
}

void BM_OneSimulatedAscent(benchmark::State& state) {
    const Scenario& s = scenario();
    for (auto _ : state) benchmark::DoNotOptimize(s.simulator.run(s.atmosphere, launch_s));
}

}  // namespace

BENCHMARK(BM_LinCov)
    ->Args({10, 0, 0})
    ->Args({10, 0, 1})
    ->Args({10, 1, 1})
    ->Args({30, 0, 0})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinCovPlan)->Args({10, 0, 0})->Args({10, 1, 0})->Args({30, 0, 0})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinCovPropagate)->Args({10, 0})->Args({10, 1})->Args({30, 0})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinCovWithMixture)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Eq10Recursion)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneSimulatedAscent)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
