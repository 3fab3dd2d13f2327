#include "stats/block_bootstrap.hpp"

#include "core/error.hpp"
#include "core/random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace bdisp::stats::detail {

int poisson_weight(std::uint64_t seed, std::int64_t block, int replicate) noexcept {
    Rng rng(derive_seed(seed, {block, replicate}));
    // Inversion: the smallest k with F(k) >= u, F the Poisson(1) CDF.
    const double u = rng.uniform();
    double p = std::exp(-1.0), f = p;
    int k = 0;
    while (u > f && k < 30) {
        ++k;
        p /= k;
        f += p;
    }
    return k;
}

BlockBootstrap::BlockBootstrap(int n_replicates, std::size_t width, std::uint64_t seed)
    : m_n_replicates(n_replicates),
      m_width(width),
      m_seed(seed),
      m_sums(width),
      m_slots(n_slots),
      m_union_mark(width, 0) {}

std::size_t BlockBootstrap::state_bytes() const noexcept {
    std::size_t b = m_n_allocated * static_cast<std::size_t>(m_n_replicates) * sizeof(double) +
                    m_sums.size() * sizeof(m_sums[0]) + m_union_mark.capacity();
    for (const auto& s : m_slots)
        b += s.values.capacity() * sizeof(double) + s.mark.capacity() + s.touched.capacity() * sizeof(std::size_t);
    return b;
}

void BlockBootstrap::begin(std::int64_t block) {
    if (m_n_replicates == 0) return;
    if (m_current >= 0 && m_slots[static_cast<std::size_t>(m_current)].block == block) return;
    int free_slot = -1;
    for (int k = 0; k < n_slots; ++k) {
        const auto& s = m_slots[static_cast<std::size_t>(k)];
        if (s.used && s.block == block) {
            m_current = k;
            return;
        }
        if (!s.used && free_slot < 0) free_slot = k;
    }
    if (free_slot < 0) {
        flush();
        free_slot = 0;
    }
    auto& s = m_slots[static_cast<std::size_t>(free_slot)];
    if (s.values.empty()) {  // first use of the slot: its storage lives until the accumulator dies
        s.values.assign(m_width, 0.0);
        s.mark.assign(m_width, 0);
        s.touched.reserve(m_width);
    }
    s.used = true;
    s.block = block;
    m_current = free_slot;
}

std::vector<double> BlockBootstrap::slot_weights() const {
    const auto n_r = static_cast<std::size_t>(m_n_replicates);
    std::vector<double> w(m_slots.size() * n_r, 0.0);
    for (std::size_t k = 0; k < m_slots.size(); ++k)
        if (m_slots[k].used)
            for (std::size_t r = 0; r < n_r; ++r)
                w[k * n_r + r] = poisson_weight(m_seed, m_slots[k].block, static_cast<int>(r));
    return w;
}

void BlockBootstrap::flush() {
    const auto n_r = static_cast<std::size_t>(m_n_replicates);
    const auto w = slot_weights();
    std::vector<std::size_t> all;  // indices touched by any buffered block
    for (const auto& s : m_slots)
        if (s.used)
            for (auto i : s.touched)
                if (!m_union_mark[i]) {
                    m_union_mark[i] = 1;
                    all.push_back(i);
                }
    // Every used slot adds w p to each row, in slot order, in registers (the row is read and written
    // once). A slot that did not touch index i has p = 0 there, and w 0 = +0 adds nothing to the sum
    // (a row never holds -0: it starts at +0 and x + y is -0 only when both are), so the sums are
    // the same, to the bit, as adding only the slots that touched i.
    std::array<std::size_t, n_slots> used{};
    std::size_t n_used = 0;
    for (std::size_t k = 0; k < m_slots.size(); ++k)
        if (m_slots[k].used) used[n_used++] = k;
    std::array<double, n_slots> p{};
    for (auto i : all) {
        m_union_mark[i] = 0;
        auto& row = m_sums[i];
        if (row.empty()) {
            row.assign(n_r, 0.0);
            ++m_n_allocated;
        }
        for (std::size_t u = 0; u < n_used; ++u) p[u] = m_slots[used[u]].values[i];
        double* x = row.data();
        // Eight replicates at a time: eight independent sums in registers hide the latency of the adds.
        std::size_t r = 0;
        for (; r + 8 <= n_r; r += 8) {
            double t0 = x[r], t1 = x[r + 1], t2 = x[r + 2], t3 = x[r + 3], t4 = x[r + 4], t5 = x[r + 5], t6 = x[r + 6],
                   t7 = x[r + 7];
            for (std::size_t u = 0; u < n_used; ++u) {
                const double* wk = w.data() + used[u] * n_r + r;
                const double pu = p[u];
                t0 += wk[0] * pu;
                t1 += wk[1] * pu;
                t2 += wk[2] * pu;
                t3 += wk[3] * pu;
                t4 += wk[4] * pu;
                t5 += wk[5] * pu;
                t6 += wk[6] * pu;
                t7 += wk[7] * pu;
            }
            x[r] = t0;
            x[r + 1] = t1;
            x[r + 2] = t2;
            x[r + 3] = t3;
            x[r + 4] = t4;
            x[r + 5] = t5;
            x[r + 6] = t6;
            x[r + 7] = t7;
        }
        for (; r < n_r; ++r) {
            double t = x[r];
            for (std::size_t u = 0; u < n_used; ++u) t += w[used[u] * n_r + r] * p[u];
            x[r] = t;
        }
    }
    for (auto& s : m_slots) {
        if (!s.used) continue;
        for (auto i : s.touched) {
            s.values[i] = 0.0;
            s.mark[i] = 0;
        }
        s.touched.clear();
        s.used = false;
    }
    m_current = -1;
}

