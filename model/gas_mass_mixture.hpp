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

/// Fills ellipses[k].mixture of `r`, the LinCov dispersion of `simulator`'s nominal ascent for
/// `models` (compute_lincov_dispersion or dispersion_from_rows of LinCovPlan::propagate), and
/// r.mixture_note: each node re-flies the balloon with gas mass M0 + sigma_M xi_i (LinCovPlan with
/// `lincov`) and propagates the atmospheric errors alone; at each ellipse's altitude the node's offset
/// from the nominal position and its covariance, linear in altitude between the node's rows as the
/// nominal's. The mixture ellipse is centred at the mixture mean (docs/dispersion.md says why), its
/// shape the mixture covariance, its k solved for r.probability. An altitude that a node's linearised
/// ascent does not reach, or a node that cannot fly, leaves that altitude without a mixture, and the
/// note says why. sigma_M = 0: the mixture is the LinCov Gaussian itself (one node).
void add_gas_mass_mixture(DispersionResult& r, const AscentSimulator& simulator, const AtmosphereField& forecast,
                          double launch_time_s, const PropagationModels& models, const LinCovOptions& lincov,
                          const GasMassMixtureOptions& options);

}  // namespace bdisp::model
