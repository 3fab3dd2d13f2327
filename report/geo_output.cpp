#include "report/geo_output.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::report {

namespace {

nlohmann::ordered_json position(const GeoPoint& p) {
    return nlohmann::ordered_json::array({p.lon_deg, p.lat_deg, p.altitude_m});
}

// The point of segment a-b at longitude `lon` (linear in longitude; a.lon != b.lon).
GeoPoint at_longitude(const GeoPoint& a, const GeoPoint& b, double lon) {
    const double t = (lon - a.lon_deg) / (b.lon_deg - a.lon_deg);
    return {a.lat_deg + t * (b.lat_deg - a.lat_deg), lon, a.altitude_m + t * (b.altitude_m - a.altitude_m)};
}

// The strip k holds the unwrapped longitudes [360 k - 180, 360 k + 180).
long strip_of(double lon_deg) { return static_cast<long>(std::floor((lon_deg + 180.0) / 360.0)); }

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

std::string xml_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string kml_coordinates(const std::vector<GeoPoint>& pts, bool close) {
    std::string s;
    for (const auto& p : pts) s += fmt::format("{:.7f},{:.7f},{:.1f} ", p.lon_deg, p.lat_deg, p.altitude_m);
    if (close && !pts.empty()) s += fmt::format("{:.7f},{:.7f},{:.1f}", pts[0].lon_deg, pts[0].lat_deg, pts[0].altitude_m);
    return s;
}

}  // namespace

double wrap_longitude_deg(double lon_deg) {
    if (lon_deg >= -180.0 && lon_deg < 180.0) return lon_deg;  // exact: no rounding of what is in range
    double l = std::fmod(lon_deg + 180.0, 360.0);
    if (l < 0.0) l += 360.0;
    return l - 180.0;
}

