#include "report/geo_output.hpp"

#include <fmt/core.h>

namespace bdisp::report {

namespace {

nlohmann::ordered_json position(const GeoPoint& p) {
    return nlohmann::ordered_json::array({p.lon_deg, p.lat_deg, p.altitude_m});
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

std::string to_geojson(const std::vector<GeoFeature>& features) {
    nlohmann::ordered_json fc;
    fc["type"] = "FeatureCollection";
    fc["features"] = nlohmann::ordered_json::array();
    for (const auto& f : features) {
        nlohmann::ordered_json g;
        nlohmann::ordered_json coords = nlohmann::ordered_json::array();
        for (const auto& p : f.points) coords.push_back(position(p));
        switch (f.kind) {
            case GeoFeature::Kind::point:
                g = {{"type", "Point"}, {"coordinates", f.points.empty() ? nlohmann::ordered_json::array() : position(f.points[0])}};
                break;
            case GeoFeature::Kind::line: g = {{"type", "LineString"}, {"coordinates", coords}}; break;
            case GeoFeature::Kind::polygon:
                if (!f.points.empty()) coords.push_back(position(f.points[0]));  // RFC 7946: closed rings
                g = {{"type", "Polygon"}, {"coordinates", nlohmann::ordered_json::array({coords})}};
                break;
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
        const auto description = f.properties.find("description");
        const bool has_description = description != f.properties.end() && description->is_string();
        if (has_description) s += "<description>" + xml_escape(description->get<std::string>()) + "</description>\n";
        s += f.kind == GeoFeature::Kind::polygon ? "<styleUrl>#ellipse</styleUrl>\n" : "<styleUrl>#track</styleUrl>\n";
        if (f.properties.size() > (has_description ? 1u : 0u)) {
            s += "<ExtendedData>\n";
            for (const auto& [k, v] : f.properties.items())
                if (!(has_description && k == "description"))
                    s += "<Data name=\"" + xml_escape(k) + "\"><value>" +
                         xml_escape(v.is_string() ? v.get<std::string>() : v.dump()) + "</value></Data>\n";
            s += "</ExtendedData>\n";
        }
        switch (f.kind) {
            case GeoFeature::Kind::point:
                s += "<Point><altitudeMode>absolute</altitudeMode><coordinates>" + kml_coordinates(f.points, false) +
                     "</coordinates></Point>\n";
                break;
            case GeoFeature::Kind::line:
                s += "<LineString><altitudeMode>absolute</altitudeMode><coordinates>" + kml_coordinates(f.points, false) +
                     "</coordinates></LineString>\n";
                break;
            case GeoFeature::Kind::polygon:
                s += "<Polygon><altitudeMode>absolute</altitudeMode><outerBoundaryIs><LinearRing><coordinates>" +
                     kml_coordinates(f.points, true) + "</coordinates></LinearRing></outerBoundaryIs></Polygon>\n";
                break;
        }
        s += "</Placemark>\n";
    }
    return s + "</Document>\n</kml>\n";
}

}  // namespace bdisp::report
