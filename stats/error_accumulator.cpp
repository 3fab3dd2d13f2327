#include "stats/error_accumulator.hpp"

#include "core/error.hpp"
#include "core/wire.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::stats {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr int batch_columns = 64;

// Index of the unordered class pair (a, b), a <= b, in a packed lower triangle.
inline std::size_t tri(int a, int b) noexcept {
    return static_cast<std::size_t>(b) * static_cast<std::size_t>(b + 1) / 2 + static_cast<std::size_t>(a);
}

inline std::size_t idx(int i) noexcept { return static_cast<std::size_t>(i); }

AltitudeStats altitude_stats(const std::vector<double>& altitude_m, const std::vector<long>& n,
                             const std::vector<double>& sum, const std::vector<double>& sumsq) {
    AltitudeStats out;
    out.altitude_m = altitude_m;
    out.n = n;
    out.mean.resize(n.size(), nan);
    out.sd.resize(n.size(), nan);
    for (std::size_t c = 0; c < n.size(); ++c) {
        if (n[c] < 1) continue;
        const double m = sum[c] / static_cast<double>(n[c]);
        out.mean[c] = m;
        if (n[c] >= 2) out.sd[c] = std::sqrt(std::max(0.0, (sumsq[c] - n[c] * m * m) / static_cast<double>(n[c] - 1)));
    }
    return out;
}

// Lag-0 correlation of variables x and y per class and pooled over classes (formula in the header).
void cross_correlation(const std::vector<long>& n, const std::vector<double>& sx, const std::vector<double>& sxx,
                       const std::vector<double>& sy, const std::vector<double>& syy, const std::vector<double>& sxy,
                       double& pooled, std::vector<double>& by_class) {
    double cxy = 0.0, cxx = 0.0, cyy = 0.0;
    by_class.assign(n.size(), nan);
    for (std::size_t c = 0; c < n.size(); ++c) {
        if (n[c] < 2) continue;
        const double k = static_cast<double>(n[c]);
        const double mx = sx[c] / k, my = sy[c] / k;
        const double xy = sxy[c] - k * mx * my, xx = sxx[c] - k * mx * mx, yy = syy[c] - k * my * my;
        cxy += xy;
        cxx += xx;
        cyy += yy;
        if (xx > 0.0 && yy > 0.0) by_class[c] = xy / std::sqrt(xx * yy);
    }
    pooled = (cxx > 0.0 && cyy > 0.0) ? cxy / std::sqrt(cxx * cyy) : nan;
}

}  // namespace

ErrorAccumulator::ErrorAccumulator(const StatsOptions& options)
    : m_options(options), m_fft((options.validate(), options.n_grid()), options.n_lags()) {
    m_n_grid = m_options.n_grid();
    m_n_lags = m_options.n_lags();
    const auto g = m_options.grid_estimator ? idx(m_n_grid) : 0, l = m_options.grid_estimator ? idx(m_n_lags) : 0;
    for (std::size_t v = 0; v < n_variables; ++v) {
        m_grid.sum[v].assign(g, 0.0);
        m_grid.sumsq[v].assign(g, 0.0);
        m_grid.s[v].assign(l, 0.0);
        if (with_covariance()) {
            m_grid.products[v] = Eigen::MatrixXd::Zero(m_n_grid, m_n_grid);
            m_grid.batch[v] = Eigen::MatrixXd::Zero(m_n_grid, batch_columns);
        }
    }
    m_grid.cross_uv.assign(g, 0.0);
    m_grid.cross_tp.assign(g, 0.0);
    if (m_options.grid_estimator)
        m_grid.boot = detail::BlockBootstrap(m_options.n_bootstrap, 1 + n_variables * (l + g), m_options.seed);
}

std::vector<double> ErrorAccumulator::grid_altitudes_m() const {
    std::vector<double> z(idx(m_n_grid));
    for (int c = 0; c < m_n_grid; ++c) z[idx(c)] = m_options.zmin_m + c * m_options.dz_m;
    return z;
}

