#include "stats/temporal_correlation.hpp"

#include "core/error.hpp"
#include "core/wire.hpp"
#include "stats/block_bootstrap.hpp"
#include "stats/exponential_fit.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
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
    StepErrors e{std::vector<VariableValues>(f.size()), interpolation_stencils(forecast, m_altitudes_m)};
    for (std::size_t k = 0; k < f.size(); ++k)
        for (std::size_t v = 0; v < n_variables; ++v) e.error[k][v] = f[k][v] - a[k][v];
    m_runs[{forecast.key.base_time, forecast.key.ensemble_number}][forecast.key.step_h] = std::move(e);
    return true;
}

namespace {

// Sums of one block for one pair of steps, per variable and altitude: the errors' moments, and
// the geometry's covariances (gxy, gxx, gyy: what a unit exponential process interpolated through
// the two stencils gives) with their derivatives in Z (dgxy, dgxx, dgyy, per m). One array,
// sum-major ([sum][v * K + k]), so that the bootstrap's weighted sums over blocks run over
// contiguous memory.
enum Sum : std::size_t { n_, sx_, sy_, sxx_, syy_, sxy_, gxy_, gxx_, gyy_, dgxy_, dgxx_, dgyy_, n_sums };

struct PairSums {
    std::size_t size;           // n_variables * K
    std::vector<double> value;  // [sum * size + v * K + k]
    explicit PairSums(std::size_t n) : size(n), value(n_sums * n, 0.0) {}
    double* operator[](Sum s) noexcept { return value.data() + s * size; }
    const double* operator[](Sum s) const noexcept { return value.data() + s * size; }
};

// Covariance of x = (1 - a.w) e(a.lower) + a.w e(a.upper) and the same of b, for e of unit
// variance and correlation exp(-|dz| / z_m), and its derivative in z_m (d/dZ e^(-d/Z) = d/Z² e^(-d/Z)).
std::pair<double, double> stencil_covariance(const InterpolationStencil& a, const InterpolationStencil& b, double z_m) {
    const double wa[2] = {1.0 - a.upper_weight, a.upper_weight}, za[2] = {a.lower_m, a.upper_m};
    const double wb[2] = {1.0 - b.upper_weight, b.upper_weight}, zb[2] = {b.lower_m, b.upper_m};
    double c = 0.0, dc = 0.0;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            const double d = std::abs(za[i] - zb[j]), e = wa[i] * wb[j] * std::exp(-d / z_m);
            c += e;
            dc += e * d / (z_m * z_m);
        }
    return {c, dc};
}

// stencil_covariance(a, a, z_m) with one exp instead of four: the terms i = j have d = 0 (e^-0 = 1
// exactly, no derivative) and the two terms i != j are equal; summed in the same order, so the
// result is the same to the bit.
std::pair<double, double> stencil_variance(const InterpolationStencil& a, double z_m) {
    const double w0 = 1.0 - a.upper_weight, w1 = a.upper_weight;
    const double d = std::abs(a.lower_m - a.upper_m), e01 = w0 * w1 * std::exp(-d / z_m);
    const double de01 = e01 * d / (z_m * z_m);
    double c = 0.0, dc = 0.0;
    c += w0 * w0;
    c += e01;
    c += e01;
    c += w1 * w1;
    dc += 0.0;
    dc += de01;
    dc += de01;
    dc += 0.0;
    return {c, dc};
}

struct PooledCorrelation {
    double rho = std::numeric_limits<double>::quiet_NaN();
    double geometry = 1.0;  // the correlation the geometry alone gives, pooled with the same weights
};

