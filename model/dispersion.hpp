#pragma once
// The library API of `bdisp disperse`: from a predicted ascent and error models, the position
// error at every altitude (Eq. 10 with the east-north covariance) and the dispersion ellipses at
// the altitudes asked for. A predictor of one's own can call this without the CLI.

#include "model/ellipse.hpp"
#include "model/error_propagation.hpp"
#include "model/trajectory_csv.hpp"

#include <array>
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

struct EllipseAtAltitude {
    DispersionRow row;   ///< interpolated in altitude between the ascent's samples
    Ellipse ellipse;     ///< the kind asked for
    Ellipse covariance;  ///< always both, for comparison
    Ellipse paper;
    Ellipse wind_only;  ///< the earlier method's: wind terms only, axis-aligned
};

struct DispersionResult {
    std::vector<DispersionRow> rows;
    std::vector<EllipseAtAltitude> ellipses;
    double k = 0.0;
    double probability = 0.0;         ///< the probability the ellipse holds for a 2-D Gaussian: 1 - exp(-k²/2)
    std::string ellipse_kind;         ///< "covariance" or "paper"
    std::string method = "Eq. (10)";  ///< how the rows were computed, for titles: "LinCov" or "Eq. (10)"
    std::size_t n_rows_used = 0;
    std::string note;  ///< e.g. where the ascent was cut at float
};

/// The ellipses at options.altitudes_m (interpolated linearly in altitude between rows; empty:
/// the top row) for rows of increasing altitude (Eq. 10's or LinCov's), with sigma in degrees
/// filled in. Throws DataError for an altitude outside the rows, fewer than two rows or a
/// multiplier that is not positive.
DispersionResult dispersion_from_rows(std::vector<DispersionRow> rows, const DispersionOptions& options,
                                      std::string note);

/// Needs sensitivities in the table (dvz_*). Uses the ascending part (up to float) and says so in
/// `note`. Throws DataError when an altitude asked for lies outside the ascent or the
/// probability is outside (0, 1).
DispersionResult compute_dispersion(const TrajectoryTable& trajectory, const PropagationModels& models,
                                    const DispersionOptions& options);

}  // namespace bdisp::model
