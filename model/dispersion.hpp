#pragma once
// The library API of `bdisp disperse`: from a predicted ascent and error models, the position
// error at every altitude (Eq. 10 with the east-north covariance) and the dispersion ellipses at
// the altitudes asked for. A predictor of one's own can call this without the CLI.

#include "model/ellipse.hpp"
#include "model/error_propagation.hpp"
#include "model/trajectory_csv.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::model {

enum class EllipseKind {
    covariance,  ///< from the full 2x2 covariance (rotated)
    paper,       ///< the paper's: axes east and north, independent (the covariance ignored)
};

struct DispersionOptions {
    double probability = 0.997;              ///< in (0, 1): k^2 = -2 ln(1 - P)
    std::optional<double> sigma_multiplier;  ///< when set, k = this (e.g. 3) instead of from P
    EllipseKind ellipse = EllipseKind::covariance;
    Quadrature quadrature = Quadrature::recursive;
    std::vector<double> altitudes_m;  ///< where ellipses are wanted; empty: the top of the ascent
};

/// The position error at one altitude of the ascent.
struct DispersionRow {
    double altitude_m = 0, time_s = 0, lat_deg = 0, lon_deg = 0;
    PositionErrorTerms terms;
    double sigma_east_m() const;
    double sigma_north_m() const;
    double correlation() const;
    double sigma_lon_deg = 0, sigma_lat_deg = 0;  ///< σ_E, σ_N in degrees at the point (WGS84 radii)
    /// 5% and 95% of σ_E, then of σ_N (m) under the uncertainty of the fitted R0 and Z, when computed
    /// (model::lincov_sigma_band).
    std::optional<std::array<double, 4>> sigma_band_m;
};

/// The position at one altitude as the gas-mass mixture (model/gas_mass_mixture.hpp): the gas-mass error
/// taken exactly (re-flown balloons, interpolated between them in the gas mass), the atmospheric errors by
/// LinCov given it.
struct MixtureEllipse {
    int n_nodes = 0;                           ///< the re-flown balloons (model::gas_mass_flight_nodes)
    int n_covariance_nodes = 0;                ///< of them, those with LinCov (the others' covariance interpolated)
    double mean_east_m = 0, mean_north_m = 0;  ///< the mixture mean's offset from the nominal position
    double var_east_m2 = 0, var_north_m2 = 0, cov_east_north_m2 = 0;  ///< about the mixture mean
    double centre_lat_deg = 0, centre_lon_deg = 0;                    ///< the mixture mean
    Ellipse ellipse;               ///< centred at the mean, the covariance's shape, k so that the mixture holds P
    double probability = 0;        ///< what the ellipse holds of the mixture (P, to probability_error)
    double probability_error = 0;  ///< bound on |computed - exact| of `probability` (quadrature, root, nodes left out)
    double lincov_ellipse_probability = 0;  ///< what LinCov's single-Gaussian ellipse at P holds of the mixture
    /// > 0 when some nodes reach their design volume below the altitude: the longest altitude span (m) over
    /// which a node's atmospheric covariance is held at its last linearised value (the venting phase is not
    /// linearised); their positions are their own ascents'.
    double covariance_held_m = 0;
    /// The mixture's Gaussians on the fine grid in xi: weight (the components sum to 1 - weight_left_out),
    /// mean offset from the nominal position (m) and covariance (m^2), interpolated between the nodes.
    struct Component {
        double weight = 0, mean_east_m = 0, mean_north_m = 0, var_east_m2 = 0, var_north_m2 = 0, cov_east_north_m2 = 0;
    };
    std::vector<Component> components;
    double weight_left_out = 0;  ///< the normal weight beyond the flown range, |xi| > gas_mass_xi_max
    double sigma_east_m() const { return std::sqrt(var_east_m2); }
    double sigma_north_m() const { return std::sqrt(var_north_m2); }
    double correlation() const { return cov_east_north_m2 / std::sqrt(var_east_m2 * var_north_m2); }
};

struct EllipseAtAltitude {
    DispersionRow row;   ///< interpolated in altitude between the ascent's samples
    Ellipse ellipse;     ///< the kind asked for
    Ellipse covariance;  ///< always both, for comparison
    Ellipse paper;
    Ellipse wind_only;                      ///< the earlier method's: wind terms only, axis-aligned
    std::optional<MixtureEllipse> mixture;  ///< LinCov with the gas-mass mixture (model::add_gas_mass_mixture)
};

struct DispersionResult {
    std::vector<DispersionRow> rows;
    std::vector<EllipseAtAltitude> ellipses;
    double k = 0.0;
    double probability = 0.0;         ///< the probability the ellipse holds for a 2-D Gaussian: 1 - exp(-k²/2)
    std::string ellipse_kind;         ///< "covariance" or "paper"
    std::string method = "Eq. (10)";  ///< how the rows were computed, for titles: "LinCov" or "Eq. (10)"
    std::size_t n_rows_used = 0;
    std::string note;          ///< e.g. where the ascent was cut at float
    std::string mixture_note;  ///< how the gas-mass mixture was computed, and where it is missing
};

/// The ellipses at options.altitudes_m (interpolated linearly in altitude between rows; empty:
/// the top row) for rows of increasing altitude (Eq. 10's or LinCov's), with sigma in degrees
/// filled in. Throws DataError for an altitude outside the rows, fewer than two rows or a
/// multiplier that is not positive.
DispersionResult dispersion_from_rows(std::vector<DispersionRow> rows, const DispersionOptions& options,
                                      std::string note);

/// The rows compute_dispersion uses: the ascending part (ascending_rows) without its trailing rows
/// that have no sensitivities (NaN: the deceleration into float). `cut_at_nan` tells whether such
/// rows were cut.
RowRange dispersion_rows(const TrajectoryTable& trajectory, bool* cut_at_nan = nullptr);

/// Needs sensitivities in the table (dvz_*). Uses the ascending part (up to float) and says so in
/// `note`. Throws DataError when an altitude asked for lies outside the ascent or the
/// probability is outside (0, 1).
DispersionResult compute_dispersion(const TrajectoryTable& trajectory, const PropagationModels& models,
                                    const DispersionOptions& options);

}  // namespace bdisp::model
