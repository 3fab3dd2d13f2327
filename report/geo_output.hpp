#pragma once
// Tracks, ellipses and points as GeoJSON (RFC 7946) and KML 2.2 (Google Earth, with altitude).

#include "core/antimeridian.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace bdisp::report {

/// Text for XML (KML) and HTML, in content and in quoted attributes: & < > " escaped. The one escape
/// of the report library (GeoJSON/KML here, the HTML page in html_report.cpp).
std::string markup_escape(std::string_view text);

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
    /// GeoJSON properties; in KML the ExtendedData, except a string "description", which is the
    /// Placemark's <description>.
    nlohmann::ordered_json properties = nlohmann::ordered_json::object();
    /// A line's time: the UTC instant of each point, seconds since 1970 (fractional), or empty.
    /// GeoJSON: the property "times" (RFC 3339 strings, the shape of the coordinates); KML: a
    /// gx:Track beside the LineString (docs/cli.md, Time on every point). Ignored for points and polygons.
    std::vector<double> times_utc_s;
};

/// A GeoJSON FeatureCollection; positions are [lon, lat, altitude_m], longitudes in [-180, 180]:
/// a line or polygon that crosses the antimeridian becomes a MultiLineString or MultiPolygon
/// (split_at_antimeridian).
std::string to_geojson(const std::vector<GeoFeature>& features);

/// A KML document; geometries with altitudeMode absolute (metres above mean sea level), the
/// properties as ExtendedData; longitudes as in to_geojson, a crossing geometry as a
/// MultiGeometry of its parts. A line with times_utc_s is also written as a second Placemark
/// "NAME (time track)" holding a gx:Track (a gx:MultiTrack of the parts when it crosses the
/// antimeridian) with one <when> per <gx:coord>, which Google Earth plays back.
std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name);

}  // namespace bdisp::report
