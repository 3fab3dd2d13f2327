#pragma once
// The gas-mass mixture: the position at a fixed altitude with the gas-mass error taken exactly and
// the atmospheric errors linearly (docs/dispersion.md, "The gas-mass mixture"). Conditionally on
// xi = dM / sigma_M the ascent is re-flown with M0 + sigma_M xi and LinCov of the atmospheric errors
// on that ascent gives the position offset N(g(xi), C(xi)); over xi ~ N(0, 1) (Gauss-Hermite) the
// position is a Gaussian mixture. Its mean and covariance, and the ellipse of its covariance scaled
// so that the mixture (not a Gaussian) holds P.

#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/dispersion.hpp"
#include "model/gaussian_polygon.hpp"  // ProbabilityEstimate: a probability and a bound on its numerical error
#include "model/lincov.hpp"

#include <Eigen/Dense>

#include <string>
#include <vector>

namespace bdisp::model {

/// E f(xi) for xi ~ N(0, 1) as sum_i w_i f(xi_i): the n-point Gauss-Hermite rule of the weight
/// exp(-xi^2/2)/sqrt(2 pi) (Golub-Welsch: the nodes are the eigenvalues of the Jacobi matrix of the
/// probabilists' Hermite polynomials, off-diagonal sqrt(k); the weights the squared first components
/// of its unit eigenvectors). Exact for polynomials of degree <= 2n - 1; the weights sum to 1.
/// Nodes increasing, symmetric about 0. 1 <= n <= 200 (else DataError).
struct GaussHermiteRule {
    std::vector<double> nodes, weights;
};
GaussHermiteRule gauss_hermite_rule(int n);

/// One component of a Gaussian mixture in the plane (east, north), m and m^2.
struct PlaneGaussian {
    double weight = 0.0;
    Eigen::Vector2d mean_m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();
};

/// The mixture's mean and covariance about its mean: mu = sum w_i m_i, Sigma = sum w_i (C_i + m_i m_i^T) -
/// mu mu^T (the weights normalised to sum 1).
struct PlaneMoments {
    Eigen::Vector2d mean_m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();
};
PlaneMoments mixture_moments(const std::vector<PlaneGaussian>& mixture);

/// P((x - c)^T S^-1 (x - c) <= k^2) for x from `mixture` (sum of the weighted Gaussian probabilities).
/// Each Gaussian's is one integral: whitened by S and rotated to its principal axes the disc of radius k
/// is cut along the wider axis, y1 = k sin t, the narrower one integrated exactly (normal CDF), t by
/// adaptive Gauss-Kronrod (15 points) to 1e-13 absolute. S symmetric positive definite (else DataError).
ProbabilityEstimate mixture_ellipse_probability(const std::vector<PlaneGaussian>& mixture,
                                                const Eigen::Vector2d& centre_m, const Eigen::Matrix2d& shape_m2,
                                                double k);

/// The scale k such that the ellipse (x - c)^T S^-1 (x - c) <= k^2 holds `probability` of the mixture
/// (P(k) increases strictly from 0 to 1: one root, by TOMS 748 to 1e-12 relative in k). `error` bounds
/// |P(k) - probability|: the quadrature's error plus the root's residual.
struct MixtureScale {
    double k = 0.0;
    ProbabilityEstimate held;  ///< the probability at k and its numerical error
};
MixtureScale mixture_scale_for_probability(const std::vector<PlaneGaussian>& mixture, const Eigen::Vector2d& centre_m,
                                           const Eigen::Matrix2d& shape_m2, double probability);

/// The gas-mass error's range the mixture flies, in units of sigma_M: [-xi_max, xi_max]. The weight
/// beyond it, 2 Phi(-5) = 5.7e-7, is left out: every probability of the mixture moves by at most that
/// much, and its error bound includes it.
inline constexpr double gas_mass_xi_max = 5.0;
/// How far above the highest ellipse altitude a node is flown, m (its LinCov rows up to there are those
/// of its whole ascent).
inline constexpr double gas_mass_node_stop_margin_m = 1000.0;
/// The most pieces of the fine grid in xi.
inline constexpr int gas_mass_max_fine = 2000;
/// Intervals between two flown nodes whose normal weight is below this do not set the fine grid's spacing
/// (what they hold moves any probability by less than their weight).
inline constexpr double gas_mass_coarse_weight = 1e-5;

/// The n flown nodes of the mixture: xi_max sinh(2 u) / sinh(2) for u uniform on [-1, 1] (n >= 2;
/// nested: those of n are among those of 2n - 1; odd n holds xi = 0 exactly; denser at the centre where
/// the weight is), or {0} for n = 1. 1 <= n <= 200 (else DataError).
std::vector<double> gas_mass_flight_nodes(int n);

/// The LinCov nodes of `flown` (GasMassMixtureOptions::covariance_nodes asked): `flown` for 0 or >= flown, else
/// the largest c <= covariance_nodes, c >= 3, with (flown - 1) a multiple of c - 1 (every ((flown-1)/(c-1))-th
/// node, +-xi_max among them) and c odd for odd `flown` (xi = 0 among them); `flown` when there is none.
/// DataError for a negative count.
int gas_mass_covariance_count(int flown, int covariance_nodes);

/// The monotone piecewise-cubic Hermite interpolant (Fritsch-Carlson, PCHIP) of (x_i, y_i), x
/// increasing: the slopes at interior nodes the weighted harmonic mean of the neighbouring secants (0
/// where they differ in sign), at the ends the three-point formula limited as Fritsch and Carlson do.
/// Local (a kink in y moves only its neighbouring pieces) and without overshoot: between two nodes the
/// interpolant stays between their values where the data are monotone. Extrapolates the end pieces.
class PchipInterpolant {
public:
    PchipInterpolant(std::vector<double> x, std::vector<double> y);
    double operator()(double x) const;

private:
    std::vector<double> m_x, m_y, m_d;
};

/// The gas-mass mixture's components on the fine grid in xi (docs/dispersion.md, "The gas-mass mixture"):
/// from the flown nodes xi_flown (increasing, >= 2) with `flown[i]` their offset g(xi_i) from the nominal
/// (mean_m, m) and, where has_covariance[i], their atmospheric covariance C(xi_i) (cov_m2, m^2; ignored
/// elsewhere, those nodes take the interpolant's; weight ignored), g and C interpolated in xi
/// (PchipInterpolant: g through every node, C through the covariance nodes) and evaluated on a uniform grid
/// of [xi_lo, xi_hi] (the grid's ends are xi_lo and xi_hi), its spacing at most 0.25 and at most 2/3 of the
/// narrower neighbouring node's smallest sigma over |dg/dxi| between flown nodes whose interval holds a normal
/// weight >= gas_mass_coarse_weight within the range (40 to gas_mass_max_fine pieces). Weights phi(xi) h
/// (trapezoid), normalised to sum to Phi(xi_hi) - Phi(xi_lo), the normal weight of the range. Empty, and
/// `why_not` says why, when the interpolated covariance is not positive definite somewhere on the grid.
/// DataError for fewer than 2 nodes, mismatched sizes, no covariance node or xi_lo >= xi_hi.
std::vector<PlaneGaussian> gas_mass_fine_mixture(const std::vector<double>& xi_flown,
                                                 const std::vector<PlaneGaussian>& flown,
                                                 const std::vector<bool>& has_covariance, double xi_lo, double xi_hi,
                                                 std::string& why_not);

/// The MixtureEllipse of `mixture` (components whose weights sum to 1 - weight_left_out, offsets in m from the
/// nominal point (lat0, lon0) at altitude_m, east and north in its tangent plane): the mixture's moments, its
/// ellipse centred at the mean with the covariance's shape and k solved so that the mixture holds
/// `probability`, and what LinCov's single-Gaussian ellipse (covariance lincov_m2, scale k, centred at the
/// nominal) holds of the mixture. n_nodes, n_covariance_nodes: the flown nodes, recorded.
MixtureEllipse gas_mass_mixture_ellipse(const std::vector<PlaneGaussian>& mixture, int n_nodes, int n_covariance_nodes,
                                        double lat0_deg, double lon0_deg, double altitude_m,
                                        const Eigen::Matrix2d& lincov_m2, double k, double probability,
                                        double weight_left_out);

/// Fills ellipses[k].mixture of `r`, the LinCov dispersion of `simulator`'s nominal ascent for
/// `models` (compute_lincov_dispersion or dispersion_from_rows of LinCovPlan::propagate), and
/// r.mixture_note (docs/dispersion.md, "The gas-mass mixture"). `options.nodes` balloons are re-flown
/// with gas mass M0 + sigma_M xi_j at the gas_mass_flight_nodes (LinCovPlan with `lincov`, each ascent
/// stopped gas_mass_node_stop_margin_m above the highest ellipse altitude), each propagating the
/// atmospheric errors alone; at each ellipse's altitude a node's offset g(xi_j) from the nominal
/// position and its covariance C(xi_j), linear in altitude between the node's rows as the nominal's.
/// g and C are interpolated in xi (PchipInterpolant) and the mixture of N(g(xi), C(xi))
/// over xi ~ N(0, 1) taken on a fine uniform grid of [-xi_max, xi_max] (trapezoid weights): its
/// components. The node xi = 0 (odd counts) propagates `nominal_plan` when given (the plan of
/// `simulator`'s ascent with `lincov`: the same rows), else flies its own. The mixture ellipse is
/// centred at the mixture mean, its shape the mixture covariance, its k solved for r.probability. An
/// altitude that a node's linearised ascent does not reach, or a node that cannot fly, leaves that
/// altitude without a mixture, and the note says why. sigma_M = 0: the mixture is the LinCov Gaussian
/// itself (one node).
void add_gas_mass_mixture(DispersionResult& r, const AscentSimulator& simulator, const AtmosphereField& forecast,
                          double launch_time_s, const PropagationModels& models, const LinCovOptions& lincov,
                          const GasMassMixtureOptions& options, const LinCovPlan* nominal_plan = nullptr);

}  // namespace bdisp::model
