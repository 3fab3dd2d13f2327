#include "core/error.hpp"
#include "stats/error_accumulator.hpp"
#include "stats/exponential_fit.hpp"
#include "stats/lead_statistics.hpp"
#include "tests/stats/synthetic_pairs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

using namespace bdisp;
using namespace bdisp::stats;
using synthetic::SyntheticPair;

namespace {

constexpr UtcSeconds day_s = 86400;

StatsOptions small_options() {
    StatsOptions o;
    o.zmin_m = 200.0;  // above the 1000 hPa level (111 m in USSA 1976)
    o.zmax_m = 35000.0;
    o.dz_m = 100.0;
    o.max_lag_m = 15000.0;
    o.n_bootstrap = 30;
    return o;
}

std::vector<SyntheticPair> make_pairs(
    int n, std::uint64_t seed, double jitter_m = 0.0,
    std::array<synthetic::ErrorTruth, n_variables> truth = synthetic::default_truths(), double rho_uv = 0.0) {
    const auto levels = synthetic::era5_ussa_levels();
    std::vector<SyntheticPair> out;
    for (int i = 0; i < n; ++i)
        out.push_back(synthetic::make_pair(levels, truth, 946684800 + i * day_s, 18.0, seed, jitter_m, rho_uv));
    return out;
}

void expect_close(double a, double b, double rel, const std::string& what) {
    if (std::isnan(a) || std::isnan(b)) {
        EXPECT_EQ(std::isnan(a), std::isnan(b)) << what;
        return;
    }
    EXPECT_NEAR(a, b, rel * std::max(1.0, std::abs(b))) << what;
}

}  // namespace

// The streaming levels estimator (means removed at the end from per-level sums) equals a
// two-pass computation over errors kept in memory: first the per-level means, then the centred
// products of every pair of levels binned by altitude difference.
TEST(LevelsEstimator, EqualsTwoPassComputationOverStoredErrors) {
    const auto o = small_options();
    const auto pairs = make_pairs(60, 11, 250.0);
    ErrorAccumulator acc(o);
    for (const auto& p : pairs) ASSERT_EQ(acc.add(p.forecast, p.analysis), PairStatus::used);
    // Two passes. Errors straight from the profiles (same altitudes in fc and an by construction).
    const std::size_t nk = pairs[0].analysis.levels.size();
    const int nl = o.n_lags();
    for (std::size_t v = 0; v < n_variables; ++v) {
        auto err = [&](const SyntheticPair& p, std::size_t k) {
            const auto& f = p.forecast.levels[k];
            const auto& a = p.analysis.levels[k];
            const double d[] = {f.u_m_s - a.u_m_s, f.v_m_s - a.v_m_s, f.temperature_k - a.temperature_k,
                                f.pressure_pa - a.pressure_pa};
            return d[v];
        };
        auto inside = [&](const SyntheticPair& p, std::size_t k) {
            return p.analysis.levels[k].altitude_m >= o.zmin_m && p.analysis.levels[k].altitude_m <= o.zmax_m;
        };
        std::vector<double> m(nk, 0.0), n(nk, 0.0);
        for (const auto& p : pairs)
            for (std::size_t k = 0; k < nk; ++k)
                if (inside(p, k)) {
                    m[k] += err(p, k);
                    n[k] += 1;
                }
        for (std::size_t k = 0; k < nk; ++k)
            if (n[k] > 0) m[k] /= n[k];
        std::map<std::pair<std::size_t, std::size_t>, double> joint;
        for (const auto& p : pairs)
            for (std::size_t a = 0; a < nk; ++a)
                for (std::size_t b = a; b < nk; ++b)
                    if (inside(p, a) && inside(p, b)) joint[{a, b}] += 1;
        std::vector<double> num(static_cast<std::size_t>(nl), 0.0), den(num), cnt(num), lag(num);
        for (const auto& p : pairs)
            for (std::size_t a = 0; a < nk; ++a)
                for (std::size_t b = a; b < nk; ++b) {
                    if (!inside(p, a) || !inside(p, b)) continue;
                    const double d = p.analysis.levels[b].altitude_m - p.analysis.levels[a].altitude_m;
                    const auto l = static_cast<std::size_t>(std::floor(d / o.dz_m + 0.5));
                    if (l >= num.size()) continue;
                    num[l] += (err(p, a) - m[a]) * (err(p, b) - m[b]);
                    den[l] += 1.0 - 1.0 / n[a] - 1.0 / n[b] + joint[{a, b}] / (n[a] * n[b]);
                    cnt[l] += 1;
                    lag[l] += d;
                }
        const auto s = acc.summary(Estimator::levels);
        const auto& acf = s.acf[v];
        int populated = 0;
        for (std::size_t l = 0; l < num.size(); ++l) {
            EXPECT_EQ(acf.n_products[l], cnt[l]) << l;
            if (cnt[l] == 0) {
                EXPECT_TRUE(std::isnan(acf.r[l]));
                continue;
            }
            ++populated;
            expect_close(acf.r[l], num[l] / den[l], 1e-9, "R at bin " + std::to_string(l));
            expect_close(acf.lag_m[l], lag[l] / cnt[l], 1e-12, "lag at bin " + std::to_string(l));
        }
        EXPECT_GT(populated, 100);
    }
}