std::size_t ErrorAccumulator::state_bytes() const noexcept {
    auto bytes = [](const auto& vec) { return vec.capacity() * sizeof(vec[0]); };
    std::size_t b = 0;
    const auto& lp = m_levels;
    b += bytes(lp.level_keys) + bytes(lp.n) + bytes(lp.altitude_sum) + bytes(lp.cross_uv) + bytes(lp.cross_tp) +
         bytes(lp.lag_sum_m) + bytes(lp.pairs) + bytes(lp.joint) + lp.boot.state_bytes();
    const auto& g = m_grid;
    b += bytes(g.cross_uv) + bytes(g.cross_tp) + g.boot.state_bytes();
    for (std::size_t v = 0; v < n_variables; ++v) {
        b += bytes(lp.sum[v]) + bytes(lp.sumsq[v]) + bytes(lp.s[v]) + bytes(lp.a[v]);
        b += bytes(g.sum[v]) + bytes(g.sumsq[v]) + bytes(g.s[v]);
        b += static_cast<std::size_t>(g.products[v].size() + g.batch[v].size()) * sizeof(double);
    }
    return b + 3 * static_cast<std::size_t>(m_fft.fft_length()) * sizeof(double);
}

std::int64_t ErrorAccumulator::block_of(UtcSeconds base_time) const noexcept {
    return static_cast<std::int64_t>(std::floor(static_cast<double>(base_time) / (m_options.block_days * 86400.0)));
}

void ErrorAccumulator::init_levels(int n_classes) {
    auto& lp = m_levels;
    const auto c = idx(n_classes), l = idx(m_n_lags), t = tri(0, n_classes);
    lp.n_classes = n_classes;
    lp.n.assign(c, 0);
    lp.altitude_sum.assign(c, 0.0);
    for (std::size_t v = 0; v < n_variables; ++v) {
        lp.sum[v].assign(c, 0.0);
        lp.sumsq[v].assign(c, 0.0);
        lp.s[v].assign(l, 0.0);
        lp.a[v].assign(l * c, 0.0);
    }
    lp.cross_uv.assign(c, 0.0);
    lp.cross_tp.assign(c, 0.0);
    lp.lag_sum_m.assign(l, 0.0);
    lp.pairs.assign(l * t, 0);
    lp.joint.assign(t, 0);
    lp.boot =
        detail::BlockBootstrap(m_options.n_bootstrap, l * (1 + n_variables) + n_variables * l * c, m_options.seed);
}

bool ErrorAccumulator::accept_levels(const SiteProfile& analysis) {
    const bool isobaric = analysis.level_type == "isobaric";
    std::vector<long> keys(analysis.levels.size());
    for (std::size_t k = 0; k < keys.size(); ++k)
        keys[k] = isobaric ? std::lround(analysis.levels[k].pressure_pa) : static_cast<long>(k);
    if (m_levels.level_keys.empty()) {
        m_levels.level_type = analysis.level_type;
        m_levels.level_keys = std::move(keys);
        init_levels(m_options.levels_estimator ? static_cast<int>(m_levels.level_keys.size()) : 0);
        return true;
    }
    return analysis.level_type == m_levels.level_type && keys == m_levels.level_keys;
}

PairStatus ErrorAccumulator::add(const SiteProfile& forecast, const SiteProfile& analysis) {
    if (profile_problem(forecast) || profile_problem(analysis)) {
        ++m_n_invalid;
        return PairStatus::invalid;
    }
    if (!covers_range(forecast, m_options) || !covers_range(analysis, m_options)) {
        ++m_n_not_covering;
        return PairStatus::not_covering;
    }
    if (!accept_levels(analysis)) {
        ++m_n_level_set_differs;
        return PairStatus::level_set_differs;
    }
    const auto block = block_of(forecast.key.base_time);
    if (m_options.levels_estimator) {
        m_levels.boot.begin(block);
        add_levels(level_errors(forecast, analysis, m_options));
    }
    if (m_options.grid_estimator) {
        m_grid.boot.begin(block);
        add_grid(grid_errors(forecast, analysis, m_options));
    }
    ++m_n_used;
    m_first_base = std::min(m_first_base, forecast.key.base_time);
    m_last_base = std::max(m_last_base, forecast.key.base_time);
    return PairStatus::used;
}

