#include "core/antimeridian.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp {

namespace {

// The point of segment a-b at longitude `lon` (linear in longitude; a.lon != b.lon).
GeoPoint at_longitude(const GeoPoint& a, const GeoPoint& b, double lon) {
    const double t = (lon - a.lon_deg) / (b.lon_deg - a.lon_deg);
    return {a.lat_deg + t * (b.lat_deg - a.lat_deg), lon, a.altitude_m + t * (b.altitude_m - a.altitude_m)};
}

// The strip k holds the unwrapped longitudes [360 k - 180, 360 k + 180).
// A longitude that is not finite (never written by bdisp) stays in strip 0 rather than overflow.
long strip_of(double lon_deg) {
    return std::isfinite(lon_deg) ? static_cast<long>(std::floor((lon_deg + 180.0) / 360.0)) : 0;
}

GeoPoint shifted(GeoPoint p, long strip) {
    if (strip != 0) p.lon_deg -= 360.0 * static_cast<double>(strip);
    return p;
}

// Sutherland-Hodgman: the part of the ring on the side of the meridian `lon` that `keep_east` says.
std::vector<GeoPoint> clip_ring(const std::vector<GeoPoint>& ring, double lon, bool keep_east) {
    std::vector<GeoPoint> out;
    auto inside = [&](const GeoPoint& p) { return keep_east ? p.lon_deg >= lon : p.lon_deg <= lon; };
    for (std::size_t i = 0; i < ring.size(); ++i) {
        const GeoPoint& a = ring[i];
        const GeoPoint& b = ring[(i + 1) % ring.size()];
        if (inside(a)) out.push_back(a);
        if (inside(a) != inside(b)) out.push_back(at_longitude(a, b, lon));
    }
    return out;
}

}  // namespace

double wrap_longitude_deg(double lon_deg) {
    if (lon_deg >= -180.0 && lon_deg < 180.0) return lon_deg;  // exact: no rounding of what is in range
    double l = std::fmod(lon_deg + 180.0, 360.0);
    if (l < 0.0) l += 360.0;
    return l - 180.0;
}

namespace {

// Unwrapped: the first longitude in [-180, 180), each next one shifted by the multiple of 360
// that brings it nearest the one before (the shorter way round; no shift, no rounding).
std::vector<GeoPoint> unwrapped(const std::vector<GeoPoint>& points) {
    std::vector<GeoPoint> u = points;
    u[0].lon_deg = wrap_longitude_deg(u[0].lon_deg);
    for (std::size_t i = 1; i < u.size(); ++i) {
        const double turns = std::round((u[i - 1].lon_deg - points[i].lon_deg) / 360.0);
        if (turns != 0.0) u[i].lon_deg = points[i].lon_deg + 360.0 * turns;
    }
    return u;
}

}  // namespace

LineParts split_line_at_antimeridian(const std::vector<GeoPoint>& points, const std::vector<double>& values) {
    LineParts out;
    if (points.empty()) return out;
    const bool carry = !values.empty();
    if (carry && values.size() != points.size())
        throw DataError(fmt::format("a line of {} points was given {} values to carry; one per point is needed",
                                    points.size(), values.size()));
    const std::vector<GeoPoint> u = unwrapped(points);
    long k = strip_of(u[0].lon_deg);
    out.parts.push_back({shifted(u[0], k)});
    if (carry) out.values.push_back({values[0]});
    for (std::size_t i = 1; i < u.size(); ++i) {
        const long next = strip_of(u[i].lon_deg);
        bool cut_here = false;
        while (next != k) {  // one cut per meridian 360 k +- 180 crossed
            const double cut =
                next > k ? 360.0 * static_cast<double>(k) + 180.0 : 360.0 * static_cast<double>(k) - 180.0;
            const GeoPoint c = at_longitude(u[i - 1], u[i], cut);
            // The carried value is linear in longitude between the two points, as latitude and altitude are.
            const double f = (cut - u[i - 1].lon_deg) / (u[i].lon_deg - u[i - 1].lon_deg);
            const double cv = carry ? values[i - 1] + f * (values[i] - values[i - 1]) : 0.0;
            out.parts.back().push_back(shifted(c, k));
            if (carry) out.values.back().push_back(cv);
            k += next > k ? 1 : -1;
            out.parts.push_back({shifted(c, k)});
            if (carry) out.values.push_back({cv});
            cut_here = true;
        }
        // A point exactly on the cut is the cut point already; any other point is kept, also one
        // at the position of the one before (a balloon rising in calm air).
        const GeoPoint p = shifted(u[i], k);
        if (!cut_here || p.lon_deg != out.parts.back().back().lon_deg || p.lat_deg != out.parts.back().back().lat_deg) {
            out.parts.back().push_back(p);
            if (carry) out.values.back().push_back(values[i]);
        }
    }
    return out;
}

std::vector<std::vector<GeoPoint>> split_at_antimeridian(const std::vector<GeoPoint>& points, bool ring) {
    if (points.empty()) return {};
    if (!ring) return split_line_at_antimeridian(points, {}).parts;
    const std::vector<GeoPoint> u = unwrapped(points);
    std::vector<std::vector<GeoPoint>> parts;
    long lo = strip_of(u[0].lon_deg), hi = lo;
    for (const auto& p : u) lo = std::min(lo, strip_of(p.lon_deg)), hi = std::max(hi, strip_of(p.lon_deg));
    for (long k = lo; k <= hi; ++k) {
        std::vector<GeoPoint> part = u;
        if (k > lo) part = clip_ring(part, 360.0 * static_cast<double>(k) - 180.0, true);
        if (k < hi) part = clip_ring(part, 360.0 * static_cast<double>(k) + 180.0, false);
        // A ring that only touches the strip's edge leaves a degenerate part: dropped.
        double twice_area = 0.0;
        for (std::size_t i = 0; i < part.size(); ++i) {
            const GeoPoint& a = part[i];
            const GeoPoint& b = part[(i + 1) % part.size()];
            twice_area += a.lon_deg * b.lat_deg - b.lon_deg * a.lat_deg;
        }
        if (part.size() < 3 || std::abs(twice_area) < 1e-12) continue;
        for (auto& p : part) p = shifted(p, k);
        parts.push_back(std::move(part));
    }
    return parts;
}

}  // namespace bdisp
