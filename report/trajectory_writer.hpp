#pragma once
// Writes a simulated trajectory as CSV (the column contract of `bdisp predict`), GeoJSON or KML.
// GeoJSON and KML go through the one geographic writer (report/geo_output.hpp).

#include "core/datetime.hpp"
#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>
#include <vector>

namespace bdisp::report {

/// The CSV header of `bdisp predict`. time_utc (launch + time_s, RFC 3339) is the last column, so
/// that the columns before it keep the places they had before it was added.
inline constexpr const char* trajectory_csv_header =
    "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,t_gas_k,t_film_k,"
    "volume_m3,gas_mass_kg,dvz_dp,dvz_dt,dvz_dm,time_utc";

/// One row per point; `sensitivities` is empty (columns left empty) or as long as `points`.
/// NaN is written as an empty field. `launch` is the UTC instant of time_s = 0.
void write_trajectory_csv(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                          const std::vector<model::Sensitivity>& sensitivities, UtcSeconds launch);

/// A GeoJSON FeatureCollection: the track as a LineString [lon, lat, altitude_m] with the UTC
/// time of each position in its "times" property, and the last point as a Point (time_s,
/// time_utc), with `name` and `description` as properties.
void write_trajectory_geojson(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                              const std::string& name, const std::string& description);

/// A KML document with the track as a LineString at absolute altitude (Google Earth), the same
/// track as a gx:Track with a <when> per point (Google Earth's time slider plays it back) and the
/// last point as a Placemark.
void write_trajectory_kml(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                          const std::string& name, const std::string& description);

/// What a Tawhiri prediction response says about its request, as bdisp knows it.
struct TawhiriContext {
    double launch_lat_deg = 0.0;
    double launch_lon_deg = 0.0;
    double launch_altitude_m = 0.0;
    bool reached_float = false;
    bool complete = false;
    std::string stop_reason;
    std::string balloon;     ///< the balloon's name
    std::string atmosphere;  ///< what the ascent flew on (AtmosphereSource::description())
};

/// The trajectory in the shape of Tawhiri's (CUSF's predictor, API version 1) prediction response:
/// {"metadata", "prediction": [{"stage", "trajectory": [{"altitude", "datetime", "latitude",
/// "longitude"}]}], "request"}; longitudes in [0, 360) as Tawhiri writes them; stage "ascent" with
/// every point, and "float" (the float point, where the ascent ends) when the run reached float.
/// The mapping is in docs/cli.md, Tawhiri JSON.
nlohmann::ordered_json trajectory_tawhiri(const std::vector<model::TrajectoryPoint>& points, UtcSeconds launch,
                                          const TawhiriContext& context);

}  // namespace bdisp::report
