#pragma once
// Physical constants used across the stages, SI units. Sources: docs/model.md.

namespace bdisp::constants {

/// Standard gravity (WMO, US Standard Atmosphere 1976), m/s^2. Geopotential height H = Phi / g0.
inline constexpr double g0_m_s2 = 9.80665;
/// Effective Earth radius of the US Standard Atmosphere 1976 for the geopotential-to-geometric
/// conversion h = R H / (R - H), m. Using the table's own radius keeps the conversion exact with
/// respect to the published table.
inline constexpr double earth_radius_geopotential_m = 6356766.0;
/// Specific gas constant of dry air, J/(kg K) (US Standard Atmosphere 1976: R*/M0 = 8314.32/28.9644).
inline constexpr double r_air_j_kg_k = 287.05287;
/// Specific gas constant of helium, J/(kg K) (Farley 2005; the paper's nomenclature).
inline constexpr double r_helium_j_kg_k = 2078.5;
/// WGS84 semi-major axis, m, and first eccentricity squared.
inline constexpr double wgs84_a_m = 6378137.0;
inline constexpr double wgs84_e2 = 6.69437999014e-3;
/// Earth's angular velocity, rad/s.
inline constexpr double earth_omega_rad_s = 7.2921159e-5;
inline constexpr double pi = 3.14159265358979323846;
inline constexpr double deg_to_rad = pi / 180.0;

}  // namespace bdisp::constants

namespace bdisp {

/// Geometric altitude above mean sea level (m) from geopotential height H (gpm):
/// with g(h) = g0 (R/(R+h))^2, dH = g(h)/g0 dh integrates to H = R h/(R+h), so h = R H/(R - H).
constexpr double geometric_from_geopotential_height_m(double geopotential_height_m) {
    constexpr double r = constants::earth_radius_geopotential_m;
    return r * geopotential_height_m / (r - geopotential_height_m);
}

/// Inverse of geometric_from_geopotential_height_m: H = R h/(R + h), gpm.
constexpr double geopotential_height_from_geometric_m(double altitude_m) {
    constexpr double r = constants::earth_radius_geopotential_m;
    return r * altitude_m / (r + altitude_m);
}

}  // namespace bdisp
