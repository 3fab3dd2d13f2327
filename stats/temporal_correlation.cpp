#include "stats/temporal_correlation.hpp"

#include "core/error.hpp"
#include "core/wire.hpp"
#include "stats/block_bootstrap.hpp"
#include "stats/exponential_fit.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <tuple>

namespace bdisp::stats {

std::pair<double, double> fit_temporal_tau(const std::vector<double>& lag_h, const std::vector<double>& rho,
                                           const std::vector<double>& weight) {
    double w_sum = 0.0;
    for (std::size_t i = 0; i < lag_h.size(); ++i)
        if (weight[i] > 0.0 && std::isfinite(rho[i])) w_sum += weight[i];
    if (!(w_sum > 0.0)) throw DataError("no lag with pairs to fit the correlation in time");
    auto cost = [&](double log_tau) {
        const double tau = std::exp(log_tau);
        double s = 0.0;
        for (std::size_t i = 0; i < lag_h.size(); ++i)
            if (weight[i] > 0.0 && std::isfinite(rho[i])) {
                const double d = rho[i] - std::exp(-lag_h[i] / tau);
                s += weight[i] * d * d;
            }
        return s;
    };
    // The cost in log tau can have flat parts (all lags >> tau): a scan finds the basin first.
    const double lo = std::log(0.05), hi = std::log(1e5);
    constexpr int n_scan = 400;
    int best = 0;
    double best_cost = cost(lo);
    for (int i = 1; i <= n_scan; ++i) {
        const double c = cost(lo + (hi - lo) * i / n_scan);
        if (c < best_cost) {
            best_cost = c;
            best = i;
        }
    }
    double a = lo + (hi - lo) * std::max(0, best - 1) / n_scan,
           b = lo + (hi - lo) * std::min(n_scan, best + 1) / n_scan;
    const double g = (std::sqrt(5.0) - 1.0) / 2.0;
    double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = cost(x1), f2 = cost(x2);
    for (int it = 0; it < 100 && b - a > 1e-10; ++it) {
        if (f1 < f2) {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = cost(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = cost(x2);
        }
    }
    const double x = 0.5 * (a + b);
    return {std::exp(x), std::sqrt(cost(x) / w_sum)};
}

TemporalAccumulator::TemporalAccumulator(const StatsOptions& options) : m_options(options) {
    const double spacing = std::max(options.dz_m, 1000.0);
    for (double z = options.zmin_m; z <= options.zmax_m + 1e-6; z += spacing) m_altitudes_m.push_back(z);
}

bool TemporalAccumulator::add(const SiteProfile& forecast, const SiteProfile& analysis) {
    if (profile_problem(forecast) || profile_problem(analysis)) return false;
    if (!covers_range(forecast, m_options) || !covers_range(analysis, m_options)) return false;
    const auto f = interpolate_profile(forecast, m_altitudes_m);
    const auto a = interpolate_profile(analysis, m_altitudes_m);
    Errors e(f.size());
    for (std::size_t k = 0; k < f.size(); ++k)
        for (std::size_t v = 0; v < n_variables; ++v) e[k][v] = f[k][v] - a[k][v];
    m_runs[{forecast.key.base_time, forecast.key.ensemble_number}][forecast.key.step_h] = std::move(e);
    return true;
}

namespace {

// Sums of one block for one pair of steps, per variable and altitude.
struct PairSums {
    std::vector<double> n, sx, sy, sxx, syy, sxy;  // [v * K + k]
    explicit PairSums(std::size_t size) : n(size), sx(size), sy(size), sxx(size), syy(size), sxy(size) {}
};

// Pooled correlation of variable v from block sums with block weights.
double pooled_correlation(const std::vector<PairSums>& blocks, const std::vector<double>& w, std::size_t v,
                          std::size_t n_alt) {
    double cov = 0.0, vx = 0.0, vy = 0.0;
    for (std::size_t k = 0; k < n_alt; ++k) {
        const std::size_t i = v * n_alt + k;
        double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
        for (std::size_t b = 0; b < blocks.size(); ++b) {
            if (w[b] == 0.0) continue;
            n += w[b] * blocks[b].n[i];
            sx += w[b] * blocks[b].sx[i];
            sy += w[b] * blocks[b].sy[i];
            sxx += w[b] * blocks[b].sxx[i];
            syy += w[b] * blocks[b].syy[i];
            sxy += w[b] * blocks[b].sxy[i];
        }
        if (n < 2.0) continue;
        cov += sxy - sx * sy / n;
        vx += sxx - sx * sx / n;
        vy += syy - sy * sy / n;
    }
    if (!(vx > 0.0) || !(vy > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    return cov / std::sqrt(vx * vy);
}

}  // namespace

std::vector<TemporalModel> TemporalAccumulator::fit(double lead_h, long min_runs) const {
    const std::size_t n_alt = m_altitudes_m.size();
    // The other steps, and block sums per (other step, block).
    std::map<double, std::map<std::int64_t, PairSums>> sums;
    std::map<double, long> n_pairs;
    long n_runs = 0;
    UtcSeconds from = 0, to = 0;
    const double block_s = m_options.block_days * 86400.0;
    for (const auto& [key, steps] : m_runs) {
        const auto it = steps.find(lead_h);
        if (it == steps.end() || steps.size() < 2) continue;
        if (n_runs == 0) from = key.first;
        to = std::max(to, key.first);
        ++n_runs;
        const auto block = static_cast<std::int64_t>(std::floor(static_cast<double>(key.first) / block_s));
        const Errors& x = it->second;
        for (const auto& [step, y] : steps) {
            if (step == lead_h) continue;
            ++n_pairs[step];
            auto& by_block = sums[step];
            auto bit = by_block.find(block);
            if (bit == by_block.end()) bit = by_block.emplace(block, PairSums(n_variables * n_alt)).first;
            PairSums& s = bit->second;
            for (std::size_t v = 0; v < n_variables; ++v)
                for (std::size_t k = 0; k < n_alt; ++k) {
                    const std::size_t i = v * n_alt + k;
                    const double a = x[k][v], b = y[k][v];
                    s.n[i] += 1;
                    s.sx[i] += a;
                    s.sy[i] += b;
                    s.sxx[i] += a * a;
                    s.syy[i] += b * b;
                    s.sxy[i] += a * b;
                }
        }
    }
    std::vector<TemporalModel> out;
    if (n_runs < min_runs || sums.empty()) return out;
    // Blocks as vectors, and their ids (for the bootstrap weights) in one order per step.
    std::vector<double> lags;
    std::vector<std::vector<PairSums>> blocks;
    std::vector<std::vector<std::int64_t>> block_ids;
    std::vector<long> counts;
    for (const auto& [step, by_block] : sums) {
        lags.push_back(std::abs(step - lead_h));
        counts.push_back(n_pairs[step]);
        blocks.emplace_back();
        block_ids.emplace_back();
        for (const auto& [id, s] : by_block) {
            blocks.back().push_back(s);
            block_ids.back().push_back(id);
        }
    }
    // Order by lag.
    std::vector<std::size_t> order(lags.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lags[a] < lags[b]; });

    for (Variable var : all_variables) {
        const std::size_t v = index_of(var);
        TemporalModel m;
        m.lead_h = lead_h;
        m.variable = var;
        m.n_runs = n_runs;
        m.from = from;
        m.to = to;
        std::vector<double> weights;
        for (std::size_t i : order) {
            const std::vector<double> ones(blocks[i].size(), 1.0);
            m.lag_h.push_back(lags[i]);
            m.rho.push_back(pooled_correlation(blocks[i], ones, v, n_alt));
            m.n_pairs.push_back(counts[i]);
            weights.push_back(static_cast<double>(counts[i]));
        }
        try {
            std::tie(m.tau_h, m.fit_rmse) = fit_temporal_tau(m.lag_h, m.rho, weights);
        } catch (const DataError&) {
            continue;  // no usable lag for this variable (zero variance)
        }
        m.n_bootstrap = m_options.n_bootstrap;
        std::vector<double> taus;
        for (int r = 0; r < m_options.n_bootstrap; ++r) {
            std::vector<double> rho_r, w_r;
            for (std::size_t i : order) {
                std::vector<double> w(blocks[i].size());
                double total = 0.0;
                for (std::size_t b = 0; b < w.size(); ++b) {
                    w[b] = detail::poisson_weight(m_options.seed, block_ids[i][b], r);
                    for (std::size_t k = 0; k < n_alt; ++k) total += w[b] * blocks[i][b].n[v * n_alt + k];
                }
                rho_r.push_back(pooled_correlation(blocks[i], w, v, n_alt));
                w_r.push_back(total / static_cast<double>(n_alt));
            }
            try {
                taus.push_back(fit_temporal_tau(m.lag_h, rho_r, w_r).first);
            } catch (const DataError&) {
                ++m.n_bootstrap_failed;
            }
        }
        if (taus.size() >= 20) m.tau_ci_h = {quantile(taus, 0.025), quantile(taus, 0.975)};
        out.push_back(std::move(m));
    }
    return out;
}

std::string TemporalAccumulator::to_bytes() const {
    wire::Writer o;
    o.array(m_altitudes_m);
    o.raw<std::uint64_t>(m_runs.size());
    for (const auto& [run, steps] : m_runs) {
        o.raw(run.first);
        o.raw(run.second);
        o.raw<std::uint64_t>(steps.size());
        for (const auto& [step_h, errors] : steps) {
            o.raw(step_h);
            o.array(errors);
        }
    }
    return o.take();
}

void TemporalAccumulator::merge_bytes(const std::string& bytes) {
    try {
        wire::Reader in(bytes);
        if (in.array<double>() != m_altitudes_m)
            throw DataError("cannot merge temporal accumulators over different altitudes");
        const auto n_runs = in.raw<std::uint64_t>();
        for (std::uint64_t r = 0; r < n_runs; ++r) {
            const auto base = in.raw<UtcSeconds>();
            const auto member = in.raw<long>();
            auto& steps = m_runs[{base, member}];
            const auto n_steps = in.raw<std::uint64_t>();
            for (std::uint64_t k = 0; k < n_steps; ++k) {
                const double step_h = in.raw<double>();
                steps[step_h] = in.array<VariableValues>();
            }
        }
    } catch (const std::runtime_error& e) {
        if (dynamic_cast<const Error*>(&e)) throw;
        throw DataError(std::string("a temporal accumulator sent by another process is corrupt: ") + e.what());
    }
}

}  // namespace bdisp::stats
