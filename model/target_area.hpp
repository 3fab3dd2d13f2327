#pragma once
// A target area from GeoJSON (Polygon, MultiPolygon, a Feature or FeatureCollection of them),
// and the probability that a Gaussian position lies inside it.

#include "model/dispersion.hpp"
#include "model/gaussian_polygon.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::model {

/// (longitude, latitude), degrees, as GeoJSON orders them.
struct LonLat {
    double lon_deg = 0.0, lat_deg = 0.0;
};

/// One GeoJSON polygon: rings[0] the outer boundary, the rest holes.
struct GeoPolygon {
    std::vector<std::vector<LonLat>> rings;
};

struct TargetArea {
    std::vector<GeoPolygon> polygons;
    std::string source;  ///< the file it came from, for messages
};

/// Reads a GeoJSON file holding Polygon or MultiPolygon geometries (bare, in a Feature, or in a
/// FeatureCollection; several are a union). Throws DataError naming the file and what is wrong.
TargetArea read_target_area(const std::filesystem::path& path);

/// The same from GeoJSON text; `source` names it in messages.
TargetArea parse_target_area(const std::string& text, const std::string& source);

/// The area in the local tangent plane at (lat0, lon0), altitude_m above the ellipsoid:
/// east = Δλ·(N + h) cos φ0, north = Δφ·(M + h) (WGS84 radii at φ0), Δλ wrapped to (−180°, 180°].
/// The map is affine in (λ, φ), so GeoJSON's straight edges stay straight and "inside" is the
/// same in both; its scale error grows as the area's distance from (lat0, lon0) (docs/planning.md).
std::vector<PlanarPolygon> to_tangent_plane(const TargetArea& area, double lat0_deg, double lon0_deg,
                                            double altitude_m);

/// True when (lat, lon) lies inside the area.
bool contains(const TargetArea& area, double lat_deg, double lon_deg);

/// P(position inside the area) for a Gaussian position centred at (lat0, lon0) with the
/// east-north covariance given (m²), evaluated in the tangent plane at the centre.
ProbabilityEstimate probability_inside(const TargetArea& area, double lat0_deg, double lon0_deg, double altitude_m,
                                       double var_east_m2, double var_north_m2, double cov_east_north_m2);

/// P(position inside the area) for the gas-mass mixture `mixture` (model::add_gas_mass_mixture), whose
/// components are offsets from the nominal position (lat0, lon0): sum_i w_i P_i / sum_i w_i, each P_i the
/// polygon integral of node i's Gaussian in the tangent plane at the nominal point (docs/planning.md,
/// "P(target) of the gas-mass mixture"). error_bound: the weighted sum of the nodes' quadrature bounds
/// plus the weight of the nodes left out. DataError when the mixture has no component.
ProbabilityEstimate mixture_probability_inside(const TargetArea& area, const MixtureEllipse& mixture, double lat0_deg,
                                               double lon0_deg, double altitude_m);

}  // namespace bdisp::model
