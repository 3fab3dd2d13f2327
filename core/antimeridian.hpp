#pragma once
// Positions cut where they cross the antimeridian (RFC 7946 section 3.1.9), for the GeoJSON and
// KML that bdisp writes (report/geo_output, and through it report/trajectory_writer).

#include <vector>

namespace bdisp {

struct GeoPoint {
    double lat_deg = 0.0;
    double lon_deg = 0.0;
    double altitude_m = 0.0;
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

/// A line cut as split_at_antimeridian(points, false) cuts it, with one value carried along each
/// point (the UTC instant of a track's point): `values` empty or one per point; `values` of the
/// result, when given, has the shape of `parts`, a cut point's value linear in longitude between
/// its two neighbours as its latitude and altitude are.
struct LineParts {
    std::vector<std::vector<GeoPoint>> parts;
    std::vector<std::vector<double>> values;
};
LineParts split_line_at_antimeridian(const std::vector<GeoPoint>& points, const std::vector<double>& values);

}  // namespace bdisp