// Pooled correlation of variable v from block sums with block weights: per altitude the measured
// covariance against what sqrt(var_x var_y) and the geometry's correlation G_k would give with
// rho = 1, rho = sum_k cov_k / sum_k G_k sqrt(var_x,k var_y,k) (docs/stats.md). The geometry is
// taken at the fitted Z moved by dzx_m (step x) and dzy_m (step y), to first order.
// For n_rep weightings at once (replicate r: weights w[r * blocks + b], shifts dzx_m[r], dzy_m[r]),
// each block's sums read once for a tile of replicates (the sums of all blocks do not fit in a
// cache), the tile's sums side by side ([sum][k][replicate]) so that one block adds to all of them
// in a few vector operations; also total[r] = sum_b sum_k w_rb n_bk, the replicate's number of
// errors. Every sum adds the blocks in their order, as one replicate at a time would; a block of
// weight 0 adds 0 x (finite) = +-0, which leaves a sum that starts at +0 as it was, to the bit.
void pooled_correlations(const std::vector<PairSums>& blocks, const double* w, std::size_t n_rep, std::size_t v,
                         std::size_t n_alt, const double* dzx_m, const double* dzy_m, PooledCorrelation* out,
                         double* total, std::vector<double>& scratch) {
    constexpr std::size_t tile = 16;
    const std::size_t n_blocks = blocks.size();
    for (std::size_t r0 = 0; r0 < n_rep; r0 += tile) {
        const std::size_t n_r = std::min(n_rep - r0, tile);
        std::array<double, tile> wt{}, dzx{}, dzy{}, dzxy{}, tt{};
        for (std::size_t j = 0; j < n_r; ++j) {
            dzx[j] = dzx_m[r0 + j];
            dzy[j] = dzy_m[r0 + j];
            dzxy[j] = 0.5 * (dzx[j] + dzy[j]);
        }
        scratch.assign(9 * n_alt * tile, 0.0);
        double* acc = scratch.data();  // [sum * n_alt + k][j]
        for (std::size_t b = 0; b < n_blocks; ++b) {
            bool any = false;
            for (std::size_t j = 0; j < n_r; ++j) {
                wt[j] = w[(r0 + j) * n_blocks + b];
                any = any || wt[j] != 0.0;
            }
            if (!any) continue;
            const PairSums& s = blocks[b];
            const std::size_t o = v * n_alt;
            const double *s_n = s[n_] + o, *s_sx = s[sx_] + o, *s_sy = s[sy_] + o, *s_sxx = s[sxx_] + o,
                         *s_syy = s[syy_] + o, *s_sxy = s[sxy_] + o, *s_gxy = s[gxy_] + o, *s_gxx = s[gxx_] + o,
                         *s_gyy = s[gyy_] + o, *s_dgxy = s[dgxy_] + o, *s_dgxx = s[dgxx_] + o, *s_dgyy = s[dgyy_] + o;
            for (std::size_t k = 0; k < n_alt; ++k) {
                auto add = [&](std::size_t sum, double x) {
                    double* a = acc + (sum * n_alt + k) * tile;
                    for (std::size_t j = 0; j < tile; ++j) a[j] += wt[j] * x;
                };
                for (std::size_t j = 0; j < tile; ++j) tt[j] += wt[j] * s_n[k];
                add(0, s_n[k]);
                add(1, s_sx[k]);
                add(2, s_sy[k]);
                add(3, s_sxx[k]);
                add(4, s_syy[k]);
                add(5, s_sxy[k]);
                const double gxy = s_gxy[k], dgxy = s_dgxy[k], gxx = s_gxx[k], dgxx = s_dgxx[k], gyy = s_gyy[k],
                             dgyy = s_dgyy[k];
                double* a_gxy = acc + (6 * n_alt + k) * tile;
                double* a_gxx = acc + (7 * n_alt + k) * tile;
                double* a_gyy = acc + (8 * n_alt + k) * tile;
                for (std::size_t j = 0; j < tile; ++j) a_gxy[j] += wt[j] * (gxy + dzxy[j] * dgxy);
                for (std::size_t j = 0; j < tile; ++j) a_gxx[j] += wt[j] * (gxx + dzx[j] * dgxx);
                for (std::size_t j = 0; j < tile; ++j) a_gyy[j] += wt[j] * (gyy + dzy[j] * dgyy);
            }
        }
        for (std::size_t j = 0; j < n_r; ++j) {
            total[r0 + j] = tt[j];
            auto sum = [&](std::size_t q, std::size_t k) { return acc[(q * n_alt + k) * tile + j]; };
            double cov = 0.0, scale = 0.0, scale_g = 0.0;
            for (std::size_t k = 0; k < n_alt; ++k) {
                const double n = sum(0, k), sx = sum(1, k), sy = sum(2, k), sxx = sum(3, k), syy = sum(4, k),
                             sxy = sum(5, k), gxy = sum(6, k), gxx = sum(7, k), gyy = sum(8, k);
                if (n < 2.0) continue;
                const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n;
                if (!(vx > 0.0) || !(vy > 0.0)) continue;
                const double g = gxx > 0.0 && gyy > 0.0 ? gxy / std::sqrt(gxx * gyy) : 1.0;
                cov += sxy - sx * sy / n;
                scale += std::sqrt(vx * vy);
                scale_g += g * std::sqrt(vx * vy);
            }
            out[r0 + j] = scale_g > 0.0 ? PooledCorrelation{cov / scale_g, scale_g / scale} : PooledCorrelation{};
        }
    }
}

}  // namespace