std::vector<std::vector<GeoPoint>> split_at_antimeridian(const std::vector<GeoPoint>& points, bool ring) {
    if (points.empty()) return {};
    // Unwrapped: the first longitude in [-180, 180), each next one shifted by the multiple of 360
    // that brings it nearest the one before (the shorter way round; no shift, no rounding).
    std::vector<GeoPoint> u = points;
    u[0].lon_deg = wrap_longitude_deg(u[0].lon_deg);
    for (std::size_t i = 1; i < u.size(); ++i) {
        const double turns = std::round((u[i - 1].lon_deg - points[i].lon_deg) / 360.0);
        if (turns != 0.0) u[i].lon_deg = points[i].lon_deg + 360.0 * turns;
    }
    std::vector<std::vector<GeoPoint>> parts;
    if (ring) {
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
    long k = strip_of(u[0].lon_deg);
    parts.push_back({shifted(u[0], k)});
    for (std::size_t i = 1; i < u.size(); ++i) {
        const long next = strip_of(u[i].lon_deg);
        while (next != k) {  // one cut per meridian 360 k +- 180 crossed
            const double cut = next > k ? 360.0 * static_cast<double>(k) + 180.0 : 360.0 * static_cast<double>(k) - 180.0;
            const GeoPoint c = at_longitude(u[i - 1], u[i], cut);
            parts.back().push_back(shifted(c, k));
            k += next > k ? 1 : -1;
            parts.push_back({shifted(c, k)});
        }
        const GeoPoint p = shifted(u[i], k);
        if (p.lon_deg != parts.back().back().lon_deg || p.lat_deg != parts.back().back().lat_deg)
            parts.back().push_back(p);
    }
    return parts;
}

std::string to_geojson(const std::vector<GeoFeature>& features) {
    nlohmann::ordered_json fc;
    fc["type"] = "FeatureCollection";
    fc["features"] = nlohmann::ordered_json::array();
    for (const auto& f : features) {
        nlohmann::ordered_json g;
        const bool polygon = f.kind == GeoFeature::Kind::polygon;
        auto coordinates = [polygon](const std::vector<GeoPoint>& part) {
            nlohmann::ordered_json c = nlohmann::ordered_json::array();
            for (const auto& p : part) c.push_back(position(p));
            if (polygon && !part.empty()) c.push_back(position(part[0]));  // RFC 7946: closed rings
            return polygon ? nlohmann::ordered_json::array({c}) : c;
        };
        if (f.kind == GeoFeature::Kind::point) {
            nlohmann::ordered_json c = nlohmann::ordered_json::array();
            if (!f.points.empty()) {
                GeoPoint p = f.points[0];
                p.lon_deg = wrap_longitude_deg(p.lon_deg);
                c = position(p);
            }
            g = {{"type", "Point"}, {"coordinates", c}};
        } else {
            const auto parts = split_at_antimeridian(f.points, polygon);
            if (parts.size() <= 1) {
                g = {{"type", polygon ? "Polygon" : "LineString"},
                     {"coordinates", coordinates(parts.empty() ? std::vector<GeoPoint>{} : parts[0])}};
            } else {
                nlohmann::ordered_json multi = nlohmann::ordered_json::array();
                for (const auto& part : parts) multi.push_back(coordinates(part));
                g = {{"type", polygon ? "MultiPolygon" : "MultiLineString"}, {"coordinates", multi}};
            }
        }
        nlohmann::ordered_json props = f.properties;
        props["name"] = f.name;
        fc["features"].push_back({{"type", "Feature"}, {"properties", props}, {"geometry", g}});
    }
    return fc.dump(1) + "\n";
}

std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name) {
    std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n";
    s += "<name>" + xml_escape(document_name) + "</name>\n";
    s += "<Style id=\"track\"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle></Style>\n";
    s += "<Style id=\"ellipse\"><LineStyle><color>ff00ffff</color><width>2</width></LineStyle>"
         "<PolyStyle><color>4000ffff</color></PolyStyle></Style>\n";
    for (const auto& f : features) {
        s += "<Placemark>\n<name>" + xml_escape(f.name) + "</name>\n";
        s += f.kind == GeoFeature::Kind::polygon ? "<styleUrl>#ellipse</styleUrl>\n" : "<styleUrl>#track</styleUrl>\n";
        if (!f.properties.empty()) {
            s += "<ExtendedData>\n";
            for (const auto& [k, v] : f.properties.items())
                s += "<Data name=\"" + xml_escape(k) + "\"><value>" +
                     xml_escape(v.is_string() ? v.get<std::string>() : v.dump()) + "</value></Data>\n";
            s += "</ExtendedData>\n";
        }
        if (f.kind == GeoFeature::Kind::point) {
            std::vector<GeoPoint> p(f.points.begin(), f.points.begin() + std::min<std::size_t>(1, f.points.size()));
            for (auto& q : p) q.lon_deg = wrap_longitude_deg(q.lon_deg);
            s += "<Point><altitudeMode>absolute</altitudeMode><coordinates>" + kml_coordinates(p, false) +
                 "</coordinates></Point>\n";
        } else {
            const bool polygon = f.kind == GeoFeature::Kind::polygon;
            const auto parts = split_at_antimeridian(f.points, polygon);
            if (parts.size() > 1) s += "<MultiGeometry>\n";
            for (const auto& part : parts)
                s += polygon ? "<Polygon><altitudeMode>absolute</altitudeMode><outerBoundaryIs><LinearRing><coordinates>" +
                                   kml_coordinates(part, true) + "</coordinates></LinearRing></outerBoundaryIs></Polygon>\n"
                             : "<LineString><altitudeMode>absolute</altitudeMode><coordinates>" +
                                   kml_coordinates(part, false) + "</coordinates></LineString>\n";
            if (parts.size() > 1) s += "</MultiGeometry>\n";
        }
        s += "</Placemark>\n";
    }
    return s + "</Document>\n</kml>\n";
}

}  // namespace bdisp::report
