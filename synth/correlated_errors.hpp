#pragma once
// Time-correlated forecast errors for `bdisp synth` (docs/synth.md, "Errors correlated in time").
// Every standard normal that drives the altitude process of a forecast is one coordinate of a
// Gaussian field over (base time b, valid time v) with the separable correlation
//   corr = exp(-|dv| / tau_h) exp(-|db| / tau_base_h),
// so along one run (db = 0) the error at step L + dt remembers the one at L as exp(-dt/tau_h),
// and runs of consecutive base times at the same valid time (dv = 0) as exp(-db/tau_base_h).
// The altitude process built from the drivers of one forecast is the exact exponential process
// R0 exp(-|dz|/Z) (an AR(1) on a fine grid, and the exact Ornstein-Uhlenbeck bridge to each level),
// whatever the time structure: time correlation and altitude covariance do not interfere.

#include "core/datetime.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace bdisp::synth {

/// The time structure of the injected errors.
struct TimeCorrelation {
    bool independent = false;  ///< every forecast's errors independent (the pre-issue-11 archives)
    double tau_h = 36.0;       ///< e-folding time along a run's steps, hours (0: independent steps)
    double tau_base_h = 48.0;  ///< e-folding time between base times at the same valid time, hours
};

/// Standard-normal drivers of the separable field, generated run after run (base times strictly
/// increasing). Valid times live on the lattice b + first_step + k g, g the greatest common divisor
/// of the steps, the base hours and 24 h, so every run's steps are lattice points.
/// Row b is a x (row b_prev at the same valid times) + sqrt(1 - a^2) x (a fresh AR(1) chain in v),
/// a = exp(-(b - b_prev)/tau_base): exact for the separable field, because row b_prev is carried
/// beyond its last valid time by its own AR(1) chain in v, whose innovation is uncorrelated with
/// everything generated before (all at earlier valid times). Deterministic: the normals of run b
/// come from a stream seeded by (seed, b).
class SeparableTimeDrivers {
public:
    /// steps_h: the forecast steps (positive, any order); lattice_h: the valid-time spacing g (a
    /// divisor of every step difference and of every base-time difference), hours.
    SeparableTimeDrivers(std::size_t n_drivers, const std::vector<long>& steps_h, long lattice_h,
                         const TimeCorrelation& time, std::uint64_t seed);

    /// Moves to the run of base time `base` (later than the previous one).
    void next_run(UtcSeconds base);
    /// The n_drivers standard normals of the current run at step `step_h` (one of the steps).
    std::span<const double> at_step(long step_h) const;

private:
    std::size_t m_n_drivers;
    long m_first_step_h, m_lattice_h;
    std::size_t m_n_points;
    double m_c;  // exp(-g / tau_h)
    double m_tau_base_s;
    std::uint64_t m_seed;
    bool m_started = false;
    UtcSeconds m_base = 0;
    std::vector<double> m_row;  // [point * n_drivers + driver]
};

/// Greatest common divisor of the steps, of the base hours' differences and of 24 h, hours.
long valid_time_lattice_h(const std::vector<long>& steps_h, const std::vector<long>& run_hours);

/// Fine altitude grid of the altitude process: z_j = bottom_m + j dz_m.
struct FineGrid {
    double bottom_m = -2000.0;
    double dz_m = 50.0;
    std::size_t n = 1241;  ///< to 60 km
    double top_m() const noexcept { return bottom_m + dz_m * static_cast<double>(n - 1); }
};

/// Drivers per variable: one per fine node and one per level (the bridge).
inline std::size_t drivers_per_variable(const FineGrid& grid, std::size_t n_levels) { return grid.n + n_levels; }

/// x(z_k) at strictly increasing altitudes within the grid, with cov = r0 exp(-|dz|/Z) exactly:
/// x on the nodes by the AR(1) x_{j+1} = phi x_j + sqrt(1 - phi^2) w_j (phi = exp(-dz/Z)), then at
/// each altitude the Ornstein-Uhlenbeck bridge between the nearest point below (node or earlier
/// altitude) and the node above: with phi1 = exp(-d1/Z), phi2 = exp(-d2/Z) (d1, d2 the distances),
///   mean = (phi1 (1 - phi2^2) x_below + phi2 (1 - phi1^2) x_above) / (1 - phi1^2 phi2^2),
///   var  = (1 - phi1^2)(1 - phi2^2) / (1 - phi1^2 phi2^2),
/// which is the exact conditional law (Markov property). drivers: grid.n node drivers, then one
/// per altitude. Throws DataError for an altitude outside the grid or not increasing.
std::vector<double> exponential_process_from_drivers(std::span<const double> altitudes_m, double r0, double z_m,
                                                     const FineGrid& grid, std::span<const double> drivers);

}  // namespace bdisp::synth