void ErrorAccumulator::add_levels(const LevelErrors& e) {
    auto& lp = m_levels;
    const int nc = lp.n_classes, nl = m_n_lags;
    const std::size_t tsize = tri(0, nc);
    const auto l_n = idx(nl);
    const std::size_t s_base = l_n, a_base = l_n * (1 + n_variables);
    const std::size_t p = e.altitude_m.size();
    for (std::size_t i = 0; i < p; ++i) {
        const auto ci = idx(e.level_index[i]);
        ++lp.n[ci];
        lp.altitude_sum[ci] += e.altitude_m[i];
        for (std::size_t v = 0; v < n_variables; ++v) {
            lp.sum[v][ci] += e.error[i][v];
            lp.sumsq[v][ci] += e.error[i][v] * e.error[i][v];
        }
        lp.cross_uv[ci] += e.error[i][0] * e.error[i][1];
        lp.cross_tp[ci] += e.error[i][2] * e.error[i][3];
    }
    // Every unordered pair of points i <= j (i == j: the squares), binned by |z_j - z_i|.
    auto boot = lp.boot.adder();
    for (std::size_t i = 0; i < p; ++i) {
        const int ci = e.level_index[i];
        for (std::size_t j = i; j < p; ++j) {
            const int cj = e.level_index[j];
            ++lp.joint[tri(ci, cj)];
            const double d = e.altitude_m[j] - e.altitude_m[i];
            const auto l = static_cast<int>(std::floor(d / m_options.dz_m + 0.5));
            if (l >= nl) continue;
            const auto ul = idx(l);
            ++lp.pairs[ul * tsize + tri(ci, cj)];
            lp.lag_sum_m[ul] += d;
            boot.add(ul, 1.0);
            for (std::size_t v = 0; v < n_variables; ++v) {
                const double ei = e.error[i][v], ej = e.error[j][v];
                lp.s[v][ul] += ei * ej;
                const std::size_t ai = ul * idx(nc) + idx(ci), aj = ul * idx(nc) + idx(cj);
                lp.a[v][ai] += ej;
                lp.a[v][aj] += ei;
                boot.add(s_base + v * l_n + ul, ei * ej);
                const std::size_t a_row = a_base + v * l_n * idx(nc);
                boot.add(a_row + ai, ej);
                boot.add(a_row + aj, ei);
            }
        }
    }
}

void ErrorAccumulator::add_grid(const GridErrors& e) {
    auto& g = m_grid;
    const auto ng = idx(m_n_grid), nl = idx(m_n_lags);
    std::vector<double> s(nl);
    auto boot = g.boot.adder();
    boot.add(0, 1.0);
    for (std::size_t v = 0; v < n_variables; ++v) {
        const auto& x = e[v];
        for (std::size_t c = 0; c < ng; ++c) {
            g.sum[v][c] += x[c];
            g.sumsq[v][c] += x[c] * x[c];
            boot.add(1 + n_variables * nl + v * ng + c, x[c]);
        }
        std::fill(s.begin(), s.end(), 0.0);
        m_fft.accumulate(x, s);
        for (std::size_t l = 0; l < nl; ++l) {
            g.s[v][l] += s[l];
            boot.add(1 + v * nl + l, s[l]);
        }
        if (with_covariance()) g.batch[v].col(g.n_batch) = Eigen::Map<const Eigen::VectorXd>(x.data(), m_n_grid);
    }
    for (std::size_t c = 0; c < ng; ++c) {
        g.cross_uv[c] += e[0][c] * e[1][c];
        g.cross_tp[c] += e[2][c] * e[3][c];
    }
    if (with_covariance() && ++g.n_batch == batch_columns) {
        for (std::size_t v = 0; v < n_variables; ++v)
            g.products[v].selfadjointView<Eigen::Lower>().rankUpdate(g.batch[v]);
        g.n_batch = 0;
    }
}