// The grid estimator (FFT lag products, mean removed at the end) equals the two-pass centred sum
// over the stored grid errors divided by (N - 1)(G - l); its covariance equals the sample covariance.
TEST(GridEstimator, EqualsTwoPassComputationOverStoredErrors) {
    const auto o = small_options();
    const auto pairs = make_pairs(40, 12);
    ErrorAccumulator acc(o);
    std::vector<GridErrors> stored;
    for (const auto& p : pairs) {
        acc.add(p.forecast, p.analysis);
        stored.push_back(grid_errors(p.forecast, p.analysis, o));
    }
    const auto s = acc.summary(Estimator::grid);
    const int g = o.n_grid(), nl = o.n_lags();
    const double n = static_cast<double>(pairs.size());
    for (std::size_t v = 0; v < n_variables; ++v) {
        std::vector<double> m(static_cast<std::size_t>(g), 0.0);
        for (const auto& e : stored)
            for (int c = 0; c < g; ++c) m[static_cast<std::size_t>(c)] += e[v][static_cast<std::size_t>(c)] / n;
        for (int l = 0; l < nl; l += 7) {
            double sum = 0.0;
            for (const auto& e : stored)
                for (int c = 0; c + l < g; ++c)
                    sum += (e[v][static_cast<std::size_t>(c)] - m[static_cast<std::size_t>(c)]) *
                           (e[v][static_cast<std::size_t>(c + l)] - m[static_cast<std::size_t>(c + l)]);
            expect_close(s.acf[v].r[static_cast<std::size_t>(l)], sum / ((n - 1) * (g - l)), 1e-9, "grid R");
            EXPECT_DOUBLE_EQ(s.acf[v].lag_m[static_cast<std::size_t>(l)], l * o.dz_m);
        }
        const auto cov = acc.covariance(all_variables[v]);
        for (int a = 0; a < g; a += 37)
            for (int b = 0; b < g; b += 23) {
                double c = 0.0;
                for (const auto& e : stored)
                    c += (e[v][static_cast<std::size_t>(a)] - m[static_cast<std::size_t>(a)]) *
                         (e[v][static_cast<std::size_t>(b)] - m[static_cast<std::size_t>(b)]);
                expect_close(cov(a, b), c / (n - 1), 1e-9, "covariance");
            }
    }
}

// Accumulators over three interleaved parts, merged, give what one pass over everything gives:
// the same curves, altitude statistics, bootstrap replicates and covariance, to rounding.
TEST(ErrorAccumulator, MergeOfPartsEqualsOnePass) {
    const auto o = small_options();
    const auto pairs = make_pairs(90, 13, 200.0);
    ErrorAccumulator all(o), merged(o);
    std::vector<ErrorAccumulator> parts(3, ErrorAccumulator(o));
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        all.add(pairs[i].forecast, pairs[i].analysis);
        parts[(i / 5) % 3].add(pairs[i].forecast, pairs[i].analysis);  // runs of 5 days: blocks split across parts
    }
    for (const auto& p : parts) merged.merge(p);
    EXPECT_EQ(merged.n_used(), all.n_used());
    EXPECT_EQ(merged.first_base_time(), all.first_base_time());
    EXPECT_EQ(merged.last_base_time(), all.last_base_time());
    for (auto est : {Estimator::levels, Estimator::grid}) {
        const auto a = all.summary(est), b = merged.summary(est);
        expect_close(b.corr_uv, a.corr_uv, 1e-10, "corr_uv");
        expect_close(b.corr_tp, a.corr_tp, 1e-10, "corr_tp");
        for (std::size_t v = 0; v < n_variables; ++v) {
            for (std::size_t l = 0; l < a.acf[v].r.size(); ++l) {
                expect_close(b.acf[v].r[l], a.acf[v].r[l], 1e-10, "R");
                EXPECT_EQ(b.acf[v].n_products[l], a.acf[v].n_products[l]);
            }
            for (std::size_t c = 0; c < a.by_altitude[v].mean.size(); ++c) {
                expect_close(b.by_altitude[v].mean[c], a.by_altitude[v].mean[c], 1e-10, "bias");
                expect_close(b.by_altitude[v].sd[c], a.by_altitude[v].sd[c], 1e-10, "sd");
            }
            const auto ra = all.bootstrap_acf(est, all_variables[v]), rb = merged.bootstrap_acf(est, all_variables[v]);
            ASSERT_EQ(ra.size(), 30u);
            for (std::size_t r = 0; r < ra.size(); ++r)
                for (std::size_t l = 0; l < ra[r].size(); l += 3) expect_close(rb[r][l], ra[r][l], 1e-9, "replicate");
        }
    }
    EXPECT_LT((merged.covariance(Variable::p) - all.covariance(Variable::p)).cwiseAbs().maxCoeff(),
              1e-9 * all.covariance(Variable::p).cwiseAbs().maxCoeff());
}

