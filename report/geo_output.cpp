#include "report/geo_output.hpp"

#include "core/datetime.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

namespace bdisp::report {

namespace {

nlohmann::ordered_json position(const GeoPoint& p) {
    return nlohmann::ordered_json::array({p.lon_deg, p.lat_deg, p.altitude_m});
}

std::string kml_coordinates(const std::vector<GeoPoint>& pts, bool close) {
    std::string s;
    for (const auto& p : pts) s += fmt::format("{:.7f},{:.7f},{:.1f} ", p.lon_deg, p.lat_deg, p.altitude_m);
    if (close && !pts.empty())
        s += fmt::format("{:.7f},{:.7f},{:.1f}", pts[0].lon_deg, pts[0].lat_deg, pts[0].altitude_m);
    return s;
}

nlohmann::ordered_json time_strings(const std::vector<double>& times_utc_s) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (double t : times_utc_s) a.push_back(format_iso8601_ms(t));
    return a;
}

// gx:Track (KML 2.2's Google extension): the <when> elements, then as many <gx:coord> "lon lat alt".
std::string kml_gx_track(const std::vector<GeoPoint>& pts, const std::vector<double>& times_utc_s) {
    std::string s = "<gx:Track><altitudeMode>absolute</altitudeMode>\n";
    for (double t : times_utc_s) s += "<when>" + format_iso8601_ms(t) + "</when>\n";
    for (const auto& p : pts)
        s += fmt::format("<gx:coord>{:.7f} {:.7f} {:.1f}</gx:coord>\n", p.lon_deg, p.lat_deg, p.altitude_m);
    return s + "</gx:Track>\n";
}

bool timed_line(const GeoFeature& f) { return f.kind == GeoFeature::Kind::line && !f.times_utc_s.empty(); }

}  // namespace

std::string markup_escape(std::string_view s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

std::string to_geojson(const std::vector<GeoFeature>& features) {
    nlohmann::ordered_json fc;
    fc["type"] = "FeatureCollection";
    fc["features"] = nlohmann::ordered_json::array();
    for (const auto& f : features) {
        nlohmann::ordered_json g;
        const bool polygon = f.kind == GeoFeature::Kind::polygon;
        const LineParts timed = timed_line(f) ? split_line_at_antimeridian(f.points, f.times_utc_s) : LineParts{};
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
            const auto parts = timed_line(f) ? timed.parts : split_at_antimeridian(f.points, polygon);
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
        if (timed_line(f)) {
            // "times" as Leaflet.TimeDimension and folium's TimestampedGeoJson read it: one per
            // position, in the shape of the coordinates (an array per part of a MultiLineString).
            if (timed.values.size() == 1) {
                props["times"] = time_strings(timed.values[0]);
            } else {
                props["times"] = nlohmann::ordered_json::array();
                for (const auto& part : timed.values) props["times"].push_back(time_strings(part));
            }
        }
        fc["features"].push_back({{"type", "Feature"}, {"properties", props}, {"geometry", g}});
    }
    return fc.dump(1) + "\n";
}

std::string to_kml(const std::vector<GeoFeature>& features, const std::string& document_name) {
    std::string s =
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\" "
        "xmlns:gx=\"http://www.google.com/kml/ext/2.2\">\n<Document>\n";
    s += "<name>" + markup_escape(document_name) + "</name>\n";
    s += "<Style id=\"track\"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle></Style>\n";
    s += "<Style id=\"ellipse\"><LineStyle><color>ff00ffff</color><width>2</width></LineStyle>"
         "<PolyStyle><color>4000ffff</color></PolyStyle></Style>\n";
    for (const auto& f : features) {
        s += "<Placemark>\n<name>" + markup_escape(f.name) + "</name>\n";
        const auto description = f.properties.find("description");
        const bool has_description = description != f.properties.end() && description->is_string();
        if (has_description) s += "<description>" + markup_escape(description->get<std::string>()) + "</description>\n";
        s += f.kind == GeoFeature::Kind::polygon ? "<styleUrl>#ellipse</styleUrl>\n" : "<styleUrl>#track</styleUrl>\n";
        if (f.properties.size() > (has_description ? 1u : 0u)) {
            s += "<ExtendedData>\n";
            for (const auto& [k, v] : f.properties.items())
                if (!(has_description && k == "description"))
                    s += "<Data name=\"" + markup_escape(k) + "\"><value>" +
                         markup_escape(v.is_string() ? v.get<std::string>() : v.dump()) + "</value></Data>\n";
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
                s += polygon
                         ? "<Polygon><altitudeMode>absolute</altitudeMode><outerBoundaryIs><LinearRing><coordinates>" +
                               kml_coordinates(part, true) + "</coordinates></LinearRing></outerBoundaryIs></Polygon>\n"
                         : "<LineString><altitudeMode>absolute</altitudeMode><coordinates>" +
                               kml_coordinates(part, false) + "</coordinates></LineString>\n";
            if (parts.size() > 1) s += "</MultiGeometry>\n";
        }
        s += "</Placemark>\n";
        if (timed_line(f)) {
            const LineParts timed = split_line_at_antimeridian(f.points, f.times_utc_s);
            s += "<Placemark>\n<name>" + markup_escape(f.name + " (time track)") +
                 "</name>\n<styleUrl>#track</styleUrl>\n";
            if (timed.parts.size() > 1) s += "<gx:MultiTrack><altitudeMode>absolute</altitudeMode>\n";
            for (std::size_t i = 0; i < timed.parts.size(); ++i) s += kml_gx_track(timed.parts[i], timed.values[i]);
            if (timed.parts.size() > 1) s += "</gx:MultiTrack>\n";
            s += "</Placemark>\n";
        }
    }
    return s + "</Document>\n</kml>\n";
}

}  // namespace bdisp::report