Eigen::MatrixXd ErrorAccumulator::flushed_products(const GridPart& g, std::size_t v) {
    Eigen::MatrixXd p = g.products[v];
    if (g.n_batch > 0) p.selfadjointView<Eigen::Lower>().rankUpdate(g.batch[v].leftCols(g.n_batch));
    return p;
}

void ErrorAccumulator::merge(const ErrorAccumulator& other) {
    if (!(other.m_options == m_options))
        throw DataError("cannot merge error accumulators built with different options (grid, lags, bootstrap or seed)");
    const bool mine = !m_levels.level_keys.empty(), theirs = !other.m_levels.level_keys.empty();
    if (mine && theirs &&
        (m_levels.level_keys != other.m_levels.level_keys || m_levels.level_type != other.m_levels.level_type))
        throw DataError(
            fmt::format("cannot merge error accumulators over different level sets ({} {} levels and {} {} levels)",
                        m_levels.level_keys.size(), m_levels.level_type, other.m_levels.level_keys.size(),
                        other.m_levels.level_type));
    if (!mine && theirs) {
        m_levels = other.m_levels;
    } else if (mine && theirs) {
        auto& a = m_levels;
        const auto& b = other.m_levels;
        auto add = [](auto& x, const auto& y) {
            for (std::size_t i = 0; i < x.size(); ++i) x[i] += y[i];
        };
        add(a.n, b.n);
        add(a.altitude_sum, b.altitude_sum);
        for (std::size_t v = 0; v < n_variables; ++v) {
            add(a.sum[v], b.sum[v]);
            add(a.sumsq[v], b.sumsq[v]);
            add(a.s[v], b.s[v]);
            add(a.a[v], b.a[v]);
        }
        add(a.cross_uv, b.cross_uv);
        add(a.cross_tp, b.cross_tp);
        add(a.lag_sum_m, b.lag_sum_m);
        add(a.pairs, b.pairs);
        add(a.joint, b.joint);
        a.boot.merge(b.boot);
    }
    auto& g = m_grid;
    const auto& h = other.m_grid;
    for (std::size_t v = 0; v < n_variables; ++v) {
        for (std::size_t c = 0; c < g.sum[v].size(); ++c) {
            g.sum[v][c] += h.sum[v][c];
            g.sumsq[v][c] += h.sumsq[v][c];
        }
        for (std::size_t l = 0; l < g.s[v].size(); ++l) g.s[v][l] += h.s[v][l];
        if (with_covariance()) g.products[v] += flushed_products(h, v);
    }
    for (std::size_t c = 0; c < g.cross_uv.size(); ++c) {
        g.cross_uv[c] += h.cross_uv[c];
        g.cross_tp[c] += h.cross_tp[c];
    }
    g.boot.merge(h.boot);
    m_n_used += other.m_n_used;
    m_n_not_covering += other.m_n_not_covering;
    m_n_level_set_differs += other.m_n_level_set_differs;
    m_n_invalid += other.m_n_invalid;
    m_first_base = std::min(m_first_base, other.m_first_base);
    m_last_base = std::max(m_last_base, other.m_last_base);
}

std::string ErrorAccumulator::to_bytes() const {
    wire::Writer o;
    o.raw(m_n_grid);
    o.raw(m_n_lags);
    o.raw(m_options.n_bootstrap);
    o.raw(m_n_used);
    o.raw(m_n_not_covering);
    o.raw(m_n_level_set_differs);
    o.raw(m_n_invalid);
    o.raw(m_first_base);
    o.raw(m_last_base);
    const auto& a = m_levels;
    o.str(a.level_type);
    o.array(a.level_keys);
    o.raw(a.n_classes);
    o.array(a.n);
    o.array(a.altitude_sum);
    for (std::size_t v = 0; v < n_variables; ++v) {
        o.array(a.sum[v]);
        o.array(a.sumsq[v]);
        o.array(a.s[v]);
        o.array(a.a[v]);
    }
    o.array(a.cross_uv);
    o.array(a.cross_tp);
    o.array(a.lag_sum_m);
    o.array(a.pairs);
    o.array(a.joint);
    a.boot.put(o);
    const auto& g = m_grid;
    for (std::size_t v = 0; v < n_variables; ++v) {
        o.array(g.sum[v]);
        o.array(g.sumsq[v]);
        o.array(g.s[v]);
        const Eigen::MatrixXd p = with_covariance() ? flushed_products(g, v) : Eigen::MatrixXd();
        o.array(std::vector<double>(p.data(), p.data() + p.size()));
    }
    o.array(g.cross_uv);
    o.array(g.cross_tp);
    g.boot.put(o);
    return o.take();
}

