#pragma once
// Tracks, ellipses and points as GeoJSON (RFC 7946) and KML 2.2 (Google Earth, with altitude).

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace bdisp::report {

struct GeoPoint {
    double lat_deg = 0.0;
    double lon_deg = 0.0;
    double altitude_m = 0.0;
};

struct GeoFeature {
    enum class Kind { point, line, polygon };
    Kind kind = Kind::line;
    std::string name;
    std::vector<GeoPoint> points;  ///< polygon: the ring, not closed (the writer closes it)
    /// GeoJSON properties; in KML the ExtendedData, except a string "description", which is the
    /// Placemark's <description>.
    nlohmann::ordered_json properties = nlohmann::ordered_json::object();
};

/// A GeoJSON FeatureCollection; positions are [lon, lat, altitude_m].
std::string to_geojson(const std::vector<GeoFeature>& features);

/// A KML document; geometries with altitudeMode absolute (metres above mean sea level), the
/// properties as ExtendedData.
std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name);

}  // namespace bdisp::report
