#pragma once
// Where `bdisp disperse` and `bdisp montecarlo` take the error models of one lead from: the
// catalog's current fits (--db CAT --site NAME [--estimator] [--covariance fit|empirical]) or a
// file in truth.json format (--models FILE).

#include "core/datetime.hpp"
#include "model/error_propagation.hpp"
#include "model/float_phase.hpp"
#include "model/lincov.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace bdisp::tools {

class ErrorModelSource {
public:
    /// Declares --db, --site, --models, --estimator, --covariance.
    void add_options(CLI::App& app, bool allow_empirical);
    /// Exactly one of --db/--site and --models; throws UsageError.
    void validate() const;
    /// The u, v, T, p models of `lead_h` with, from the catalog, the lag-0 u-v and T-p correlations
    /// of the lead's summary (gas mass left to the caller).
    /// Throws DataError naming the catalog or file and the lead (listing the leads it has).
    model::PropagationModels load(double lead_h) const;
    /// The 95% bootstrap intervals of R0 and Z that load() found in the catalog (none with --models,
    /// or where the stats run drew no bootstrap).
    const model::ParameterUncertainty& uncertainty() const noexcept { return m_uncertainty; }
    /// --covariance empirical: the catalog's C(z1, z2) (Eq. 10's general quadrature only).
    bool empirical() const noexcept { return m_covariance == "empirical"; }
    /// The leads (h, increasing) that have models: the catalog's current ones for the estimator,
    /// or the file's. Throws DataError when there are none.
    std::vector<double> stored_leads() const;
    /// Where the error models of the last load() were measured: the catalog site's position
    /// (--db/--site), or the "site" of a --models file when it has one (bdisp synth writes it).
    std::optional<std::pair<double, double>> site_lat_lon_deg() const noexcept { return m_site_lat_lon; }
    /// Farther than this from the site of the error models, a launch gets a warning (km).
    static constexpr double far_site_km = 500.0;
    /// One sentence when the launch at (lat, lon) is more than far_site_km from the site of the
    /// error models (great-circle distance), naming both places and the distance; else empty (also
    /// when the site is not known). Call after load().
    std::string far_site_warning(double launch_lat_deg, double launch_lon_deg) const;
    /// True when the models come from a catalog (--db/--site), false for --models FILE.
    bool from_catalog() const noexcept { return m_models.empty(); }
    /// The e-folding times in time of the u and v wind errors at `lead_h`: the catalog's current
    /// temporal statistic (db::current_temporal_models; one tau per lead and variable, pooled over
    /// the altitudes of the stats run, docs/stats.md "Correlation in time"), and one sentence saying
    /// where it came from. Throws DataError with --models or when the catalog has none for the lead.
    struct WindTau {
        double tau_u_h = 0.0, tau_v_h = 0.0;
        std::string source;
    };
    WindTau wind_tau(double lead_h) const;
    /// The float's e-folding times as the commands take them: `tau_h` for u and v when given (--float-tau-h),
    /// else wind_tau(lead_h) (its DataError ending "; give --float-tau-h").
    WindTau float_tau(std::optional<double> tau_h, double lead_h) const;
    /// What was used, for summary.json / coverage.json.
    const nlohmann::ordered_json& provenance() const noexcept { return m_provenance; }

private:
    std::string m_db, m_site, m_models, m_estimator = "levels", m_covariance = "fit";
    mutable nlohmann::ordered_json m_provenance;
    mutable model::ParameterUncertainty m_uncertainty;
    mutable std::optional<std::pair<double, double>> m_site_lat_lon;
};

/// The wind error at the float altitude: the lead's u and v R0 and u-v correlation (those of the ascent's u and v
/// errors, where the float's starts) with the e-folding times `tau`.
model::FloatErrorModel float_error_model(const model::PropagationModels& models, const ErrorModelSource::WindTau& tau);

/// The lead of `leads_h` nearest to `lead_h` (of two equally near, the longer: its errors are the
/// larger), for a launch whose lead falls between stored ones. `leads_h` not empty.
double nearest_lead(const std::vector<double>& leads_h, double lead_h);

/// The lead whose error models a launch at `launch` uses: `lead_h` when given; else the lead of the
/// forecast run it flies on (launch - `base`, hours), or the nearest of the source's stored leads
/// (nearest_lead) when that one has none. `note` gets the sentence that says which was derived and
/// used (empty when `lead_h` was given). Throws DataError when neither is known.
double launch_models_lead(const ErrorModelSource& source, std::optional<double> lead_h, std::optional<UtcSeconds> base,
                          UtcSeconds launch, std::string& note);

}  // namespace bdisp::tools
