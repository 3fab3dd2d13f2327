#include "report/trajectory_writer.hpp"

#include "report/geo_output.hpp"

#include <fmt/format.h>

#include <cmath>

namespace bdisp::report {
namespace {

std::string num(double x, int digits = 10) {
    if (!std::isfinite(x)) return {};
    return fmt::format("{:.{}g}", x, digits);
}

// The track and its last point, as the geographic writer takes them.
std::vector<GeoFeature> track_features(const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                                       const std::string& name, const std::string& description) {
    GeoFeature track;
    track.kind = GeoFeature::Kind::line;
    track.name = name;
    track.properties["description"] = description;
    for (const auto& p : points) {
        track.points.push_back({p.lat_deg, p.lon_deg, p.altitude_m});
        track.times_utc_s.push_back(static_cast<double>(launch) + p.time_s);
    }
    std::vector<GeoFeature> features{std::move(track)};
    if (!points.empty()) {
        const auto& l = points.back();
        GeoFeature last;
        last.kind = GeoFeature::Kind::point;
        last.name = name + " (last point)";
        last.points.push_back({l.lat_deg, l.lon_deg, l.altitude_m});
        last.properties["time_s"] = l.time_s;
        last.properties["time_utc"] = format_iso8601_ms(static_cast<double>(launch) + l.time_s);
        features.push_back(std::move(last));
    }
    return features;
}

}  // namespace

void write_trajectory_csv(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                          const std::vector<model::Sensitivity>& sens, UtcSeconds launch) {
    out << trajectory_csv_header << '\n';
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        const model::Sensitivity s = sens.empty() ? model::Sensitivity{NAN, NAN, NAN} : sens[i];
        out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", num(p.time_s), num(p.altitude_m),
                           num(p.lat_deg, 12), num(p.lon_deg, 12), num(p.v_east_m_s), num(p.v_north_m_s),
                           num(p.v_up_m_s), num(p.t_air_k), num(p.p_air_pa), num(p.t_gas_k), num(p.t_film_k),
                           num(p.volume_m3), num(p.gas_mass_kg), num(s.dvz_dp), num(s.dvz_dt), num(s.dvz_dm),
                           format_iso8601_ms(static_cast<double>(launch) + p.time_s));
    }
}

void write_trajectory_geojson(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                              const std::string& name, const std::string& description) {
    out << to_geojson(track_features(points, launch, name, description));
}

void write_trajectory_kml(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                          const std::string& name, const std::string& description) {
    out << to_kml(track_features(points, launch, name, description), name);
}

nlohmann::ordered_json trajectory_tawhiri(const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                                          const TawhiriContext& context) {
    // Tawhiri keeps longitudes in [0, 360) (its request's launch_longitude must be there too).
    auto lon360 = [](double lon_deg) {
        const double w = wrap_longitude_deg(lon_deg);
        return w < 0.0 ? w + 360.0 : w;
    };
    auto point = [&](const model::TrajectoryPoint& p) {
        return nlohmann::ordered_json{{"altitude", p.altitude_m},
                                      {"datetime", format_iso8601_ms(static_cast<double>(launch) + p.time_s)},
                                      {"latitude", p.lat_deg},
                                      {"longitude", lon360(p.lon_deg)}};
    };
    nlohmann::ordered_json ascent = nlohmann::ordered_json::array();
    for (const auto& p : points) ascent.push_back(point(p));
    nlohmann::ordered_json prediction = nlohmann::ordered_json::array();
    prediction.push_back({{"stage", "ascent"}, {"trajectory", ascent}});
    const bool floats = context.reached_float && !points.empty();
    // Tawhiri's stages share their boundary point; predict stops where float begins, so the float
    // stage is that one point (the drift at float is bdisp window --float-hours).
    if (floats)
        prediction.push_back(
            {{"stage", "float"}, {"trajectory", nlohmann::ordered_json::array({point(points.back())})}});

    nlohmann::ordered_json request;
    request["launch_altitude"] = context.launch_altitude_m;
    request["launch_datetime"] = format_iso8601(launch);
    request["launch_latitude"] = context.launch_lat_deg;
    request["launch_longitude"] = lon360(context.launch_lon_deg);
    request["profile"] = floats ? "float_profile" : "bdisp_ascent";
    if (floats) request["float_altitude"] = points.back().altitude_m;
    request["version"] = 1;
    request["balloon"] = context.balloon;
    request["atmosphere"] = context.atmosphere;

    nlohmann::ordered_json j;
    // Tawhiri's start_datetime and complete_datetime are wall-clock times; left out, so that the
    // same inputs give the same file.
    j["metadata"] = {
        {"software", "bdisp predict"}, {"complete", context.complete}, {"stop_reason", context.stop_reason}};
    j["prediction"] = prediction;
    j["request"] = request;
    if (!context.complete) j["warnings"] = {{"incomplete", {{"count", 1}, {"description", context.stop_reason}}}};
    return j;
}

}  // namespace bdisp::report