void ErrorAccumulator::merge_bytes(const std::string& bytes) { merge(from_bytes(m_options, bytes)); }

ErrorAccumulator ErrorAccumulator::from_bytes(const StatsOptions& options, const std::string& bytes) {
    ErrorAccumulator other(options);
    const int n_grid = other.m_n_grid, n_lags = other.m_n_lags;
    try {
        wire::Reader in(bytes);
        if (in.raw<int>() != n_grid || in.raw<int>() != n_lags || in.raw<int>() != options.n_bootstrap)
            throw DataError("cannot merge error accumulators built with different options (grid, lags, bootstrap)");
        other.m_n_used = in.raw<long>();
        other.m_n_not_covering = in.raw<long>();
        other.m_n_level_set_differs = in.raw<long>();
        other.m_n_invalid = in.raw<long>();
        other.m_first_base = in.raw<UtcSeconds>();
        other.m_last_base = in.raw<UtcSeconds>();
        auto& a = other.m_levels;
        a.level_type = in.str();
        a.level_keys = in.array<long>();
        a.n_classes = in.raw<int>();
        a.n = in.array<long>();
        a.altitude_sum = in.array<double>();
        for (std::size_t v = 0; v < n_variables; ++v) {
            a.sum[v] = in.array<double>();
            a.sumsq[v] = in.array<double>();
            a.s[v] = in.array<double>();
            a.a[v] = in.array<double>();
        }
        a.cross_uv = in.array<double>();
        a.cross_tp = in.array<double>();
        a.lag_sum_m = in.array<double>();
        a.pairs = in.array<long>();
        a.joint = in.array<long>();
        a.boot = detail::BlockBootstrap::get(in);
        auto& g = other.m_grid;
        auto same_size = [](const auto& x, const auto& y) {
            if (x.size() != y.size()) throw DataError("the grid sums sent by another process are of another size");
        };
        for (std::size_t v = 0; v < n_variables; ++v) {
            auto sum = in.array<double>(), sumsq = in.array<double>(), s = in.array<double>();
            same_size(sum, g.sum[v]);
            same_size(sumsq, g.sumsq[v]);
            same_size(s, g.s[v]);
            g.sum[v] = std::move(sum);
            g.sumsq[v] = std::move(sumsq);
            g.s[v] = std::move(s);
            const auto p = in.array<double>();
            if (static_cast<Eigen::Index>(p.size()) != g.products[v].size())
                throw DataError("the grid covariance sent by another process is of another size");
            if (!p.empty()) g.products[v] = Eigen::Map<const Eigen::MatrixXd>(p.data(), n_grid, n_grid);
        }
        auto uv = in.array<double>(), tp = in.array<double>();
        same_size(uv, g.cross_uv);
        same_size(tp, g.cross_tp);
        g.cross_uv = std::move(uv);
        g.cross_tp = std::move(tp);
        g.boot = detail::BlockBootstrap::get(in);
    } catch (const std::runtime_error& e) {
        if (dynamic_cast<const Error*>(&e)) throw;
        throw DataError(std::string("an error accumulator sent by another process is corrupt: ") + e.what());
    }
    return other;
}

