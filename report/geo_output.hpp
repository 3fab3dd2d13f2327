#pragma once
// Tracks, ellipses and points as GeoJSON (RFC 7946) and KML 2.2 (Google Earth, with altitude).

#include "core/antimeridian.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace bdisp::report {

/// A position; the cut at the antimeridian is core's (core/antimeridian.hpp), shared with the
/// track writer of `bdisp predict`.
using bdisp::GeoPoint;
using bdisp::split_at_antimeridian;
using bdisp::wrap_longitude_deg;

struct GeoFeature {
    enum class Kind { point, line, polygon };
    Kind kind = Kind::line;
    std::string name;
    std::vector<GeoPoint> points;  ///< polygon: the ring, not closed (the writer closes it)
    nlohmann::ordered_json properties = nlohmann::ordered_json::object();
};

/// A GeoJSON FeatureCollection; positions are [lon, lat, altitude_m], longitudes in [-180, 180]:
/// a line or polygon that crosses the antimeridian becomes a MultiLineString or MultiPolygon
/// (split_at_antimeridian).
std::string to_geojson(const std::vector<GeoFeature>& features);

/// A KML document; geometries with altitudeMode absolute (metres above mean sea level), the
/// properties as ExtendedData; longitudes as in to_geojson, a crossing geometry as a
/// MultiGeometry of its parts.
std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name);

}  // namespace bdisp::report
