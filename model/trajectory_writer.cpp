#include "model/trajectory_writer.hpp"

#include "core/antimeridian.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace bdisp::model {
namespace {

std::string num(double x, int digits = 10) {
    if (!std::isfinite(x)) return {};
    return fmt::format("{:.{}g}", x, digits);
}

std::string xml_escape(const std::string& s) {
    std::string o;
    for (char c : s) {
        switch (c) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            default: o += c;
        }
    }
    return o;
}

}  // namespace

void write_trajectory_csv(std::ostream& out, const std::vector<TrajectoryPoint>& points,
                          const std::vector<Sensitivity>& sens) {
    out << trajectory_csv_header << '\n';
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        const Sensitivity s = sens.empty() ? Sensitivity{NAN, NAN, NAN} : sens[i];
        out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", num(p.time_s), num(p.altitude_m),
                           num(p.lat_deg, 12), num(p.lon_deg, 12), num(p.v_east_m_s), num(p.v_north_m_s),
                           num(p.v_up_m_s), num(p.t_air_k), num(p.p_air_pa), num(p.t_gas_k), num(p.t_film_k),
                           num(p.volume_m3), num(p.gas_mass_kg), num(s.dvz_dp), num(s.dvz_dt), num(s.dvz_dm));
    }
}

namespace {

std::vector<GeoPoint> track(const std::vector<TrajectoryPoint>& points) {
    std::vector<GeoPoint> t;
    t.reserve(points.size());
    for (const auto& p : points) t.push_back({p.lat_deg, p.lon_deg, p.altitude_m});
    return t;
}

}  // namespace

void write_trajectory_geojson(std::ostream& out, const std::vector<TrajectoryPoint>& points, const std::string& name,
                              const std::string& description) {
    // Longitudes in [-180, 180]; a track across the antimeridian is a MultiLineString (RFC 7946 3.1.9).
    const auto parts = split_at_antimeridian(track(points), false);
    auto line = [](const std::vector<GeoPoint>& part) {
        nlohmann::json c = nlohmann::json::array();
        for (const auto& p : part) c.push_back({p.lon_deg, p.lat_deg, p.altitude_m});
        return c;
    };
    nlohmann::json geometry;
    if (parts.size() <= 1) {
        geometry = {{"type", "LineString"}, {"coordinates", parts.empty() ? nlohmann::json::array() : line(parts[0])}};
    } else {
        nlohmann::json multi = nlohmann::json::array();
        for (const auto& part : parts) multi.push_back(line(part));
        geometry = {{"type", "MultiLineString"}, {"coordinates", multi}};
    }
    nlohmann::json features = nlohmann::json::array();
    features.push_back({{"type", "Feature"}, {"geometry", geometry}, {"properties", {{"name", name}, {"description", description}}}});
    if (!points.empty()) {
        const auto& l = points.back();
        features.push_back(
            {{"type", "Feature"},
             {"geometry", {{"type", "Point"}, {"coordinates", {wrap_longitude_deg(l.lon_deg), l.lat_deg, l.altitude_m}}}},
             {"properties", {{"name", name + " (last point)"}, {"time_s", l.time_s}}}});
    }
    out << nlohmann::json{{"type", "FeatureCollection"}, {"features", features}}.dump(1) << '\n';
}

void write_trajectory_kml(std::ostream& out, const std::vector<TrajectoryPoint>& points, const std::string& name,
                          const std::string& description) {
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
           "<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n"
        << "<name>" << xml_escape(name) << "</name>\n"
        << "<Placemark>\n<name>" << xml_escape(name) << "</name>\n<description>" << xml_escape(description)
        << "</description>\n";
    // As the GeoJSON: cut at the antimeridian, one LineString per part in a MultiGeometry.
    const auto parts = split_at_antimeridian(track(points), false);
    if (parts.size() > 1) out << "<MultiGeometry>\n";
    for (const auto& part : parts) {
        out << "<LineString>\n<extrude>0</extrude>\n<tessellate>0</tessellate>\n"
               "<altitudeMode>absolute</altitudeMode>\n<coordinates>\n";
        for (const auto& p : part) out << fmt::format("{:.7f},{:.7f},{:.1f}\n", p.lon_deg, p.lat_deg, p.altitude_m);
        out << "</coordinates>\n</LineString>\n";
    }
    if (parts.size() > 1) out << "</MultiGeometry>\n";
    out << "</Placemark>\n</Document>\n</kml>\n";
}

}  // namespace bdisp::model
