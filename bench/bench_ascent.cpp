// Speed of one 30 km ascent of the sample balloon (samples/balloon-dtft1.json), simulator alone,
// launch to float, on the US Standard Atmosphere with a sheared wind profile. The Monte Carlo
// check runs this 1000 times; and once with the GRIB reading of `bdisp predict --forecast`.
// Google Benchmark; see docs/benchmarks.md ("Ascent simulator").
//
//   bench_ascent [--benchmark_filter=...] [--benchmark_repetitions=N]

#include "core/allocator.hpp"
#include "core/datetime.hpp"
#include "forecast/forecast_profiles.hpp"
#include "ingest/grib_file.hpp"
#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"

#include "bench/peak_rss.hpp"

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
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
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
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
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
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

std::filesystem::path ifs_file() {
    const char* env = std::getenv("BDISP_REALDATA");
    return std::filesystem::path(env != nullptr ? env : BDISP_REALDATA_DIR) / "ecmwf__metview-python__forecast_ml.grib";
}

const UtcSeconds ifs_launch = parse_iso8601("2018-11-15T12:00Z", "bench");

// The allocator settings of the bdisp binary (core/allocator.hpp), so that the decode is timed as
// `bdisp predict` runs it.
const bool allocator_tuned = (bdisp::tune_allocator(), true);

// `bdisp predict --forecast` without the CSV: decode the real IFS model-level file (550 messages,
// ../shared/realdata) on the default 13 x 13 lattice, build the field, fly to float. Skipped when
// the file is absent.
void BM_PredictWithIfsForecast(benchmark::State& state) {
    const auto grib = ifs_file();
    if (!std::filesystem::exists(grib)) {
        state.SkipWithError("../shared/realdata/ecmwf__metview-python__forecast_ml.grib is absent");
        return;
    }
    const Balloon b = sample();
    for (auto _ : state) {
        const AreaAtmosphereField field(
            load_forecast_lattice({grib}, b.launch_lat_deg, b.launch_lon_deg, ifs_launch, b.launch_altitude_m));
        const Trajectory t = AscentSimulator(b, {}).run(field, static_cast<double>(ifs_launch));
        benchmark::DoNotOptimize(t.points.data());
    }
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

// A sweep of launches from one decode (ForecastLatticeSet, what a launch-window sweep does): per
// launch, the shared field of its run and one flight to float with the analytic sensitivities.
void BM_PredictPerLaunchFromOneDecode(benchmark::State& state) {
    const auto grib = ifs_file();
    if (!std::filesystem::exists(grib)) {
        state.SkipWithError("../shared/realdata/ecmwf__metview-python__forecast_ml.grib is absent");
        return;
    }
    const Balloon b = sample();
    const ForecastLatticeSet set = decode_forecast_lattices(
        {grib}, b.launch_lat_deg, b.launch_lon_deg, ifs_launch - 3 * 3600, ifs_launch + 3 * 3600, b.launch_altitude_m);
    const AscentSimulator sim(b, {});
    UtcSeconds launch = ifs_launch - 3 * 3600;
    for (auto _ : state) {
        const auto field = set.field_for(launch);
        const Trajectory t = sim.run(*field, static_cast<double>(launch));
        const auto s = analytic_sensitivities(b, t.points, 11019.0);
        benchmark::DoNotOptimize(s.data());
        launch = launch >= ifs_launch + 3 * 3600 ? ifs_launch - 3 * 3600 : launch + 3600;  // hourly launches
    }
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

// The baseline of the same run: every message of the file opened by ecCodes and its values decoded
// (what a reader that decodes whole fields pays before any interpolation).
void BM_IfsFileFullDecodeLoop(benchmark::State& state) {
    const auto grib = ifs_file();
    if (!std::filesystem::exists(grib)) {
        state.SkipWithError("../shared/realdata/ecmwf__metview-python__forecast_ml.grib is absent");
        return;
    }
    std::vector<double> values;
    for (auto _ : state) {
        bdisp::ingest::GribFile f(grib);
        while (auto m = f.next()) {
            std::size_t n = 0;
            codes_get_size(m->get(), "values", &n);
            values.resize(n);
            codes_get_double_array(m->get(), "values", values.data(), &n);
            benchmark::DoNotOptimize(values.data());
        }
    }
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

}  // namespace

BENCHMARK(BM_IfsFileFullDecodeLoop)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PredictWithIfsForecast)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PredictPerLaunchFromOneDecode)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_AscentFullThermal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AscentThermalOff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AscentWithAnalyticSensitivities)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NumericSensitivities)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
