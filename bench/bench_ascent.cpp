// Speed of one 30 km ascent of the sample balloon (samples/balloon-dtft1.json), simulator alone,
// launch to float, on the US Standard Atmosphere with a sheared wind profile. The Monte Carlo
// check runs this 1000 times; and once with the GRIB reading of `bdisp predict --forecast`.
// Google Benchmark; see docs/benchmarks.md ("Ascent simulator").
//
//   bench_ascent [--benchmark_filter=...] [--benchmark_repetitions=N]

#include "core/datetime.hpp"
#include "model/ascent_simulator.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/sensitivity.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

using namespace bdisp;
using namespace bdisp::model;
using namespace bdisp::forecast;

namespace {

Balloon sample() { return load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json"); }

const StandardAtmosphereField& atmosphere() {
    static const StandardAtmosphereField atm(
        WindProfile({{0.0, 3.0, 1.0}, {11000.0, 35.0, -2.0}, {20000.0, 5.0, 0.0}, {32000.0, -8.0, 1.0}}));
    return atm;
}

const double launch_s = static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "bench"));

void run_ascent(benchmark::State& state, ThermalMode mode) {
    SimulationOptions o;
    o.thermal = mode;
    o.output_dt_s = 10.0;
    const AscentSimulator sim(sample(), o);
    std::size_t steps = 0;
    double float_m = 0.0;
    for (auto _ : state) {
        const Trajectory t = sim.run(atmosphere(), launch_s);
        steps = t.n_steps;
        float_m = t.float_altitude_m;
        benchmark::DoNotOptimize(t.points.data());
    }
    state.counters["steps"] = static_cast<double>(steps);
    state.counters["float_m"] = float_m;
}

void BM_AscentFullThermal(benchmark::State& state) { run_ascent(state, ThermalMode::full); }
void BM_AscentThermalOff(benchmark::State& state) { run_ascent(state, ThermalMode::air); }

void BM_AscentWithAnalyticSensitivities(benchmark::State& state) {
    const Balloon b = sample();
    const AscentSimulator sim(b, {});
    for (auto _ : state) {
        const Trajectory t = sim.run(atmosphere(), launch_s);
        const auto s = analytic_sensitivities(b, t.points, 11019.0);
        benchmark::DoNotOptimize(s.data());
    }
}

void BM_NumericSensitivities(benchmark::State& state) {
    const Balloon b = sample();
    SimulationOptions o;
    for (double z = 1000.0; z <= 29000.0; z += 1000.0) o.output_altitudes_m.push_back(z);
    const AscentSimulator sim(b, o);
    const Trajectory t = sim.run(atmosphere(), launch_s);
    for (auto _ : state) {
        const auto s = numeric_sensitivities(sim, atmosphere(), launch_s, t.points);
        benchmark::DoNotOptimize(s.data());
    }
}

// `bdisp predict --forecast` without the CSV: decode the real IFS model-level file (550 messages,
// ../shared/realdata) on the default 13 x 13 lattice, build the field, fly to float. Skipped when
// the file is absent.
void BM_PredictWithIfsForecast(benchmark::State& state) {
    const char* env = std::getenv("BDISP_REALDATA");
    const std::filesystem::path grib = std::filesystem::path(env != nullptr ? env : BDISP_REALDATA_DIR) /
                                       "ecmwf__metview-python__forecast_ml.grib";
    if (!std::filesystem::exists(grib)) {
        state.SkipWithError("../shared/realdata/ecmwf__metview-python__forecast_ml.grib is absent");
        return;
    }
    const Balloon b = sample();
    const UtcSeconds launch = parse_iso8601("2018-11-15T12:00Z", "bench");
    for (auto _ : state) {
        const AreaAtmosphereField field(
            load_forecast_lattice({grib}, b.launch_lat_deg, b.launch_lon_deg, launch, b.launch_altitude_m));
        const Trajectory t = AscentSimulator(b, {}).run(field, static_cast<double>(launch));
        benchmark::DoNotOptimize(t.points.data());
    }
}

}  // namespace

BENCHMARK(BM_PredictWithIfsForecast)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_AscentFullThermal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AscentThermalOff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AscentWithAnalyticSensitivities)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NumericSensitivities)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
