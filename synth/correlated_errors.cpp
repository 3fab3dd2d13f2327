#include "synth/correlated_errors.hpp"

#include "core/error.hpp"
#include "core/random.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace bdisp::synth {

long valid_time_lattice_h(const std::vector<long>& steps_h, const std::vector<long>& run_hours) {
    long g = 24;
    for (long s : steps_h) g = std::gcd(g, s);
    for (long a : run_hours)
        for (long b : run_hours) g = std::gcd(g, std::abs(a - b));
    return std::max(g, 1L);
}

SeparableTimeDrivers::SeparableTimeDrivers(std::size_t n_drivers, const std::vector<long>& steps_h, long lattice_h,
                                           const TimeCorrelation& time, std::uint64_t seed)
    : m_n_drivers(n_drivers), m_lattice_h(lattice_h), m_seed(seed) {
    if (steps_h.empty() || lattice_h < 1) throw DataError("time-correlated errors need steps and a lattice");
    if (!(time.tau_h >= 0.0) || !(time.tau_base_h >= 0.0))
        throw DataError(fmt::format("tau_h = {} and tau_base_h = {} must be >= 0", time.tau_h, time.tau_base_h));
    const auto [lo, hi] = std::minmax_element(steps_h.begin(), steps_h.end());
    m_first_step_h = *lo;
    for (long s : steps_h)
        if ((s - m_first_step_h) % lattice_h != 0)
            throw DataError(fmt::format("step {} h is not on the {} h valid-time lattice", s, lattice_h));
    m_n_points = static_cast<std::size_t>((*hi - *lo) / lattice_h) + 1;
    m_c = time.tau_h > 0.0 ? std::exp(-static_cast<double>(lattice_h) / time.tau_h) : 0.0;
    m_tau_base_s = time.tau_base_h * seconds_per_hour;
    m_row.assign(m_n_points * m_n_drivers, 0.0);
}

void SeparableTimeDrivers::next_run(UtcSeconds base) {
    if (m_started && base <= m_base) throw DataError("time-correlated errors need increasing base times");
    const UtcSeconds g_s = m_lattice_h * seconds_per_hour;
    Rng rng(derive_seed(m_seed, {0x74696d65 /* "time" */, base}));
    const double s_c = std::sqrt(1.0 - m_c * m_c);
    std::vector<double> next(m_row.size());
    if (!m_started) {
        // The first row: an AR(1) chain in valid time for every driver.
        for (std::size_t d = 0; d < m_n_drivers; ++d) {
            double x = rng.normal();
            next[d] = x;
            for (std::size_t k = 1; k < m_n_points; ++k) next[k * m_n_drivers + d] = x = m_c * x + s_c * rng.normal();
        }
    } else {
        const UtcSeconds shift_s = base - m_base;
        if (shift_s % g_s != 0)
            throw DataError(fmt::format("base time {} is not on the {} h lattice", format_iso8601(base), m_lattice_h));
        const auto shift = static_cast<std::size_t>(shift_s / g_s);
        const double a = m_tau_base_s > 0.0 ? std::exp(-static_cast<double>(shift_s) / m_tau_base_s) : 0.0;
        const double s_a = std::sqrt(1.0 - a * a);
        for (std::size_t d = 0; d < m_n_drivers; ++d) {
            // The previous row at this run's valid times, carried forward by its chain past its end.
            double last = m_row[(m_n_points - 1) * m_n_drivers + d];
            std::size_t last_index = m_n_points - 1;
            double y = 0.0;
            for (std::size_t k = 0; k < m_n_points; ++k) {
                const std::size_t kp = k + shift;
                double prev;
                if (kp < m_n_points) {
                    prev = m_row[kp * m_n_drivers + d];
                } else {
                    // The previous row's chain carried past its last point up to kp.
                    for (; last_index < kp; ++last_index) last = m_c * last + s_c * rng.normal();
                    prev = last;
                }
                y = k == 0 ? rng.normal() : m_c * y + s_c * rng.normal();
                next[k * m_n_drivers + d] = a * prev + s_a * y;
            }
        }
    }
    m_row.swap(next);
    m_base = base;
    m_started = true;
}

std::span<const double> SeparableTimeDrivers::at_step(long step_h) const {
    if (!m_started) throw DataError("time-correlated errors asked before the first run");
    const long k = (step_h - m_first_step_h) / m_lattice_h;
    if (step_h < m_first_step_h || (step_h - m_first_step_h) % m_lattice_h != 0 ||
        static_cast<std::size_t>(k) >= m_n_points)
        throw DataError(fmt::format("step {} h is not one of the time-correlated steps", step_h));
    return {m_row.data() + static_cast<std::size_t>(k) * m_n_drivers, m_n_drivers};
}

std::vector<double> exponential_process_from_drivers(std::span<const double> altitudes_m, double r0, double z_m,
                                                     const FineGrid& grid, std::span<const double> drivers) {
    if (!(r0 >= 0.0) || !(z_m > 0.0))
        throw DataError(fmt::format("exponential process needs R0 >= 0 and Z > 0, got R0 = {} and Z = {} m", r0, z_m));
    if (drivers.size() < grid.n + altitudes_m.size())
        throw DataError("exponential process: fewer drivers than nodes and altitudes");
    const double phi = std::exp(-grid.dz_m / z_m);
    const double s_phi = std::sqrt(1.0 - phi * phi);
    std::vector<double> node(grid.n);
    node[0] = drivers[0];
    for (std::size_t j = 1; j < grid.n; ++j) node[j] = phi * node[j - 1] + s_phi * drivers[j];
    const double sigma = std::sqrt(r0);
    std::vector<double> x(altitudes_m.size());
    double below_z = -1e300, below_x = 0.0;
    for (std::size_t k = 0; k < altitudes_m.size(); ++k) {
        const double z = altitudes_m[k];
        if (!(z >= grid.bottom_m && z < grid.top_m()))
            throw DataError(fmt::format("altitude {} m is outside the synthetic error grid {}..{} m", z, grid.bottom_m,
                                        grid.top_m()));
        if (k > 0 && !(z > altitudes_m[k - 1]))
            throw DataError(fmt::format("exponential process needs increasing altitudes, got {} m after {} m", z,
                                        altitudes_m[k - 1]));
        const auto j = static_cast<std::size_t>((z - grid.bottom_m) / grid.dz_m);
        const double z_node = grid.bottom_m + grid.dz_m * static_cast<double>(j);
        // The nearest known point below: node j, or an earlier altitude inside the same interval.
        double z1 = z_node, x1 = node[j];
        if (below_z >= z_node) {
            z1 = below_z;
            x1 = below_x;
        }
        const double z2 = z_node + grid.dz_m;
        const double x2 = node[j + 1];
        const double p1 = std::exp(-(z - z1) / z_m), p2 = std::exp(-(z2 - z) / z_m);
        const double den = 1.0 - p1 * p1 * p2 * p2;
        const double mean = (p1 * (1.0 - p2 * p2) * x1 + p2 * (1.0 - p1 * p1) * x2) / den;
        const double var = std::max(0.0, (1.0 - p1 * p1) * (1.0 - p2 * p2) / den);
        const double value = mean + std::sqrt(var) * drivers[grid.n + k];
        below_z = z;
        below_x = value;
        x[k] = sigma * value;
    }
    return x;
}

}  // namespace bdisp::synth