namespace {

// Per lag bin of the levels estimator: number of products N_l, the divisor D_l = sum over products
// of f_ab, and mm_l[v] = sum over products of m_a m_b (docs/stats.md, "levels estimator").
struct LevelNorm {
    std::vector<double> n, d;
    std::array<std::vector<double>, n_variables> mm;
    std::array<std::vector<double>, n_variables> mean;  // [v][c]
};

LevelNorm level_norm(int nc, int nl, const std::vector<long>& n,
                     const std::array<std::vector<double>, n_variables>& sum, const std::vector<long>& pairs,
                     const std::vector<long>& joint) {
    LevelNorm out;
    const std::size_t tsize = tri(0, nc);
    for (std::size_t v = 0; v < n_variables; ++v) {
        out.mean[v].assign(idx(nc), 0.0);
        for (std::size_t c = 0; c < idx(nc); ++c)
            if (n[c] > 0) out.mean[v][c] = sum[v][c] / static_cast<double>(n[c]);
        out.mm[v].assign(idx(nl), 0.0);
    }
    // f_ab = 1 - 1/n_a - 1/n_b + n_ab/(n_a n_b): E[(e_a - m_a)(e_b - m_b)] = f_ab cov(e_a, e_b) for
    // independent profiles, so sum of centred products / sum of f_ab is unbiased.
    std::vector<double> f(tsize, 0.0);
    for (int b = 0; b < nc; ++b)
        for (int a = 0; a <= b; ++a) {
            const double na = static_cast<double>(n[idx(a)]), nb = static_cast<double>(n[idx(b)]);
            if (na > 0 && nb > 0)
                f[tri(a, b)] = 1.0 - 1.0 / na - 1.0 / nb + static_cast<double>(joint[tri(a, b)]) / (na * nb);
        }
    out.n.assign(idx(nl), 0.0);
    out.d.assign(idx(nl), 0.0);
    for (int l = 0; l < nl; ++l) {
        const long* row = pairs.data() + idx(l) * tsize;
        for (int b = 0; b < nc; ++b)
            for (int a = 0; a <= b; ++a) {
                const long k = row[tri(a, b)];
                if (k == 0) continue;
                out.n[idx(l)] += static_cast<double>(k);
                out.d[idx(l)] += static_cast<double>(k) * f[tri(a, b)];
                for (std::size_t v = 0; v < n_variables; ++v)
                    out.mm[v][idx(l)] += static_cast<double>(k) * out.mean[v][idx(a)] * out.mean[v][idx(b)];
            }
    }
    return out;
}

}  // namespace

void ErrorAccumulator::check_estimator(Estimator estimator) const {
    if ((estimator == Estimator::levels && !m_options.levels_estimator) ||
        (estimator == Estimator::grid && !m_options.grid_estimator))
        throw DataError(
            fmt::format("the {} estimator was not accumulated (turned off in the options)", to_string(estimator)));
}

EstimatorSummary ErrorAccumulator::summary(Estimator estimator) const {
    check_estimator(estimator);
    if (m_n_used < 2)
        throw DataError(fmt::format("error statistics need at least 2 forecast-analysis pairs, got {}", m_n_used));
    return estimator == Estimator::levels ? summary_levels() : summary_grid();
}

EstimatorSummary ErrorAccumulator::summary_levels() const {
    const auto& lp = m_levels;
    const int nc = lp.n_classes, nl = m_n_lags;
    EstimatorSummary out;
    out.estimator = Estimator::levels;
    out.n_pairs = m_n_used;
    const auto norm = level_norm(nc, nl, lp.n, lp.sum, lp.pairs, lp.joint);
    std::vector<double> z(idx(nc), nan);
    for (std::size_t c = 0; c < idx(nc); ++c)
        if (lp.n[c] > 0) z[c] = lp.altitude_sum[c] / static_cast<double>(lp.n[c]);
    for (std::size_t v = 0; v < n_variables; ++v) {
        auto& acf = out.acf[v];
        acf.lag_m.assign(idx(nl), nan);
        acf.r.assign(idx(nl), nan);
        acf.n_products.assign(idx(nl), 0.0);
        for (std::size_t l = 0; l < idx(nl); ++l) {
            acf.n_products[l] = norm.n[l];
            if (norm.n[l] <= 0.0) continue;
            acf.lag_m[l] = lp.lag_sum_m[l] / norm.n[l];
            if (norm.d[l] <= 0.0) continue;
            double centred = lp.s[v][l] + norm.mm[v][l];
            for (std::size_t c = 0; c < idx(nc); ++c) centred -= norm.mean[v][c] * lp.a[v][l * idx(nc) + c];
            acf.r[l] = centred / norm.d[l];
        }
        out.by_altitude[v] = altitude_stats(z, lp.n, lp.sum[v], lp.sumsq[v]);
    }
    cross_correlation(lp.n, lp.sum[0], lp.sumsq[0], lp.sum[1], lp.sumsq[1], lp.cross_uv, out.corr_uv,
                      out.corr_uv_by_altitude);
    cross_correlation(lp.n, lp.sum[2], lp.sumsq[2], lp.sum[3], lp.sumsq[3], lp.cross_tp, out.corr_tp,
                      out.corr_tp_by_altitude);
    return out;
}

