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

void BM_LinCov(benchmark::State& state) {
    const Scenario& s = scenario();
    LinCovOptions o;
    o.step_s = static_cast<double>(state.range(0));
    for (auto _ : state) benchmark::DoNotOptimize(lincov_dispersion(s.simulator, s.atmosphere, launch_s, s.models, o));
}

// The two parts of BM_LinCov: the nominal ascent and its Jacobians (LinCovPlan), then the covariance
// steps for one set of error models (what the parameter band repeats per draw).
void BM_LinCovPlan(benchmark::State& state) {
    const Scenario& s = scenario();
    LinCovOptions o;
    o.step_s = static_cast<double>(state.range(0));
    for (auto _ : state) benchmark::DoNotOptimize(LinCovPlan(s.simulator, s.atmosphere, launch_s, o));
}

void BM_LinCovPropagate(benchmark::State& state) {
    const Scenario& s = scenario();
    LinCovOptions o;
    o.step_s = static_cast<double>(state.range(0));
    const LinCovPlan plan(s.simulator, s.atmosphere, launch_s, o);
    for (auto _ : state) benchmark::DoNotOptimize(plan.propagate(s.models));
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

BENCHMARK(BM_LinCov)->Arg(10)->Arg(30)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinCovPlan)->Arg(10)->Arg(30)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinCovPropagate)->Arg(10)->Arg(30)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Eq10Recursion)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneSimulatedAscent)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
