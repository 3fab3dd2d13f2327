#pragma once
// A lon/lat rectangle written as a GeoJSON Polygon, the target area of the CLI tests of window and
// montecarlo.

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

}  // namespace bdisp::test