EstimatorSummary ErrorAccumulator::summary_grid() const {
    const auto& g = m_grid;
    const int ng = m_n_grid, nl = m_n_lags;
    const double n = static_cast<double>(m_n_used);
    EstimatorSummary out;
    out.estimator = Estimator::grid;
    out.n_pairs = m_n_used;
    const std::vector<long> counts(idx(ng), m_n_used);
    for (std::size_t v = 0; v < n_variables; ++v) {
        auto& acf = out.acf[v];
        acf.lag_m.resize(idx(nl));
        acf.r.resize(idx(nl));
        acf.n_products.resize(idx(nl));
        for (int l = 0; l < nl; ++l) {
            // Every pair covers every node, so sum_n e_nc = N m_c and the centred sum reduces to
            // S_l - N sum_c m_c m_{c+l}; E[...] = (N - 1)(G - l) R(l dz).
            double mm = 0.0;
            for (int c = 0; c + l < ng; ++c) mm += g.sum[v][idx(c)] * g.sum[v][idx(c + l)];
            mm /= n;  // N sum m_c m_{c+l} = sum_c (sum_c)(sum_{c+l}) / N
            acf.lag_m[idx(l)] = l * m_options.dz_m;
            acf.n_products[idx(l)] = n * (ng - l);
            acf.r[idx(l)] = (g.s[v][idx(l)] - mm) / ((n - 1.0) * (ng - l));
        }
        out.by_altitude[v] = altitude_stats(grid_altitudes_m(), counts, g.sum[v], g.sumsq[v]);
    }
    cross_correlation(counts, g.sum[0], g.sumsq[0], g.sum[1], g.sumsq[1], g.cross_uv, out.corr_uv,
                      out.corr_uv_by_altitude);
    cross_correlation(counts, g.sum[2], g.sumsq[2], g.sum[3], g.sumsq[3], g.cross_tp, out.corr_tp,
                      out.corr_tp_by_altitude);
    return out;
}

