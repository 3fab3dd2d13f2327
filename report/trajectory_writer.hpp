#pragma once
// Writes a simulated trajectory as CSV (the column contract of `bdisp predict`), GeoJSON or KML.
// GeoJSON and KML go through the one geographic writer (report/geo_output.hpp).

#include "model/ascent_simulator.hpp"
#include "model/sensitivity.hpp"

#include <ostream>
#include <string>
#include <vector>

namespace bdisp::report {

/// The CSV header of `bdisp predict`.
inline constexpr const char* trajectory_csv_header =
    "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,t_gas_k,t_film_k,"
    "volume_m3,gas_mass_kg,dvz_dp,dvz_dt,dvz_dm";

/// One row per point; `sensitivities` is empty (columns left empty) or as long as `points`.
/// NaN is written as an empty field.
void write_trajectory_csv(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                          const std::vector<model::Sensitivity>& sensitivities);

/// A GeoJSON FeatureCollection: the track as a LineString [lon, lat, altitude_m] and the last
/// point as a Point, with `name` and `description` as properties.
void write_trajectory_geojson(std::ostream& out, const std::vector<model::TrajectoryPoint>& points,
                              const std::string& name, const std::string& description);

/// A KML document with the track as a LineString at absolute altitude (Google Earth) and the last
/// point as a Placemark.
void write_trajectory_kml(std::ostream& out, const std::vector<model::TrajectoryPoint>& points, const std::string& name,
                          const std::string& description);

}  // namespace bdisp::report