std::vector<TemporalModel> TemporalAccumulator::fit(double lead_h, long min_runs, const AltitudeScales& z_m) const {
    const std::size_t n_alt = m_altitudes_m.size(), size = n_variables * n_alt;
    // The other steps, and block sums per (other step, block).
    std::map<double, std::map<std::int64_t, PairSums>> sums;
    std::map<double, long> n_pairs;
    long n_runs = 0;
    UtcSeconds from = 0, to = 0;
    const double block_s = m_options.block_days * 86400.0;
    // A scale that is unknown, not finite or not positive leaves the step uncorrected.
    std::map<double, VariableValues> scales;
    auto scale_of = [&](double step) -> const VariableValues& {
        auto [it, fresh] = scales.try_emplace(step);
        if (fresh) {
            VariableValues& z = it->second;
            z.fill(std::numeric_limits<double>::quiet_NaN());
            if (const auto s = z_m.find(step); s != z_m.end())
                for (std::size_t v = 0; v < n_variables; ++v)
                    if (s->second.z_m[v] > 0.0) z[v] = s->second.z_m[v];
        }
        return it->second;
    };
    // Replicate r's Z of the step minus the fitted one (0 where either is unknown).
    auto replicate_shift = [&](double step, std::size_t v, int r) {
        const auto it = z_m.find(step);
        if (it == z_m.end() || static_cast<std::size_t>(r) >= it->second.replicates_m.size()) return 0.0;
        const double z_r = it->second.replicates_m[static_cast<std::size_t>(r)][v], z = it->second.z_m[v];
        return z_r > 0.0 && z > 0.0 ? z_r - z : 0.0;
    };
    // The geometry of step x (the lead) at each altitude, once per run; of step y once per pair.
    std::vector<double> gxx(size), dgxx(size), gyy(size), dgyy(size);
    auto variances = [&](const StepErrors& e, const VariableValues& z, std::vector<double>& g,
                         std::vector<double>& dg) {
        for (std::size_t v = 0; v < n_variables; ++v)
            if (std::isfinite(z[v]))
                for (std::size_t k = 0; k < n_alt; ++k)
                    std::tie(g[v * n_alt + k], dg[v * n_alt + k]) = stencil_variance(e.stencil[k], z[v]);
    };
    const VariableValues& zx = scale_of(lead_h);
    for (const auto& [key, steps] : m_runs) {
        const auto it = steps.find(lead_h);
        if (it == steps.end() || steps.size() < 2) continue;
        if (n_runs == 0) from = key.first;
        to = std::max(to, key.first);
        ++n_runs;
        const auto block = static_cast<std::int64_t>(std::floor(static_cast<double>(key.first) / block_s));
        const StepErrors& x = it->second;
        variances(x, zx, gxx, dgxx);
        for (const auto& [step, y] : steps) {
            if (step == lead_h) continue;
            const VariableValues& zy = scale_of(step);
            variances(y, zy, gyy, dgyy);
            ++n_pairs[step];
            auto& by_block = sums[step];
            auto bit = by_block.find(block);
            if (bit == by_block.end()) bit = by_block.emplace(block, PairSums(size)).first;
            PairSums& s = bit->second;
            for (std::size_t v = 0; v < n_variables; ++v) {
                const bool corrected = std::isfinite(zx[v]) && std::isfinite(zy[v]);
                const double z_xy = 0.5 * (zx[v] + zy[v]);
                for (std::size_t k = 0; k < n_alt; ++k) {
                    const std::size_t i = v * n_alt + k;
                    const double a = x.error[k][v], b = y.error[k][v];
                    if (corrected) {
                        const auto [g, dg] = stencil_covariance(x.stencil[k], y.stencil[k], z_xy);
                        s[gxy_][i] += g;
                        s[gxx_][i] += gxx[i];
                        s[gyy_][i] += gyy[i];
                        s[dgxy_][i] += dg;
                        s[dgxx_][i] += dgxx[i];
                        s[dgyy_][i] += dgyy[i];
                    }
                    s[n_][i] += 1;
                    s[sx_][i] += a;
                    s[sy_][i] += b;
                    s[sxx_][i] += a * a;
                    s[syy_][i] += b * b;
                    s[sxy_][i] += a * b;
                }
            }
        }
    }
    std::vector<TemporalModel> out;
    if (n_runs < min_runs || sums.empty()) return out;
    // Blocks as vectors, and their bootstrap weights (replicate-major), in one order per step.
    std::vector<double> lags, steps_by_index;
    std::vector<std::vector<PairSums>> blocks;
    std::vector<std::vector<double>> block_weights;  // [lag][r * blocks + b]
    std::vector<long> counts;
    const auto n_boot = static_cast<std::size_t>(m_options.n_bootstrap);
    for (auto& [step, by_block] : sums) {
        lags.push_back(std::abs(step - lead_h));
        steps_by_index.push_back(step);
        counts.push_back(n_pairs[step]);
        blocks.emplace_back();
        block_weights.emplace_back(n_boot * by_block.size());
        std::size_t b = 0;
        for (auto& [id, s] : by_block) {
            blocks.back().push_back(std::move(s));
            for (std::size_t r = 0; r < n_boot; ++r)
                block_weights.back()[r * by_block.size() + b] =
                    detail::poisson_weight(m_options.seed, id, static_cast<int>(r));
            ++b;
        }
    }
    // Order by lag.
    std::vector<std::size_t> order(lags.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lags[a] < lags[b]; });

    std::vector<double> scratch, dzx(n_boot), dzy(n_boot), one_total(1);
    const double zero = 0.0;
    std::vector<std::vector<PooledCorrelation>> rho_by_lag(order.size(), std::vector<PooledCorrelation>(n_boot));
    std::vector<std::vector<double>> total_by_lag(order.size(), std::vector<double>(n_boot));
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
            PooledCorrelation c;
            pooled_correlations(blocks[i], ones.data(), 1, v, n_alt, &zero, &zero, &c, one_total.data(), scratch);
            m.rho.push_back(c.rho);
            m.geometry.push_back(c.geometry);
            m.n_pairs.push_back(counts[i]);
            weights.push_back(static_cast<double>(counts[i]));
        }
        try {
            std::tie(m.tau_h, m.fit_rmse) = fit_temporal_tau(m.lag_h, m.rho, weights);
        } catch (const DataError&) {
            continue;  // no usable lag for this variable (zero variance)
        }
        m.n_bootstrap = m_options.n_bootstrap;
        // Every replicate's correlation at each lag, then its fit.
        for (std::size_t j = 0; j < order.size(); ++j) {
            const std::size_t i = order[j];
            for (std::size_t r = 0; r < n_boot; ++r) {
                dzx[r] = replicate_shift(lead_h, v, static_cast<int>(r));
                dzy[r] = replicate_shift(steps_by_index[i], v, static_cast<int>(r));
            }
            pooled_correlations(blocks[i], block_weights[i].data(), n_boot, v, n_alt, dzx.data(), dzy.data(),
                                rho_by_lag[j].data(), total_by_lag[j].data(), scratch);
        }
        std::vector<double> taus;
        for (std::size_t r = 0; r < n_boot; ++r) {
            std::vector<double> rho_r, w_r;
            for (std::size_t j = 0; j < order.size(); ++j) {
                rho_r.push_back(rho_by_lag[j][r].rho);
                w_r.push_back(total_by_lag[j][r] / static_cast<double>(n_alt));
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
            o.array(errors.error);
            o.array(errors.stencil);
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
                StepErrors& e = steps[step_h];
                e.error = in.array<VariableValues>();
                e.stencil = in.array<InterpolationStencil>();
                if (e.stencil.size() != e.error.size()) throw DataError("the errors and their stencils differ in size");
            }
        }
    } catch (const std::runtime_error& e) {
        if (dynamic_cast<const Error*>(&e)) throw;
        throw DataError(std::string("a temporal accumulator sent by another process is corrupt: ") + e.what());
    }
}

void TemporalAccumulator::merge(TemporalAccumulator&& other) {
    if (other.m_altitudes_m != m_altitudes_m)
        throw DataError("cannot merge temporal accumulators over different altitudes");
    for (auto& [run, steps] : other.m_runs) {
        auto& mine = m_runs[run];
        for (auto& [step_h, errors] : steps) mine[step_h] = std::move(errors);
    }
    other.m_runs.clear();
}

}  // namespace bdisp::stats
