#pragma once
// The probability that a 2-D Gaussian position lies inside a polygon (with holes, or several
// polygons): the planner's "probability of reaching the target area". Derivation in
// docs/planning.md ("Probability inside a polygon").

#include <utility>
#include <vector>

namespace bdisp::model {

/// A ring of (east, north) vertices, metres, in a local tangent plane; closing the ring (last ==
/// first) is optional. Either orientation.
using PlanarRing = std::vector<std::pair<double, double>>;

/// One polygon: an outer ring and the holes cut out of it (each hole inside the outer ring).
struct PlanarPolygon {
    PlanarRing outer;
    std::vector<PlanarRing> holes;
};

/// A 2-D Gaussian in the same plane: mean and covariance [[var_e, cov], [cov, var_n]] (m, m²).
struct PlanarGaussian {
    double mean_east_m = 0.0, mean_north_m = 0.0;
    double var_east_m2 = 0.0, var_north_m2 = 0.0, cov_east_north_m2 = 0.0;
};

struct ProbabilityEstimate {
    double probability = 0.0;
    /// A bound on the absolute numerical error of `probability` (quadrature error estimates summed
    /// over the edges); the result is exact up to it and to rounding (~1e-15 per edge).
    double error_bound = 0.0;
};

/// P(x inside the union of `polygons`) for x ~ `g`. The polygons must not overlap one another
/// (a GeoJSON MultiPolygon's members do not); a hole removes its area. A degenerate covariance
/// (a zero variance, or correlation ±1) is handled as the limit of a tiny regularisation of
/// 1e-12 of the larger variance (stated in the error bound).
/// `tolerance` is the absolute error asked of each edge's quadrature.
ProbabilityEstimate gaussian_probability_in_polygons(const std::vector<PlanarPolygon>& polygons,
                                                     const PlanarGaussian& g, double tolerance = 1e-12);

/// The same for one ring (no holes): the building block, exposed for tests.
ProbabilityEstimate standard_normal_probability_in_ring(const PlanarRing& ring, double tolerance = 1e-12);

/// True when (east, north) lies inside the union of `polygons` (even-odd over each polygon's
/// rings; a point exactly on an edge may count either way).
bool inside_polygons(const std::vector<PlanarPolygon>& polygons, double east_m, double north_m);

}  // namespace bdisp::model
