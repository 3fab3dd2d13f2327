#pragma once
// Exact sampling of a zero-mean stationary Gaussian process with the exponential
// autocorrelation R(dz) = R0 exp(-|dz| / Z) (an Ornstein-Uhlenbeck process in altitude).

#include "core/random.hpp"

#include <span>
#include <vector>

namespace bdisp {

/// Draws x(z_i) at strictly increasing altitudes z_i (m, any spacing). The process is Markov, so
///   x_0 ~ N(0, R0),  x_{i+1} = phi_i x_i + sqrt(R0 (1 - phi_i^2)) w_i,  phi_i = exp(-(z_{i+1}-z_i)/Z),
/// with w_i ~ N(0, 1) is exact: cov(x_i, x_j) = R0 exp(-|z_i - z_j|/Z) for every pair, not only
/// for neighbours, and on any grid. r0 in the variable's SI unit squared, length_m = Z > 0.
std::vector<double> sample_exponential_process(std::span<const double> altitudes_m, double r0, double length_m,
                                               Rng& rng);

}  // namespace bdisp
