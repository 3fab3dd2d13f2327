#pragma once
// The files `bdisp disperse` and `bdisp montecarlo` write: sigma.csv, summary.json,
// dispersion.geojson, dispersion.kml, sigma.png, dispersion.png.

#include "model/dispersion.hpp"
#include "report/geo_output.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::report {

/// sigma.csv: altitude_m, time_s, lat_deg, lon_deg, sigma_east_m, sigma_north_m, cov_east_north_m2,
/// the four contributions per axis (as standard deviations, m), the cross terms (m²), σ in degrees.
std::string sigma_csv(const model::DispersionResult& r);

/// The summary as JSON: the ellipse kind, k, probability, the rows at the asked altitudes with
/// their ellipses (all kinds), and `context` merged in (site, lead, models, inputs).
nlohmann::ordered_json summary_json(const model::DispersionResult& r, const nlohmann::ordered_json& context);

/// The gas-mass mixture at one altitude as JSON (summary.json's and coverage.json's `gas_mass_mixture`):
/// its mean offset from the nominal, sigma, correlation, centre, ellipse, the probability it holds and its
/// numerical error, and what the LinCov ellipse holds of the mixture.
nlohmann::ordered_json mixture_json(const model::MixtureEllipse& m);

/// `shape` as a lat/lon ring of n points at `altitude_m`, centred `east_m`, `north_m` (m) from (lat0, lon0): the
/// offsets in the plane tangent at (lat0, lon0), metres per degree there at the altitude (core/geodesy.hpp), the
/// plane of LinCov's east/north offsets and of a gas-mass mixture's mean offset (MixtureEllipse::centre_lat_deg).
std::vector<GeoPoint> ellipse_ring(const model::Ellipse& shape, double lat0_deg, double lon0_deg, double altitude_m,
                                   double east_m = 0.0, double north_m = 0.0, int n_points = 72);

/// The ellipse as a lat/lon ring at its altitude (n points), centred at the row's nominal position.
std::vector<GeoPoint> ellipse_ring(const model::EllipseAtAltitude& e, const model::Ellipse& shape, int n_points = 72);

/// The gas-mass mixture's ellipse as a polygon named `name`, centred at the mixture mean (`m`'s offsets from the
/// nominal position lat0, lon0 at `altitude_m`): the ellipse whose P the mixture holds, for dispersion.geojson/kml
/// and window.geojson/kml. Properties: mixture_json(m), altitude_m, ellipse_kind "gas-mass mixture", and the
/// ellipse's semi_major_m, semi_minor_m, azimuth_deg.
GeoFeature mixture_ellipse_feature(const model::MixtureEllipse& m, double lat0_deg, double lon0_deg, double altitude_m,
                                   std::string name);

/// The track and the ellipses at the asked altitudes as features (GeoJSON/KML). With
/// `launch_utc_s` (the UTC instant of time_s = 0, seconds since 1970) the track carries the time
/// of each point (GeoFeature::times_utc_s) and each predicted position its time_utc.
std::vector<GeoFeature> dispersion_features(const model::TrajectoryTable& trajectory, const model::DispersionResult& r,
                                            std::optional<double> launch_utc_s = std::nullopt);

/// sigma.png/.svg: σ_E and σ_N against altitude with the wind, p, T and gas-mass contributions.
/// `context` (the launch time, when known, and the lead) heads the image's title.
void draw_sigma_figure(const model::DispersionResult& r, const std::string& context, const std::filesystem::path& out);

/// dispersion.png/.svg: the track in km east and north of launch with the ellipses (covariance,
/// paper, wind-only) at the asked altitudes, like the paper's Figs. 5 and 8. `points`: extra
/// (east_km, north_km) markers per ellipse (Monte Carlo positions), may be empty.
void draw_dispersion_map(const model::TrajectoryTable& trajectory, const model::DispersionResult& r,
                         const std::vector<std::vector<std::pair<double, double>>>& points, const std::string& title,
                         const std::filesystem::path& out);

/// East and north offsets (m) of (lat, lon) from (lat0, lon0), local tangent plane (WGS84 radii).
std::pair<double, double> east_north_m(double lat0_deg, double lon0_deg, double lat_deg, double lon_deg);

}  // namespace bdisp::report

namespace bdisp::model {
struct MonteCarloResult;
}

namespace bdisp::report {

/// montecarlo.png/.svg: per asked altitude, the Monte Carlo positions around the nominal one (km)
/// with the covariance, paper and wind-only ellipses, and the fractions inside (the paper's Figs. 6-7).
/// `context` (the launch time and lead) heads the image's title.
void draw_monte_carlo(const model::MonteCarloResult& mc, const model::DispersionResult& nominal,
                      const std::string& context, const std::filesystem::path& out);

/// points.csv: run, altitude_m, lat_deg, lon_deg, east_m, north_m (from the nominal position), gas_mass_error_kg,
/// reached, stop_altitude_m, event ("altitude", or "float+Nh" for the float times of a Monte Carlo through float:
/// altitude_m the nominal's float altitude, reached 1 at float and 0 still ascending, stop_altitude_m the run's
/// altitude then, offsets from the nominal's drift position).
std::string monte_carlo_points_csv(const model::MonteCarloResult& mc, const std::vector<double>& altitudes_m);

/// The name of a float row: "float+Nh" after N whole hours of float, else "float+Ts".
std::string float_event_name(double after_float_s);

}  // namespace bdisp::report
