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
    nlohmann::ordered_json properties = nlohmann::ordered_json::object();
};

/// A longitude wrapped into [-180, 180), degrees.
double wrap_longitude_deg(double lon_deg);

/// A line (or a ring, `ring` true) cut where it crosses the antimeridian, as RFC 7946 section
/// 3.1.9 asks, each part with its longitudes in [-180, 180] (a cut point at -180 or 180, every
/// other point wrapped into [-180, 180)). The positions may come in any longitude convention, or
/// unwrapped past ±180 (a simulated drift): each step is taken the shorter way round (|Δλ| <= 180).
/// A line is cut at each crossing, the cut point's latitude and altitude linear in longitude; a
/// ring (no repeated first point; less than 360 degrees of longitude wide, e.g. an ellipse) is
/// clipped to each 360-degree strip it reaches (Sutherland-Hodgman), one ring per strip. One part
/// when nothing crosses.
std::vector<std::vector<GeoPoint>> split_at_antimeridian(const std::vector<GeoPoint>& points, bool ring);

/// A GeoJSON FeatureCollection; positions are [lon, lat, altitude_m], longitudes in [-180, 180]:
/// a line or polygon that crosses the antimeridian becomes a MultiLineString or MultiPolygon
/// (split_at_antimeridian).
std::string to_geojson(const std::vector<GeoFeature>& features);

/// A KML document; geometries with altitudeMode absolute (metres above mean sea level), the
/// properties as ExtendedData; longitudes as in to_geojson, a crossing geometry as a
/// MultiGeometry of its parts.
std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name);

}  // namespace bdisp::report
