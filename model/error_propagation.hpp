#pragma once
// Propagation of forecast and inflation errors onto the balloon's horizontal position: the
// paper's Eq. (10), extended to the full east-north covariance. Derivation in docs/dispersion.md.
//
// With e_E(h) = ∫_{h0}^{h} [ΔV_E/Vz − (V_E/Vz²)(∂f/∂p Δp + ∂f/∂T ΔT + ∂f/∂M ΔM)] dz (Eq. 9, metres)
// and independent zero-mean errors, every variance and covariance is a sum of terms
//   Q(h) = ∫∫_{h0}^{h} g1(z1) g2(z2) R(z1, z2) dz1 dz2,
// with g = 1/Vz (wind), −(V_E/Vz²)∂f/∂x or −(V_N/Vz²)∂f/∂x (x = p, T, M).

#include <functional>
#include <span>
#include <vector>

namespace bdisp::model {

/// Q(h_n) for every sample n of increasing altitudes z (m), by the trapezoid rule on the samples
/// in both variables, for any covariance kernel R(z1, z2). O(N²) kernel evaluations in all.
std::vector<double> cumulative_double_integral(std::span<const double> z_m, std::span<const double> g1,
                                               std::span<const double> g2,
                                               const std::function<double(double, double)>& kernel);

/// The same sums for the exponential kernel R = r0 exp(-|z1 - z2|/z_m) in O(N), by the recursion
/// the kernel allows: F_{n+1} = exp(-(z_{n+1} - z_n)/Z) (F_n + W_n g_n). length_m may be +infinity
/// (a constant kernel: the gas-mass term). Equal to cumulative_double_integral to rounding.
std::vector<double> cumulative_double_integral_exponential(std::span<const double> z_m, std::span<const double> g1,
                                                           std::span<const double> g2, double r0, double length_m);

/// An exponential error model of one variable: R(dz) = r0 exp(-|dz|/z_m), r0 in the SI unit squared.
struct ExponentialModel {
    double r0 = 0.0;
    double z_m = 1000.0;
};

/// The error models that enter Eq. (10).
struct PropagationModels {
    ExponentialModel u, v, t, p;
    double sigma_gas_mass_kg = 0.0;
    /// Lag-0 correlation of the u and v errors (the paper assumes 0). With a non-zero value the
    /// cross-covariance is rho sqrt(r0_u r0_v) exp(-|dz|/Z_uv), Z_uv = (Z_u + Z_v)/2.
    double uv_correlation = 0.0;
    /// Lag-0 correlation of the T and p errors (stats measures it; Eq. 10 here ignores it, LinCov
    /// and the Monte Carlo use it).
    double tp_correlation = 0.0;
    /// Optional general kernels (an empirical covariance): when set, used instead of the
    /// exponential models through the O(N²) quadrature.
    std::function<double(double, double)> kernel_u, kernel_v, kernel_t, kernel_p;
};

/// Samples of the predicted ascent, SI units, strictly increasing altitude and Vz > 0.
struct AscentSamples {
    std::vector<double> altitude_m, v_east_m_s, v_north_m_s, v_up_m_s;
    std::vector<double> dvz_dp, dvz_dt, dvz_dm;  ///< ∂Vz/∂p (m/s/Pa), ∂Vz/∂T (m/s/K), ∂Vz/∂M (m/s/kg)
};

enum class Quadrature { recursive, general };

/// Variances and covariances of the position error at one altitude, m².
struct PositionErrorTerms {
    double east_wind = 0, east_p = 0, east_t = 0, east_m = 0;
    double north_wind = 0, north_p = 0, north_t = 0, north_m = 0;
    double cross_wind = 0, cross_p = 0, cross_t = 0, cross_m = 0;  ///< cov(e_E, e_N) contributions

    double var_east_m2() const { return east_wind + east_p + east_t + east_m; }
    double var_north_m2() const { return north_wind + north_p + north_t + north_m; }
    double cov_east_north_m2() const { return cross_wind + cross_p + cross_t + cross_m; }
};

/// Eq. (10) and the cross-covariance at every sample of the ascent. Throws DataError when the
/// altitudes do not increase or Vz <= 0 (Eq. 10 divides by Vz: stop at float).
std::vector<PositionErrorTerms> propagate_errors(const AscentSamples& ascent, const PropagationModels& models,
                                                 Quadrature quadrature);

/// The same into `out` (resized to one entry per sample): with the recursive quadrature and
/// exponential models it allocates nothing once `out` has the capacity, and evaluates the 13 terms
/// in one pass with one exp per model and step, so a caller that repeats Eq. (10) (a sweep of
/// launches, a Monte Carlo) reuses one buffer. Equal to the other overload to rounding.
void propagate_errors(const AscentSamples& ascent, const PropagationModels& models, Quadrature quadrature,
                      std::vector<PositionErrorTerms>& out);

}  // namespace bdisp::model
