#pragma once
// Streaming block bootstrap (the "Poisson bootstrap", Hanley & MacGibbon 2006; Chamandy et al.
// 2012): replicate r gives block b the weight w_rb ~ Poisson(1), drawn from a generator seeded by
// (seed, b, r) alone. A replicate's sums are sum_b w_rb (sums of block b), so they can be
// accumulated while streaming, in any order of blocks and profiles, and two accumulators over
// disjoint parts merge by addition. Memory: n_replicates x width numbers, whatever the number of
// profiles or blocks (storage for an index is allocated when a block first touches it, so sparse
// rows cost less). A multinomial bootstrap would fix the total weight; Poisson weights give the
// same first-order variance for the ratio estimators used here.

#include "core/wire.hpp"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace bdisp::stats::detail {

/// Poisson(1) weight of block `block` in replicate `replicate`, deterministic.
int poisson_weight(std::uint64_t seed, std::int64_t block, int replicate) noexcept;

class BlockBootstrap {
public:
    BlockBootstrap() = default;
    BlockBootstrap(int n_replicates, std::size_t width, std::uint64_t seed);

    int n_replicates() const noexcept { return m_n_replicates; }
    std::size_t width() const noexcept { return m_width; }

    /// Makes `block` the current block; the caller then adds the current profile's sums with
    /// add(). Up to n_slots blocks are buffered; when a new block finds no free slot, all buffered
    /// blocks are added to the replicates with their weights in one pass over the replicate sums
    /// (so that pass, bound by memory bandwidth, is shared by n_slots blocks).
    void begin(std::int64_t block);
    void add(std::size_t index, double value) {
        if (m_current < 0) return;  // no replicates
        auto& s = m_slots[static_cast<std::size_t>(m_current)];
        if (!s.mark[index]) {
            s.mark[index] = 1;
            s.touched.push_back(index);
        }
        s.values[index] += value;
    }

    /// The current block's sums, for the many add()s of one profile: add() as on the bootstrap,
    /// without finding the current block each time (its pointers stay in registers). Valid until
    /// the next begin(), merge() or assignment of the bootstrap.
    class Adder {
    public:
        void add(std::size_t index, double value) {
            if (!m_values) return;  // no replicates
            if (!m_mark[index]) touch(index);
            m_values[index] += value;
        }

    private:
        friend class BlockBootstrap;
        void touch(std::size_t index) {  // first add to index in this block: out of the inlined path
            m_mark[index] = 1;
            m_touched->push_back(index);
        }
        char* m_mark = nullptr;
        double* m_values = nullptr;
        std::vector<std::size_t>* m_touched = nullptr;
    };
    Adder adder() noexcept {
        Adder a;
        if (m_current < 0) return a;
        auto& s = m_slots[static_cast<std::size_t>(m_current)];
        a.m_mark = s.mark.data();
        a.m_values = s.values.data();
        a.m_touched = &s.touched;
        return a;
    }

    /// Adds other's replicate sums (and buffered blocks) to this one. Same width, seed, replicates.
    void merge(const BlockBootstrap& other);

    /// The replicate sums and buffered blocks as bytes (core/wire.hpp), for another process.
    void put(wire::Writer& out) const;
    /// What put() wrote: an accumulator that merges as the one put() was called on.
    static BlockBootstrap get(wire::Reader& in);

    /// Bytes held: at most width x (n_replicates + n_slots + 1) doubles, whatever the number of
    /// profiles.
    std::size_t state_bytes() const noexcept;

    /// Calls f(index, values) for every index in [first, last) that holds sums, values[r] being
    /// replicate r's sum (buffered blocks included), r = 0..n_replicates-1.
    template <class F>
    void for_each_index(std::size_t first, std::size_t last, F&& f) const {
        const auto n_r = static_cast<std::size_t>(m_n_replicates);
        const auto w = slot_weights();
        std::vector<double> values(n_r);
        for (std::size_t i = first; i < last; ++i) {
            bool any = !m_sums[i].empty();
            for (const auto& s : m_slots) any = any || (s.used && s.mark[i]);
            if (!any) continue;
            if (m_sums[i].empty())
                std::fill(values.begin(), values.end(), 0.0);
            else
                std::copy(m_sums[i].begin(), m_sums[i].end(), values.begin());
            for (std::size_t k = 0; k < m_slots.size(); ++k) {
                const auto& s = m_slots[k];
                if (!s.used || !s.mark[i]) continue;
                const double p = s.values[i];
                for (std::size_t r = 0; r < n_r; ++r) values[r] += w[k * n_r + r] * p;
            }
            f(i, static_cast<const double*>(values.data()));
        }
    }

    static constexpr int n_slots = 16;

private:
    struct Slot {
        bool used = false;
        std::int64_t block = 0;
        std::vector<double> values;        // width, the block's sums
        std::vector<char> mark;            // width, 1 where touched
        std::vector<std::size_t> touched;  // indices touched
    };
    std::vector<double> slot_weights() const;  // [slot][replicate], 0 for unused slots
    void flush();
    int m_n_replicates = 0;
    std::size_t m_width = 0;
    std::uint64_t m_seed = 0;
    // m_sums[i][r]: sum of index i in replicate r (index-major, so a flush writes contiguous
    // memory); empty until index i is first flushed.
    std::vector<std::vector<double>> m_sums;
    std::size_t m_n_allocated = 0;
    std::vector<Slot> m_slots;
    int m_current = -1;
    std::vector<char> m_union_mark;  // scratch of flush()
};

}  // namespace bdisp::stats::detail