// What another process sends (to_bytes) merges as the accumulator itself would: the merged
// summaries, bootstrap replicates and covariance are those of merge() to the bit.
TEST(ErrorAccumulator, MergeOfBytesEqualsMergeOfTheAccumulator) {
    const auto o = small_options();
    const auto pairs = make_pairs(90, 13, 200.0);
    std::vector<ErrorAccumulator> parts(2, ErrorAccumulator(o));
    for (std::size_t i = 0; i < pairs.size(); ++i) parts[i % 2].add(pairs[i].forecast, pairs[i].analysis);
    ErrorAccumulator direct = parts[0], via_bytes = parts[0];
    direct.merge(parts[1]);
    via_bytes.merge_bytes(parts[1].to_bytes());
    EXPECT_EQ(via_bytes.n_used(), direct.n_used());
    EXPECT_EQ(via_bytes.n_not_covering(), direct.n_not_covering());
    EXPECT_EQ(via_bytes.first_base_time(), direct.first_base_time());
    for (auto est : {Estimator::levels, Estimator::grid}) {
        const auto a = direct.summary(est), b = via_bytes.summary(est);
        for (std::size_t v = 0; v < n_variables; ++v) {
            EXPECT_EQ(b.acf[v].r.size(), a.acf[v].r.size());
            for (std::size_t l = 0; l < a.acf[v].r.size(); ++l)
                if (!std::isnan(a.acf[v].r[l])) {
                    EXPECT_EQ(b.acf[v].r[l], a.acf[v].r[l]);
                }
            EXPECT_EQ(b.by_altitude[v].n, a.by_altitude[v].n);
            EXPECT_EQ(via_bytes.bootstrap_acf(est, all_variables[v]).size(), 30u);
            const auto ra = direct.bootstrap_acf(est, all_variables[v]),
                       rb = via_bytes.bootstrap_acf(est, all_variables[v]);
            for (std::size_t r = 0; r < ra.size(); ++r)
                for (std::size_t l = 0; l < ra[r].size(); ++l)
                    if (!std::isnan(ra[r][l])) {
                        EXPECT_EQ(rb[r][l], ra[r][l]);
                    }
        }
    }
    EXPECT_EQ(via_bytes.covariance(Variable::p), direct.covariance(Variable::p));
    // An empty accumulator (a rank with no pair) merges as nothing; bytes cut short are one error.
    ErrorAccumulator empty(o);
    via_bytes.merge_bytes(empty.to_bytes());
    EXPECT_EQ(via_bytes.n_used(), direct.n_used());
    const std::string bytes = parts[1].to_bytes();
    EXPECT_THROW(via_bytes.merge_bytes(bytes.substr(0, bytes.size() / 2)), DataError);
}

// Memory is fixed by the options and the level set: it does not grow with the pairs added.
TEST(ErrorAccumulator, MemoryDoesNotGrowWithThePairs) {
    const auto o = small_options();
    const auto pairs = make_pairs(400, 14);
    ErrorAccumulator acc(o);
    // Bootstrap storage is allocated as blocks are buffered (16 slots) and first flushed: measure
    // after 130 days (7-day blocks: a flush at day 112), then add more than twice as many pairs.
    static_assert(detail::BlockBootstrap::n_slots * 7 < 130);
    for (std::size_t i = 0; i < 130; ++i) acc.add(pairs[i].forecast, pairs[i].analysis);
    const auto after_130 = acc.state_bytes();
    for (std::size_t i = 130; i < pairs.size(); ++i) acc.add(pairs[i].forecast, pairs[i].analysis);
    EXPECT_EQ(acc.state_bytes(), after_130);
    EXPECT_GT(after_130, 100000u);
}

