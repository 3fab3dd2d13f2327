#pragma once
// WGS84 radii of curvature, for converting between metres east/north and degrees (Eq. 1).

#include "core/constants.hpp"

#include <algorithm>
#include <cmath>

namespace bdisp {

/// Meridional radius of curvature M(φ) = a (1 − e²) / (1 − e² sin²φ)^(3/2), m, from sin φ.
inline double meridional_radius_of_sin_m(double sin_lat) {
    const double w = 1.0 - constants::wgs84_e2 * sin_lat * sin_lat;
    return constants::wgs84_a_m * (1.0 - constants::wgs84_e2) / (w * std::sqrt(w));
}

/// Meridional radius of curvature M(φ), m: V_N = M dφ/dt.
inline double meridional_radius_m(double lat_deg) {
    return meridional_radius_of_sin_m(std::sin(lat_deg * constants::deg_to_rad));
}

/// Prime-vertical radius of curvature N(φ) = a / (1 − e² sin²φ)^(1/2), m, from sin φ.
inline double prime_vertical_radius_of_sin_m(double sin_lat) {
    return constants::wgs84_a_m / std::sqrt(1.0 - constants::wgs84_e2 * sin_lat * sin_lat);
}

/// Prime-vertical radius of curvature N(φ), m. The radius of the parallel (the paper's R_e) is
/// N cos φ: V_E = N cos φ dλ/dt.
inline double prime_vertical_radius_m(double lat_deg) {
    return prime_vertical_radius_of_sin_m(std::sin(lat_deg * constants::deg_to_rad));
}

/// Metres east per degree of longitude at latitude φ (plus altitude h above the ellipsoid).
inline double metres_per_degree_lon(double lat_deg, double altitude_m = 0.0) {
    return (prime_vertical_radius_m(lat_deg) + altitude_m) * std::cos(lat_deg * constants::deg_to_rad) *
           constants::deg_to_rad;
}

/// Metres north per degree of latitude at latitude φ (plus altitude h).
inline double metres_per_degree_lat(double lat_deg, double altitude_m = 0.0) {
    return (meridional_radius_m(lat_deg) + altitude_m) * constants::deg_to_rad;
}

/// The IUGG mean Earth radius R1 = (2a + b)/3, m: the sphere of great_circle_distance_m.
inline constexpr double mean_earth_radius_m = 6371008.8;

/// Great-circle distance between two points on the sphere of radius mean_earth_radius_m, m, by the
/// haversine formula d = 2R asin(sqrt(sin²(Δφ/2) + cos φ1 cos φ2 sin²(Δλ/2))) (well conditioned at
/// small distances; within 0.5% of the WGS84 geodesic). Longitudes in either convention.
inline double great_circle_distance_m(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg) {
    const double p1 = lat1_deg * constants::deg_to_rad, p2 = lat2_deg * constants::deg_to_rad;
    const double dp = p2 - p1, dl = (lon2_deg - lon1_deg) * constants::deg_to_rad;
    const double h =
        std::sin(dp / 2) * std::sin(dp / 2) + std::cos(p1) * std::cos(p2) * std::sin(dl / 2) * std::sin(dl / 2);
    return 2.0 * mean_earth_radius_m * std::asin(std::sqrt(std::min(1.0, h)));
}

}  // namespace bdisp
