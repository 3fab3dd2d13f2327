#pragma once
// One hindcast case of `bdisp verify` (docs/verification.md): the same balloon with the same gas
// flown through a forecast run's site profiles (interpolated in time between its steps) and
// through the analyses valid during the flight (interpolated in time between them); the position
// error D(h) = truth - forecast at each altitude, and the covariance S(h) the dispersion model
// predicts for it from the forecast flight (LinCov along it by default, the error models given,
// no gas-mass term: both flights carry the same gas).

#include "core/datetime.hpp"
#include "core/site_profile.hpp"
#include "model/balloon.hpp"
#include "model/error_propagation.hpp"
#include "model/verification.hpp"

#include <string>
#include <vector>

namespace bdisp::model {

struct HindcastAltitude {
    double altitude_m = 0.0;
    double east_m = 0.0, north_m = 0.0;  ///< truth - forecast position, m (WGS84 radii at the forecast point)
    double time_forecast_s = 0.0, time_truth_s = 0.0;  ///< since launch, when each balloon passed the altitude
    Covariance2 covariance;  ///< the full east-north covariance of the method asked (the project's ellipse)
    /// The paper's: Eq. (10) with its analytic sensitivities (Eqs. 12-18), east and north variances, no covariance.
    Covariance2 paper;
    Covariance2 wind_only;  ///< the earlier method's: the method's wind terms only, no covariance
};

/// How the predicted covariance is computed.
enum class HindcastMethod {
    lincov,         ///< LinCov along the forecast flight (the default: docs/dispersion.md)
    eq10_numeric,   ///< Eq. (10) with central differences of the simulator (depends on the perturbed layer's depth)
    eq10_analytic,  ///< Eq. (10) with the paper's Eqs. (12-18), which overstate dVz/dT (sigma ratios 0.54-0.82 east)
};

/// An asked altitude a case could not be verified at, and why (one of the reasons below).
struct LeftOutAltitude {
    double altitude_m = 0.0;
    std::string reason;
};
inline constexpr const char* not_reached_by_both = "not reached by both ascents";
inline constexpr const char* above_rising_part = "above the end of the forecast ascent's rising part";
inline constexpr const char* above_lincov = "above the end of LinCov's ascent";

struct HindcastResult {
    std::vector<HindcastAltitude> rows;              ///< the altitudes both balloons reached on their ascent
    double top_forecast_m = 0.0, top_truth_m = 0.0;  ///< highest altitude of each ascent
    std::vector<LeftOutAltitude> left_out;           ///< every asked altitude not in rows, with its reason
    std::string note;                                ///< left_out in words (with the tops), or empty
};

/// Flies one case (both ascents sampled every 60 s, positions linear in altitude between samples; LinCov every
/// 10 s along the forecast flight). `forecast`: the
/// steps of one run (any order, at least one); `truth`: analyses (any order, at least one); both extended down to the
/// launch altitude when they start above it. Altitudes the forecast or the truth balloon does not reach on its ascent
/// are left out (and said in `note`). models.sigma_gas_mass_kg is ignored (set to 0). Throws DataError when a balloon
/// cannot fly (profiles not covering the launch, the gas overfilling the envelope).
HindcastResult fly_hindcast(const Balloon& balloon, std::vector<SiteProfile> forecast, std::vector<SiteProfile> truth,
                            UtcSeconds launch_time, PropagationModels models, const std::vector<double>& altitudes_m,
                            HindcastMethod method = HindcastMethod::lincov);

}  // namespace bdisp::model