// The bootstrap depends on the pairs and the seed only: another order of the same pairs gives the
// same replicates to rounding, another seed other replicates.
TEST(ErrorAccumulator, BootstrapIsDeterministicAndOrderFree) {
    auto o = small_options();
    const auto pairs = make_pairs(50, 15);
    ErrorAccumulator fwd(o), rev(o);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
        fwd.add(pairs[i].forecast, pairs[i].analysis);
        rev.add(pairs[pairs.size() - 1 - i].forecast, pairs[pairs.size() - 1 - i].analysis);
    }
    o.seed += 1;
    ErrorAccumulator other(o);
    for (const auto& p : pairs) other.add(p.forecast, p.analysis);
    const auto a = fwd.bootstrap_acf(Estimator::levels, Variable::u);
    const auto b = rev.bootstrap_acf(Estimator::levels, Variable::u);
    const auto c = other.bootstrap_acf(Estimator::levels, Variable::u);
    double diff_seed = 0.0;
    const std::size_t l = 3;  // 300 m: a bin with products (the 37 levels are >= 200 m apart)
    for (std::size_t r = 0; r < a.size(); ++r) {
        ASSERT_TRUE(std::isfinite(a[r][l]));
        expect_close(b[r][l], a[r][l], 1e-10, "reversed order");
        diff_seed += std::abs(c[r][l] - a[r][l]);
    }
    EXPECT_GT(diff_seed, 0.0);
}

// Injected bias b(z) = 0.5 + 1e-4 z (m/s) is what the by-altitude mean returns, within 4.5
// standard errors at every level; the standard deviation is sqrt(R0). The per-altitude mean is
// removed exactly: R(dz) with the bias equals R(dz) of the same errors without it, to rounding.
TEST(ErrorAccumulator, RecoversInjectedBiasAndStandardDeviation) {
    auto truth = synthetic::default_truths();
    truth[0].bias0 = 0.5;
    truth[0].bias_slope_per_m = 1e-4;
    const auto pairs = make_pairs(400, 16, 0.0, truth);
    const auto unbiased = make_pairs(400, 16);
    ErrorAccumulator acc(small_options()), ref(small_options());
    for (const auto& p : pairs) acc.add(p.forecast, p.analysis);
    for (const auto& p : unbiased) ref.add(p.forecast, p.analysis);
    for (auto est : {Estimator::levels, Estimator::grid}) {
        const auto s = acc.summary(est);
        const auto s_ref = ref.summary(est);
        for (std::size_t l = 0; l < s.acf[0].r.size(); ++l)
            expect_close(s.acf[0].r[l], s_ref.acf[0].r[l], 1e-8, "R with and without bias");
        const auto& b = s.by_altitude[0];
        const double se = std::sqrt(4.0 / 400.0);
        for (std::size_t k = 0; k < b.mean.size(); ++k) {
            if (b.n[k] == 0) continue;
            const double z = b.altitude_m[k];
            if (est == Estimator::levels) {
                EXPECT_NEAR(b.mean[k], 0.5 + 1e-4 * z, 4.5 * se) << z;
                EXPECT_NEAR(b.sd[k], 2.0, 4.5 * 2.0 / std::sqrt(2.0 * 400.0)) << z;
            }
        }
        // R(0) of the levels estimator is R0 = 4, not R0 + b^2. (The grid's R(0) is lower:
        // interpolation between sparse levels lowers the variance between them.)
        if (est == Estimator::levels) {
            EXPECT_NEAR(s.acf[0].r[0], 4.0, 0.25);
        }
    }
}

TEST(ErrorAccumulator, MeasuresTheLagZeroCrossCorrelation) {
    auto truth = synthetic::default_truths();
    truth[1] = truth[0];
    const auto pairs = make_pairs(300, 17, 0.0, truth, 0.6);
    ErrorAccumulator acc(small_options());
    for (const auto& p : pairs) acc.add(p.forecast, p.analysis);
    const auto s = acc.summary(Estimator::levels);
    EXPECT_NEAR(s.corr_uv, 0.6, 0.05);
    EXPECT_NEAR(s.corr_tp, 0.0, 0.06);
    EXPECT_NEAR(acc.summary(Estimator::grid).corr_uv, 0.6, 0.05);
}