std::vector<std::vector<double>> ErrorAccumulator::bootstrap_acf(Estimator estimator, Variable variable) const {
    check_estimator(estimator);
    if (m_n_used < 2)
        throw DataError(fmt::format("bootstrap needs at least 2 forecast-analysis pairs, got {}", m_n_used));
    const auto v = index_of(variable);
    const int nl = m_n_lags;
    const auto l_n = idx(nl);
    const auto n_r = idx(m_options.n_bootstrap);
    std::vector<std::vector<double>> out(n_r, std::vector<double>(l_n, nan));
    if (n_r == 0) return out;
    if (estimator == Estimator::levels) {
        const auto& lp = m_levels;
        const auto nc = idx(lp.n_classes);
        const auto norm = level_norm(lp.n_classes, nl, lp.n, lp.sum, lp.pairs, lp.joint);
        // Replicate sums, visited index by index (rows are stored index-major): N*[l], then the
        // centred sum S*[l] - sum_c m_c A*[l][c] of this variable.
        std::vector<double> nstar(n_r * l_n, 0.0), centred(n_r * l_n, 0.0);
        const std::size_t s_first = l_n + v * l_n, a_first = l_n * (1 + n_variables) + v * l_n * nc;
        lp.boot.for_each_index(0, l_n, [&](std::size_t i, const double* x) {
            for (std::size_t r = 0; r < n_r; ++r) nstar[r * l_n + i] = x[r];
        });
        lp.boot.for_each_index(s_first, s_first + l_n, [&](std::size_t i, const double* x) {
            for (std::size_t r = 0; r < n_r; ++r) centred[r * l_n + (i - s_first)] += x[r];
        });
        lp.boot.for_each_index(a_first, a_first + l_n * nc, [&](std::size_t i, const double* x) {
            const std::size_t l = (i - a_first) / nc, c = (i - a_first) % nc;
            const double m = norm.mean[v][c];
            for (std::size_t r = 0; r < n_r; ++r) centred[r * l_n + l] -= m * x[r];
        });
        for (std::size_t r = 0; r < n_r; ++r)
            for (std::size_t l = 0; l < l_n; ++l) {
                const double ns = nstar[r * l_n + l];
                if (!(ns > 0.0) || norm.n[l] <= 0.0 || norm.d[l] <= 0.0) continue;
                // The global means m_c stand for the replicate's; the m_a m_b and f_ab terms keep
                // their global average per product (docs/stats.md, "bootstrap").
                out[r][l] = (centred[r * l_n + l] + ns * norm.mm[v][l] / norm.n[l]) / (ns * norm.d[l] / norm.n[l]);
            }
    } else {
        const auto& g = m_grid;
        const int ng = m_n_grid;
        const auto g_n = idx(ng);
        const double n = static_cast<double>(m_n_used);
        Eigen::VectorXd m(ng);
        for (int c = 0; c < ng; ++c) m[c] = g.sum[v][idx(c)] / n;
        std::vector<double> mm(l_n, 0.0);
        for (int l = 0; l < nl; ++l) mm[idx(l)] = m.head(ng - l).dot(m.segment(l, ng - l));
        std::vector<double> nstar(n_r, 0.0), s(n_r * l_n, 0.0);
        Eigen::MatrixXd t = Eigen::MatrixXd::Zero(ng, static_cast<Eigen::Index>(n_r));  // T*_c per replicate
        const std::size_t s_first = 1 + v * l_n, t_first = 1 + n_variables * l_n + v * g_n;
        g.boot.for_each_index(0, 1, [&](std::size_t, const double* x) { std::copy(x, x + n_r, nstar.begin()); });
        g.boot.for_each_index(s_first, s_first + l_n, [&](std::size_t i, const double* x) {
            for (std::size_t r = 0; r < n_r; ++r) s[r * l_n + (i - s_first)] = x[r];
        });
        g.boot.for_each_index(t_first, t_first + g_n, [&](std::size_t i, const double* x) {
            for (std::size_t r = 0; r < n_r; ++r)
                t(static_cast<Eigen::Index>(i - t_first), static_cast<Eigen::Index>(r)) = x[r];
        });
        for (std::size_t r = 0; r < n_r; ++r) {
            if (!(nstar[r] > 0.0)) continue;
            const auto tr = t.col(static_cast<Eigen::Index>(r));
            for (int l = 0; l < nl; ++l) {
                const double cross =
                    m.head(ng - l).dot(tr.segment(l, ng - l)) + m.segment(l, ng - l).dot(tr.head(ng - l));
                const double centred = s[r * l_n + idx(l)] - cross + nstar[r] * mm[idx(l)];
                out[r][idx(l)] = centred / (nstar[r] * (n - 1.0) / n * (ng - l));
            }
        }
    }
    return out;
}

Eigen::MatrixXd ErrorAccumulator::covariance(Variable variable) const {
    if (!with_covariance()) throw DataError("the grid covariance was not accumulated (covariance option off)");
    if (m_n_used < 2)
        throw DataError(fmt::format("a covariance needs at least 2 forecast-analysis pairs, got {}", m_n_used));
    const auto v = index_of(variable);
    const double n = static_cast<double>(m_n_used);
    Eigen::MatrixXd p = flushed_products(m_grid, v);
    p = p.selfadjointView<Eigen::Lower>();
    const Eigen::Map<const Eigen::VectorXd> s(m_grid.sum[v].data(), m_n_grid);
    return (p - s * s.transpose() / n) / (n - 1.0);
}

}  // namespace bdisp::stats
