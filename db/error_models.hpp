#pragma once
// The catalog's forecast-error models (schema v2: error_models, acf, covariances, error_summaries,
// error_profiles; docs/stats.md "Catalog schema v2"): what `bdisp stats` writes in ONE
// transaction, and the read API that `bdisp query`, `bdisp plot acf`, `bdisp disperse --db` and
// `bdisp montecarlo --db` use. Plain data here (variables and estimators as their catalog names
// "u" "v" "t" "p", "levels" "grid"), so db/ does not depend on stats/.

#include "core/datetime.hpp"
#include "db/catalog.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::db {

/// The stats options that change the statistics, as the canonical text that identifies an option
/// set in the catalog: "dz=100 zmin=0 zmax=35000 max_lag=15000 months=1,2,12 from=... to=...".
/// Months are sorted and deduplicated; from/to are ISO 8601 UTC or "-" when absent; numbers in
/// shortest round-trip form (fmt "{}"), so the same options always give the same key.
struct StatsOptionSet {
    double dz_m = 100.0, zmin_m = 0.0, zmax_m = 35000.0, max_lag_m = 15000.0;
    std::vector<int> months;             ///< of the valid time; empty: all
    std::optional<UtcSeconds> from, to;  ///< valid-time range, inclusive
};
std::string stats_option_key(const StatsOptionSet& options);

/// One point of an autocorrelation curve.
struct AcfPoint {
    double lag_m = 0.0;
    std::optional<double> r;  ///< empirical R, variable's unit squared; nullopt: no products
    double n_products = 0.0;
    double r_fit = 0.0;  ///< r0 exp(-lag/z)
};

/// One error_models row (and its acf rows when asked for).
struct StoredErrorModel {
    std::int64_t id = 0;
    std::string site;
    std::int64_t run_id = 0;
    double lead_h = 0.0;
    std::string variable;   ///< u v t p
    std::string estimator;  ///< levels grid
    std::string option_key;
    double r0 = 0.0;  ///< variable's SI unit squared (m2/s2, K2, Pa2)
    double z_m = 0.0;
    std::optional<double> r0_ci_lo, r0_ci_hi, z_ci_lo_m, z_ci_hi_m;  ///< 95% intervals; nullopt: none
    double fit_rmse = 0.0;
    long n_pairs = 0;
    UtcSeconds from = 0, to = 0;  ///< first and last base time of the pairs
    int n_bootstrap = 0, n_bootstrap_failed = 0;
    bool current = true;
    UtcSeconds run_started_at = 0;
    std::vector<AcfPoint> acf;  ///< filled when asked for (ErrorModelQuery::with_acf)
};

/// Bias and standard deviation of one variable by altitude.
struct StoredAltitudeStats {
    std::string variable;
    std::vector<double> altitude_m;
    std::vector<long> n;
    std::vector<std::optional<double>> bias, sd;
};

/// One error_summaries row and its error_profiles.
struct StoredLeadSummary {
    double lead_h = 0.0;
    std::string estimator;
    long n_forecasts = 0, n_without_analysis = 0, n_pairs_used = 0, n_not_covering = 0, n_level_set_differs = 0,
         n_invalid = 0;
    std::optional<double> corr_uv, corr_tp;
    std::vector<StoredAltitudeStats> by_altitude;
    bool current = true;
};

/// One covariances row: C(z_i, z_j) at z_k = zmin_m + k dz_m, k = 0..n-1, row-major n x n (in the
/// catalog the lower triangle of a symmetric one, and no matrix for a retired row: schema v7).
struct StoredCovariance {
    std::string site;
    std::int64_t run_id = 0;
    double lead_h = 0.0;
    std::string variable;
    std::string option_key;
    double zmin_m = 0.0, dz_m = 0.0;
    int n = 0;
    std::vector<double> matrix;  ///< variable's unit squared
    long n_pairs = 0;
    bool current = true;
};

/// One temporal_models row (schema v3): rho(dt) = exp(-dt/tau_h) of a run's errors between its
/// steps at fixed altitude, for one lead and variable, with the points it was fitted to.
struct StoredTemporalModel {
    std::int64_t id = 0;
    std::string site;
    std::int64_t run_id = 0;
    double lead_h = 0.0;
    std::string variable;  ///< u v t p
    std::string option_key;
    double tau_h = 0.0;
    std::optional<double> tau_ci_lo_h, tau_ci_hi_h;  ///< 95% interval; nullopt: none
    double fit_rmse = 0.0;
    long n_runs = 0;
    UtcSeconds from = 0, to = 0;
    int n_bootstrap = 0, n_bootstrap_failed = 0;
    bool current = true;
    struct Point {
        double lag_h = 0.0;
        std::optional<double> rho;
        long n_pairs = 0;
        double rho_fit = 0.0;
    };
    std::vector<Point> points;  ///< by increasing lag
};