void BlockBootstrap::merge(const BlockBootstrap& other) {
    if (other.m_width != m_width || other.m_n_replicates != m_n_replicates || other.m_seed != m_seed)
        throw DataError("cannot merge bootstrap accumulators with different replicates, widths or seeds");
    const auto n_r = static_cast<std::size_t>(m_n_replicates);
    for (std::size_t i = 0; i < m_width; ++i) {
        if (other.m_sums[i].empty()) continue;
        if (m_sums[i].empty()) {
            m_sums[i].assign(n_r, 0.0);
            ++m_n_allocated;
        }
        for (std::size_t r = 0; r < n_r; ++r) m_sums[i][r] += other.m_sums[i][r];
    }
    for (const auto& s : other.m_slots) {
        if (!s.used) continue;
        begin(s.block);
        for (auto i : s.touched) add(i, s.values[i]);
    }
}

void BlockBootstrap::put(wire::Writer& out) const {
    out.raw(m_n_replicates);
    out.raw<std::uint64_t>(m_width);
    out.raw(m_seed);
    out.raw<std::uint64_t>(m_n_allocated);
    for (std::size_t i = 0; i < m_sums.size(); ++i) {
        if (m_sums[i].empty()) continue;
        out.raw<std::uint64_t>(i);
        out.doubles(m_sums[i]);
    }
    std::uint64_t n_used = 0;
    for (const auto& s : m_slots) n_used += s.used ? 1 : 0;
    out.raw(n_used);
    for (const auto& s : m_slots) {
        if (!s.used) continue;
        out.raw(s.block);
        out.raw<std::uint64_t>(s.touched.size());
        for (auto i : s.touched) {
            out.raw<std::uint64_t>(i);
            out.raw(s.values[i]);
        }
    }
}

BlockBootstrap BlockBootstrap::get(wire::Reader& in) {
    const int n_replicates = in.raw<int>();
    const auto width = static_cast<std::size_t>(in.raw<std::uint64_t>());
    const auto seed = in.raw<std::uint64_t>();
    BlockBootstrap b = width == 0 && n_replicates == 0 ? BlockBootstrap() : BlockBootstrap(n_replicates, width, seed);
    b.m_seed = seed;
    const auto n_allocated = in.raw<std::uint64_t>();
    auto index = [&] {
        const auto i = static_cast<std::size_t>(in.raw<std::uint64_t>());
        if (i >= width) throw DataError("a bootstrap accumulator sent by another process is corrupt");
        return i;
    };
    for (std::uint64_t k = 0; k < n_allocated; ++k) {
        const std::size_t i = index();
        b.m_sums[i] = in.doubles();
        if (b.m_sums[i].size() != static_cast<std::size_t>(n_replicates))
            throw DataError("a bootstrap accumulator sent by another process is corrupt");
        ++b.m_n_allocated;
    }
    const auto n_used = in.raw<std::uint64_t>();
    for (std::uint64_t k = 0; k < n_used; ++k) {
        b.begin(in.raw<std::int64_t>());
        const auto n_touched = in.raw<std::uint64_t>();
        for (std::uint64_t t = 0; t < n_touched; ++t) {
            const std::size_t i = index();
            b.add(i, in.raw<double>());
        }
    }
    return b;
}

}  // namespace bdisp::stats::detail
