// 1,000 Monte Carlo runs of the sample balloon (bdisp montecarlo's engine) against the baseline
// of 1,000 unperturbed ascents to the same altitude on one thread: the ratio is the cost of the
// error draws, the perturbed atmosphere and the rougher fields the integrator meets; the two-thread
// figure shows what the second core gives.

#include "model/balloon.hpp"
#include "model/monte_carlo.hpp"
#include "model/sensitivity.hpp"

#include "bench/peak_rss.hpp"

#include <benchmark/benchmark.h>

#include <string>

using namespace bdisp::model;

namespace {

struct Scenario {
    Balloon balloon = load_balloon(std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json");
    StandardAtmosphereField atmosphere{WindProfile::constant(20.0, 5.0)};
    double launch = 1172311200.0;  // 2007-02-24T10:00Z
    PropagationModels models;
    DispersionResult analytic;
    Scenario() {
        models.u = {4.0, 1700.0};
        models.v = {4.0, 1700.0};
        models.t = {0.5, 1350.0};
        models.p = {156.0, 3360.0};
        models.sigma_gas_mass_kg = 5.28;
        const AscentSimulator sim(balloon, SimulationOptions{});
        const Trajectory t = sim.run(atmosphere, launch);
        DispersionOptions o;
        o.altitudes_m = {30000.0};
        analytic =
            compute_dispersion(to_table(t.points, analytic_sensitivities(balloon, t.points, 11000.0)), models, o);
    }
};

const Scenario& scenario() {
    static const Scenario s;
    return s;
}

void BM_NominalAscents1000(benchmark::State& state) {
    const Scenario& s = scenario();
    SimulationOptions o;
    o.output_altitudes_m = {30000.0};
    o.to_altitude_m = 30000.0;
    const AscentSimulator sim(s.balloon, o);
    for (auto _ : state)
        for (int i = 0; i < 1000; ++i) benchmark::DoNotOptimize(sim.run(s.atmosphere, s.launch));
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

void BM_MonteCarlo1000(benchmark::State& state) {
    const Scenario& s = scenario();
    const AscentSimulator sim(s.balloon, SimulationOptions{});
    MonteCarloOptions o;
    o.runs = 1000;
    o.seed = 1;
    o.altitudes_m = {30000.0};
    o.threads = static_cast<int>(state.range(0));
    for (auto _ : state)
        benchmark::DoNotOptimize(run_monte_carlo(sim, s.atmosphere, s.launch, s.models, s.analytic, o));
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

}  // namespace

BENCHMARK(BM_NominalAscents1000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_MonteCarlo1000)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

BENCHMARK_MAIN();
