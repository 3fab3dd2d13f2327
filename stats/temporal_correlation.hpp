#pragma once
// The temporal statistic of the forecast errors (docs/stats.md, "Correlation in time"): at fixed altitude, the
// correlation of one run's errors between two of its steps, rho(L, L') = corr(e_L(z), e_L'(z)), pooled over the
// altitudes (sum_k cov_k / sqrt(sum_k var_k(L) sum_k var_k(L')), the per-altitude means removed),
// and per lead L the fit rho = exp(-|L' - L| / tau) over the other steps L', with a 95% block
// bootstrap interval of tau (blocks of whole base dates, Poisson weights as ErrorAccumulator).
// The forecast carries its errors at levels whose altitudes move between valid times; what that
// interpolation geometry alone does to the correlation (with the altitude scale Z of the error
// models) is divided out. Formulas: docs/stats.md "Correlation in time".

#include "core/datetime.hpp"
#include "core/site_profile.hpp"
#include "stats/error_profile.hpp"
#include "stats/stats_options.hpp"
#include "stats/variable.hpp"

#include <array>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace bdisp::stats {

/// The fitted temporal model of one lead and variable.
struct TemporalModel {
    double lead_h = 0.0;
    Variable variable = Variable::u;
    double tau_h = 0.0;     ///< e-folding time of the correlation along a run, hours
    double fit_rmse = 0.0;  ///< sqrt(sum w (rho - fit)^2 / sum w), dimensionless
    std::array<double, 2> tau_ci_h{std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN()};  ///< 95%; NaN: none
    long n_runs = 0;  ///< runs with lead L and at least one other step
    int n_bootstrap = 0, n_bootstrap_failed = 0;
    UtcSeconds from = 0, to = 0;  ///< first and last base time of those runs
    std::vector<double> lag_h;    ///< |L' - L|, increasing (one per other step)
    std::vector<double> rho;      ///< empirical pooled correlation at that lag
    std::vector<long> n_pairs;    ///< runs holding both steps (the fit's weight)
    /// The correlation the interpolation geometry alone gives at that lag (1: levels that did not
    /// move, or no altitude scale known); rho is the measured correlation divided by it.
    std::vector<double> geometry;
};

/// The altitude scale Z (m) of each variable's forecast error at one step, from the fitted error
/// models, and Z of each of their bootstrap replicates (replicate r of tau's bootstrap uses
/// replicate r's Z, so that tau's interval carries the uncertainty of Z; empty or NaN: the fitted
/// Z). A NaN or non-positive z_m: that variable's correlations at that step are not corrected.
struct AltitudeScale {
    VariableValues z_m{};
    std::vector<VariableValues> replicates_m;
};
/// The scales by step (h); a step absent: its correlations are not corrected.
using AltitudeScales = std::map<double, AltitudeScale>;

/// Least-squares tau of rho(lag) = exp(-lag/tau) with weights w (lags in hours > 0): a scan of
/// 400 log-spaced tau in [0.05 h, 1e5 h], then golden-section refinement. Returns the tau and the
/// weighted rmse. Throws DataError when no lag has a positive weight and a finite rho.
std::pair<double, double> fit_temporal_tau(const std::vector<double>& lag_h, const std::vector<double>& rho,
                                           const std::vector<double>& weight);

class TemporalAccumulator {
public:
    /// Altitudes zmin_m, zmin_m + spacing, ... <= zmax_m with spacing max(dz_m, 1000 m): the
    /// correlation in time is pooled over them.
    explicit TemporalAccumulator(const StatsOptions& options);

    /// Keeps the error fc - an at the altitudes of a used pair (both profiles usable and covering
    /// the range); returns whether it was kept.
    bool add(const SiteProfile& forecast, const SiteProfile& analysis);

    /// The temporal model of `lead_h` per variable, from the runs that hold that step and others,
    /// corrected for the interpolation geometry with the altitude scales z_m.
    /// Empty when fewer than min_runs runs hold it with another step.
    std::vector<TemporalModel> fit(double lead_h, long min_runs = 10, const AltitudeScales& z_m = {}) const;

    const std::vector<double>& altitudes_m() const noexcept { return m_altitudes_m; }

    /// The kept errors as bytes (core/wire.hpp), for merge_bytes in another process of the same
    /// binary (the ranks of `mpirun bdisp stats`).
    std::string to_bytes() const;
    /// Adds the errors of an accumulator over other pairs (built with the same options) whose
    /// to_bytes() gave `bytes`: the result equals one accumulator over all pairs. Throws DataError
    /// when the altitudes differ.
    void merge_bytes(const std::string& bytes);
    /// Takes the errors of an accumulator over other pairs (the same options): the result equals
    /// one accumulator over all pairs. Throws DataError when the altitudes differ.
    void merge(TemporalAccumulator&& other);

private:
    // The errors of one forecast step at the altitudes, and where the forecast's values came from.
    struct StepErrors {
        std::vector<VariableValues> error;          // [altitude]
        std::vector<InterpolationStencil> stencil;  // [altitude], the forecast's levels
    };
    StatsOptions m_options;
    std::vector<double> m_altitudes_m;
    std::map<std::pair<UtcSeconds, long>, std::map<double, StepErrors>> m_runs;  // (base, member) -> step
};

}  // namespace bdisp::stats