/// Everything one `bdisp stats` run stores.
struct StatsRunResults {
    RunInfo run;
    UtcSeconds ended_at = 0;
    std::string summary_json;
    int exit_code = 0;
    std::string site;
    std::string option_key;
    std::vector<double> leads_h;           ///< every lead the run was asked for (their old current rows retire)
    std::vector<StoredErrorModel> models;  ///< id, site, run_id, current, option_key ignored
    std::vector<StoredLeadSummary> summaries;
    std::vector<StoredCovariance> covariances;         ///< site, run_id, option_key, current ignored
    std::vector<StoredTemporalModel> temporal_models;  ///< id, site, run_id, option_key, current ignored
};

/// Writes a stats run in ONE transaction (a killed process leaves the catalog as before or as
/// after): the runs row (complete, with its end), then for every lead in results.leads_h the rows
/// of (site, option key, lead) that were current become history (current = 0) and the new rows are
/// added as current. A lead whose models all failed thus has no current model of that option set
/// (the current rows of a lead always come from one run); leads not asked for are untouched.
/// Returns the run id. Throws DataError when the site does not exist, DbError from SQLite.
std::int64_t store_stats_run(Catalog& catalog, const StatsRunResults& results);

/// Which models to read. Empty fields match everything.
struct ErrorModelQuery {
    std::string site;
    std::optional<double> lead_h;
    std::vector<std::string> variables;
    std::optional<std::string> estimator;
    std::optional<std::string> option_key;
    bool history = false;  ///< also the rows that are no longer current
    bool with_acf = false;
};

/// Models matching `query`, ordered by site, option key, lead, estimator, variable (u v t p), run.
/// A catalog older than schema v2 has none (empty result). Throws DataError when a named site does
/// not exist.
std::vector<StoredErrorModel> error_models(Catalog& catalog, const ErrorModelQuery& query);

/// The current models of a site and lead for one estimator, for the propagation of Eq. 10
/// (`bdisp disperse/montecarlo --db CAT --site NAME --lead H`). `option_key` picks the option set;
/// without it, the option set of the newest run that has current models of that site, lead and
/// estimator. Throws DataError naming the catalog, site, lead and estimator when there are none
/// (and which leads do have models).
std::vector<StoredErrorModel> current_error_models(Catalog& catalog, const std::string& site, double lead_h,
                                                   const std::string& estimator = "levels",
                                                   const std::optional<std::string>& option_key = std::nullopt);

/// The current grid covariance of one variable (`--covariance empirical`), chosen like
/// current_error_models (the grid estimator's option set). Throws DataError when there is none.
StoredCovariance current_covariance(Catalog& catalog, const std::string& site, double lead_h,
                                    const std::string& variable,
                                    const std::optional<std::string>& option_key = std::nullopt);

/// Temporal models matching `query` (its site, lead, variables, option key, history; estimator
/// and with_acf ignored: the points always come), ordered by site, option key, lead, variable
/// (u v t p), run. A catalog older than schema v3 has none.
std::vector<StoredTemporalModel> temporal_models(Catalog& catalog, const ErrorModelQuery& query);

/// The current temporal models (u v t p, those that could be fitted) of a site and lead, of
/// `option_key` or else of the newest run that has them: what the float phase and the launch
/// window read. Throws DataError naming the catalog, site and lead when there are none.
std::vector<StoredTemporalModel> current_temporal_models(Catalog& catalog, const std::string& site, double lead_h,
                                                         const std::optional<std::string>& option_key = std::nullopt);

/// The current per-lead summaries (pairs, cross-correlations, bias and sd by altitude) of a site.
std::vector<StoredLeadSummary> current_lead_summaries(Catalog& catalog, const std::string& site,
                                                      const std::optional<std::string>& option_key = std::nullopt);

/// One forecast and the analysis valid at its base time + step (kind an, step 0; of several
/// members the lowest number), or none.
struct ForecastPair {
    SiteProfile forecast;
    std::optional<SiteProfile> analysis;
};

/// Streams the forecasts of step `lead_h` of a site whose valid time is in [from, to] and in
/// `months` (empty: all), by base time and member, each with its analysis (one SQL join on the
/// valid-time index: memory does not grow with the catalog). Throws DataError for an unknown site.
void for_each_forecast_pair(Catalog& catalog, const std::string& site, double lead_h,
                            const std::optional<UtcSeconds>& from, const std::optional<UtcSeconds>& to,
                            const std::vector<int>& months, const std::function<void(const ForecastPair&)>& fn);

}  // namespace bdisp::db
