// Eq. (10) with the east-north covariance for every altitude of a 3,000-step ascent: the O(N)
// recursion of the exponential kernel against the general O(N²) quadrature (the baseline).

#include "model/error_propagation.hpp"

#include "bench/peak_rss.hpp"

#include <benchmark/benchmark.h>

#include <cmath>

using namespace bdisp::model;

namespace {

AscentSamples ascent(std::size_t n) {
    AscentSamples a;
    for (std::size_t i = 0; i < n; ++i) {
        const double z = 30000.0 * static_cast<double>(i) / static_cast<double>(n - 1);
        a.altitude_m.push_back(z);
        a.v_east_m_s.push_back(10.0 + 30.0 * std::exp(-std::pow((z - 11500.0) / 4500.0, 2)));
        a.v_north_m_s.push_back(3.0);
        a.v_up_m_s.push_back(5.0 + 0.5 * std::sin(z / 3000.0));
        a.dvz_dp.push_back(-5.0 / (6.0 * 101325.0 * std::exp(-z / 7000.0)));
        a.dvz_dt.push_back(0.01);
        a.dvz_dm.push_back(0.003);
    }
    return a;
}

PropagationModels models() {
    PropagationModels m;
    m.u = {4.0, 1200.0};
    m.v = {4.0, 1200.0};
    m.t = {0.6, 1000.0};
    m.p = {150.0, 3000.0};
    m.sigma_gas_mass_kg = 5.28;
    return m;
}

void run(benchmark::State& state, Quadrature q) {
    const AscentSamples a = ascent(static_cast<std::size_t>(state.range(0)));
    const PropagationModels m = models();
    for (auto _ : state) benchmark::DoNotOptimize(propagate_errors(a, m, q));
    state.SetComplexityN(state.range(0));
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}

void BM_Eq10_Recursive(benchmark::State& s) { run(s, Quadrature::recursive); }

// The overload that writes into a buffer kept across calls (a sweep or a Monte Carlo repeats Eq. 10).
void BM_Eq10_RecursiveReusedBuffer(benchmark::State& state) {
    const AscentSamples a = ascent(static_cast<std::size_t>(state.range(0)));
    const PropagationModels m = models();
    std::vector<PositionErrorTerms> out;
    for (auto _ : state) {
        propagate_errors(a, m, Quadrature::recursive, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.counters["peak_rss_MiB"] = bdisp::bench::peak_rss_mib();
}
void BM_Eq10_General(benchmark::State& s) { run(s, Quadrature::general); }

}  // namespace

BENCHMARK(BM_Eq10_Recursive)->Arg(3000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Eq10_RecursiveReusedBuffer)->Arg(3000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Eq10_General)->Arg(3000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