TEST(ErrorAccumulator, CountsThePairsItLeavesOut) {
    const auto o = small_options();
    auto pairs = make_pairs(6, 18);
    pairs[1].analysis.levels.resize(20);                                    // stops near 13 km: does not cover 35 km
    pairs[2].forecast.levels[3].altitude_m = -1.0;                          // not increasing
    pairs[3].analysis.levels.erase(pairs[3].analysis.levels.begin() + 10);  // a level missing
    pairs[4].analysis.levels[5].pressure_pa += 100.0;                       // another pressure level
    ErrorAccumulator acc(o);
    std::vector<PairStatus> st;
    for (const auto& p : pairs) st.push_back(acc.add(p.forecast, p.analysis));
    EXPECT_EQ(st[0], PairStatus::used);
    EXPECT_EQ(st[1], PairStatus::not_covering);
    EXPECT_EQ(st[2], PairStatus::invalid);
    EXPECT_EQ(st[3], PairStatus::level_set_differs);
    EXPECT_EQ(st[4], PairStatus::level_set_differs);
    EXPECT_EQ(st[5], PairStatus::used);
    EXPECT_EQ(acc.n_used(), 2);
    EXPECT_EQ(acc.n_not_covering(), 1);
    EXPECT_EQ(acc.n_invalid(), 1);
    EXPECT_EQ(acc.n_level_set_differs(), 2);
}

TEST(ErrorAccumulator, RefusesToMergeDifferentOptions) {
    auto o = small_options();
    ErrorAccumulator a(o);
    o.dz_m = 200.0;
    ErrorAccumulator b(o);
    EXPECT_THROW(a.merge(b), DataError);
    o.dz_m = 0.0;
    EXPECT_THROW(ErrorAccumulator{o}, DataError);
}

TEST(ErrorModelFit, SaysHowManyPairsAreNeeded) {
    const auto pairs = make_pairs(10, 19);
    ErrorAccumulator acc(small_options());
    for (const auto& p : pairs) acc.add(p.forecast, p.analysis);
    try {
        fit_error_model(acc, Variable::u, Estimator::levels);
        FAIL();
    } catch (const FitError& e) {
        EXPECT_EQ(e.reason(), FitError::Reason::too_few_pairs);
        EXPECT_NE(std::string(e.what()).find("10 forecast-analysis pair(s), a fit needs at least 30"),
                  std::string::npos)
            << e.what();
    }
}

TEST(ErrorAccumulator, AnEstimatorTurnedOffIsNotAccumulated) {
    auto o = small_options();
    o.levels_estimator = false;
    const auto pairs = make_pairs(5, 20);
    ErrorAccumulator acc(o);
    for (const auto& p : pairs) acc.add(p.forecast, p.analysis);
    EXPECT_THROW(acc.summary(Estimator::levels), DataError);
    EXPECT_EQ(acc.summary(Estimator::grid).n_pairs, 5);
    o.grid_estimator = false;
    EXPECT_THROW(ErrorAccumulator{o}, DataError);
}

// What the CLI stores for a lead: every model when there are enough pairs; with too few, nothing
// fitted and one sentence per model left out, saying how many pairs are needed.
TEST(LeadStatistics, FitsEveryModelOrSaysWhyNot) {
    const auto o = small_options();
    const auto few = make_pairs(10, 21), many = make_pairs(150, 22);
    ErrorAccumulator a(o), b(o);
    for (const auto& p : few) a.add(p.forecast, p.analysis);
    for (const auto& p : many) b.add(p.forecast, p.analysis);
    const auto sa = lead_statistics(a, 18.0);
    EXPECT_FALSE(sa.complete());
    EXPECT_TRUE(sa.models.empty());
    ASSERT_EQ(sa.problems.size(), 8u);
    EXPECT_EQ(sa.problems[0], "lead 18 h, u (levels): 10 forecast-analysis pair(s), a fit needs at least 30");
    EXPECT_EQ(sa.summaries.size(), 2u);  // the empirical statistics are there all the same
    const auto sb = lead_statistics(b, 18.0);
    EXPECT_TRUE(sb.complete()) << (sb.problems.empty() ? "" : sb.problems[0]);
    ASSERT_EQ(sb.models.size(), 8u);
    EXPECT_EQ(sb.models[0].estimator, Estimator::levels);
    EXPECT_EQ(sb.models[4].estimator, Estimator::grid);
    EXPECT_EQ(sb.models[3].variable, Variable::p);
    EXPECT_EQ(sb.n_used, 150);
    EXPECT_EQ(sb.covariance[0].rows(), o.n_grid());
    EXPECT_EQ(sb.grid_altitudes_m.size(), static_cast<std::size_t>(o.n_grid()));
}
