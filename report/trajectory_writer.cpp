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
std::vector<GeoFeature> track_features(const std::vector<model::TrajectoryPoint>& points, const std::string& name,
                                       const std::string& description) {
    GeoFeature track;
    track.kind = GeoFeature::Kind::line;
    track.name = name;
    track.properties["description"] = description;
    for (const auto& p : points) track.points.push_back({p.lat_deg, p.lon_deg, p.altitude_m});
    std::vector<GeoFeature> features{std::move(track)};
    if (!points.empty()) {
        const auto& l = points.back();
        GeoFeature last;
        last.kind = GeoFeature::Kind::point;
        last.name = name + " (last point)";
        last.points.push_back({l.lat_deg, l.lon_deg, l.altitude_m});
        last.properties["time_s"] = l.time_s;
        features.push_back(std::move(last));
    }
    return features;
}

}  // namespace

void write_trajectory_csv(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                          const std::vector<model::Sensitivity>& sens) {
    out << trajectory_csv_header << '\n';
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        const model::Sensitivity s = sens.empty() ? model::Sensitivity{NAN, NAN, NAN} : sens[i];
        out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", num(p.time_s), num(p.altitude_m),
                           num(p.lat_deg, 12), num(p.lon_deg, 12), num(p.v_east_m_s), num(p.v_north_m_s),
                           num(p.v_up_m_s), num(p.t_air_k), num(p.p_air_pa), num(p.t_gas_k), num(p.t_film_k),
                           num(p.volume_m3), num(p.gas_mass_kg), num(s.dvz_dp), num(s.dvz_dt), num(s.dvz_dm));
    }
}

void write_trajectory_geojson(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                              const std::string& name, const std::string& description) {
    out << to_geojson(track_features(points, name, description));
}

void write_trajectory_kml(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, const std::string& name,
                          const std::string& description) {
    out << to_kml(track_features(points, name, description), name);
}

}  // namespace bdisp::report
