#pragma once
// A lon/lat rectangle written as a GeoJSON Polygon, the target area of the CLI tests of window and
// montecarlo, and the ellipse size it is drawn from.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

namespace bdisp::test {

/// Writes dir/name: the rectangle centred at (lat0, lon0) with the half-sides given, degrees.
inline std::filesystem::path write_target_square(const std::filesystem::path& dir, const std::string& name, double lat0,
                                                 double lon0, double half_lat_deg, double half_lon_deg) {
    const std::filesystem::path f = dir / name;
    std::ofstream out(f);
    out.precision(12);
    out << "{\"type\":\"Polygon\",\"coordinates\":[[[" << lon0 - half_lon_deg << "," << lat0 - half_lat_deg << "],["
        << lon0 + half_lon_deg << "," << lat0 - half_lat_deg << "],[" << lon0 + half_lon_deg << ","
        << lat0 + half_lat_deg << "],[" << lon0 - half_lon_deg << "," << lat0 + half_lat_deg << "],["
        << lon0 - half_lon_deg << "," << lat0 - half_lat_deg << "]]]}";
    return f;
}

/// The larger semi-axis of the 1-sigma ellipse, m: the square root of the covariance's larger eigenvalue.
inline double larger_semi_axis_m(double sigma_east_m, double sigma_north_m, double correlation) {
    const double ve = sigma_east_m * sigma_east_m, vn = sigma_north_m * sigma_north_m;
    const double c = correlation * sigma_east_m * sigma_north_m;
    return std::sqrt(0.5 * (ve + vn) + std::sqrt(0.25 * (ve - vn) * (ve - vn) + c * c));
}

}  // namespace bdisp::test
