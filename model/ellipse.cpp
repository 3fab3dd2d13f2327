#include "model/ellipse.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>

namespace bdisp::model {

double ellipse_scale_for_probability(double probability) {
    if (!(probability > 0.0 && probability < 1.0))
        throw DataError(fmt::format("the probability must be in (0, 1), not {}", probability));
    return std::sqrt(-2.0 * std::log1p(-probability));
}

Ellipse covariance_ellipse(double a, double d, double b, double k) {
    // Eigenvalues of [[a, b], [b, d]]: (a + d)/2 ± sqrt(((a − d)/2)² + b²).
    const double mean = 0.5 * (a + d);
    const double half = std::hypot(0.5 * (a - d), b);
    const double l1 = mean + half, l2 = std::max(mean - half, 0.0);
    // Major-axis direction θ from east (counter-clockwise): tan 2θ = 2b / (a − d).
    const double theta = 0.5 * std::atan2(2.0 * b, a - d);
    double azimuth = 90.0 - theta / constants::deg_to_rad;  // clockwise from north
    azimuth = std::fmod(azimuth + 360.0, 180.0);
    return {k * std::sqrt(l1), k * std::sqrt(l2), azimuth, k};
}

Ellipse axis_aligned_ellipse(double sigma_east_m, double sigma_north_m, double k) {
    if (sigma_east_m >= sigma_north_m) return {k * sigma_east_m, k * sigma_north_m, 90.0, k};
    return {k * sigma_north_m, k * sigma_east_m, 0.0, k};
}

bool inside(const Ellipse& e, double east_m, double north_m) {
    // Coordinates along the major (azimuth) and minor axes.
    const double az = e.azimuth_deg * constants::deg_to_rad;
    const double along = east_m * std::sin(az) + north_m * std::cos(az);
    const double across = east_m * std::cos(az) - north_m * std::sin(az);
    const double a = e.semi_major_m, b = e.semi_minor_m;
    if (b <= 0.0) return across == 0.0 && std::abs(along) <= a;
    return (along / a) * (along / a) + (across / b) * (across / b) <= 1.0;
}

std::vector<std::pair<double, double>> ellipse_outline(const Ellipse& e, int n_points) {
    std::vector<std::pair<double, double>> out;
    const double az = e.azimuth_deg * constants::deg_to_rad;
    for (int i = 0; i < n_points; ++i) {
        const double t = 2.0 * constants::pi * i / n_points;
        const double along = e.semi_major_m * std::cos(t), across = e.semi_minor_m * std::sin(t);
        out.emplace_back(along * std::sin(az) + across * std::cos(az), along * std::cos(az) - across * std::sin(az));
    }
    return out;
}

}  // namespace bdisp::model
