#include "tools/error_model_source.hpp"

#include "core/error.hpp"
#include "core/geodesy.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "synth/error_truth.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <set>

namespace bdisp::tools {

void ErrorModelSource::add_options(CLI::App& app, bool allow_empirical) {
    app.add_option("--db", m_db, "catalog (SQLite) with the fitted error models (bdisp stats)");
    app.add_option("--site", m_site, "site name in the catalog");
    app.add_option("--models", m_models, "error models from a file in truth.json format instead of --db");
    app.add_option("--estimator", m_estimator, "which stored fits to use: levels or grid")
        ->check(CLI::IsMember({"levels", "grid"}))
        ->capture_default_str();
    if (allow_empirical)
        app.add_option("--covariance", m_covariance,
                       "fit (R0 exp(-|dz|/Z)) or empirical (the catalog's C(z1, z2), general quadrature)")
            ->check(CLI::IsMember({"fit", "empirical"}))
            ->capture_default_str();
}

void ErrorModelSource::validate() const {
    const bool db = !m_db.empty() || !m_site.empty();
    if (db && !m_models.empty())
        throw UsageError("give the error models either by --db/--site or by --models, not both");
    if (!db && m_models.empty()) throw UsageError("give the error models: --db CAT --site NAME, or --models FILE");
    if (db && (m_db.empty() || m_site.empty())) throw UsageError("--db and --site go together");
    if (m_covariance == "empirical" && m_db.empty()) throw UsageError("--covariance empirical needs --db and --site");
}

namespace {

// Bilinear interpolation of C(z1, z2) on its grid, clamped at the ends.
std::function<double(double, double)> covariance_kernel(const db::StoredCovariance& c) {
    auto shared = std::make_shared<db::StoredCovariance>(c);
    return [shared](double z1, double z2) {
        const auto& m = *shared;
        auto coord = [&](double z) {
            const double x = std::clamp((z - m.zmin_m) / m.dz_m, 0.0, static_cast<double>(m.n - 1));
            const int i = std::min(static_cast<int>(x), m.n - 2);
            return std::pair<int, double>(i, x - i);
        };
        const auto [i, fi] = coord(z1);
        const auto [j, fj] = coord(z2);
        auto at = [&](int a, int b) {
            return m.matrix[static_cast<std::size_t>(a) * static_cast<std::size_t>(m.n) + static_cast<std::size_t>(b)];
        };
        return (1 - fi) * (1 - fj) * at(i, j) + fi * (1 - fj) * at(i + 1, j) + (1 - fi) * fj * at(i, j + 1) +
               fi * fj * at(i + 1, j + 1);
    };
}

// The "site": {"lat_deg", "lon_deg"} of a truth.json-like file, when it has one.
std::optional<std::pair<double, double>> models_file_site(const std::string& path) {
    std::ifstream in(path);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("site")) return std::nullopt;
    const auto& s = j["site"];
    if (!s.is_object() || !s.contains("lat_deg") || !s.contains("lon_deg") || !s["lat_deg"].is_number() ||
        !s["lon_deg"].is_number())
        return std::nullopt;
    return std::pair{s["lat_deg"].get<double>(), s["lon_deg"].get<double>()};
}

std::string lat_lon_text(double lat_deg, double lon_deg) {
    const double lon = std::remainder(lon_deg, 360.0);
    return fmt::format("{:.4f}{} {:.4f}{}", std::abs(lat_deg), lat_deg < 0 ? 'S' : 'N', std::abs(lon),
                       lon < 0 ? 'W' : 'E');
}

}  // namespace

std::string ErrorModelSource::far_site_warning(double launch_lat_deg, double launch_lon_deg) const {
    if (!m_site_lat_lon) return {};
    const auto [lat, lon] = *m_site_lat_lon;
    const double d_km = great_circle_distance_m(launch_lat_deg, launch_lon_deg, lat, lon) / 1000.0;
    if (!(d_km > far_site_km)) return {};
    const std::string where =
        m_models.empty() ? fmt::format("the site '{}' of {}", m_site, m_db) : fmt::format("the site of {}", m_models);
    return fmt::format(
        "the launch at {} is {:.0f} km from {} ({}), where the error models were measured (more than "
        "{:.0f} km): forecast errors change from place to place, so they may not hold for this launch "
        "(docs/dispersion.md)",
        lat_lon_text(launch_lat_deg, launch_lon_deg), d_km, where, lat_lon_text(lat, lon), far_site_km);
}

model::PropagationModels ErrorModelSource::load(double lead_h) const {
    model::PropagationModels m;
    m_provenance = nlohmann::ordered_json::object();
    m_uncertainty = {};
    m_site_lat_lon.reset();
    if (!m_models.empty()) {
        const synth::ErrorTruth truth = synth::ErrorTruth::read(m_models);
        m_site_lat_lon = models_file_site(m_models);
        auto get = [&](const char* v) {
            const auto& e = truth.find(lead_h, v);
            return model::ExponentialModel{e.r0, e.z_m};
        };
        m.u = get("u");
        m.v = get("v");
        m.t = get("t");
        m.p = get("p");
        m_provenance["source"] = "file";
        m_provenance["models_file"] = m_models;
        return m;
    }
    db::Catalog catalog(m_db, db::OpenMode::read_only);
    const auto rows = db::current_error_models(catalog, m_site, lead_h, m_estimator);
    if (const auto site = catalog.find_site(m_site)) m_site_lat_lon = std::pair{site->lat_deg, site->lon_deg};
    bool seen[4] = {false, false, false, false};
    nlohmann::ordered_json used = nlohmann::ordered_json::array();
    for (const auto& r : rows) {
        model::ExponentialModel e{r.r0, r.z_m};
        const int k = r.variable == "u"   ? 0
                      : r.variable == "v" ? 1
                      : r.variable == "t" ? 2
                      : r.variable == "p" ? 3
                                          : -1;
        if (k < 0) continue;
        (k == 0 ? m.u : k == 1 ? m.v : k == 2 ? m.t : m.p) = e;
        seen[k] = true;
        if (r.r0_ci_lo && r.r0_ci_hi && r.z_ci_lo_m && r.z_ci_hi_m && *r.r0_ci_lo > 0.0 && *r.z_ci_lo_m > 0.0)
            (k == 0   ? m_uncertainty.u
             : k == 1 ? m_uncertainty.v
             : k == 2 ? m_uncertainty.t
                      : m_uncertainty.p) =
                model::ParameterInterval{*r.r0_ci_lo, *r.r0_ci_hi, *r.z_ci_lo_m, *r.z_ci_hi_m};
        nlohmann::ordered_json u{{"variable", r.variable}, {"r0", r.r0},      {"z_m", r.z_m},
                                 {"n_pairs", r.n_pairs},   {"run", r.run_id}, {"option_key", r.option_key}};
        // The 95% bootstrap intervals, where the fit has them (the report shows them).
        if (r.r0_ci_lo && r.r0_ci_hi) u["r0_ci_lo"] = *r.r0_ci_lo, u["r0_ci_hi"] = *r.r0_ci_hi;
        if (r.z_ci_lo_m && r.z_ci_hi_m) u["z_ci_lo_m"] = *r.z_ci_lo_m, u["z_ci_hi_m"] = *r.z_ci_hi_m;
        used.push_back(u);
    }
    const char* names[4] = {"u", "v", "t", "p"};
    for (int k = 0; k < 4; ++k)
        if (!seen[k])
            throw DataError(fmt::format("{}: site '{}' has no current {} model of '{}' for lead {} h (run bdisp stats)",
                                        m_db, m_site, m_estimator, names[k], lead_h));
    if (m_covariance == "empirical") {
        m.kernel_u = covariance_kernel(db::current_covariance(catalog, m_site, lead_h, "u"));
        m.kernel_v = covariance_kernel(db::current_covariance(catalog, m_site, lead_h, "v"));
        m.kernel_t = covariance_kernel(db::current_covariance(catalog, m_site, lead_h, "t"));
        m.kernel_p = covariance_kernel(db::current_covariance(catalog, m_site, lead_h, "p"));
    }
    // The lag-0 u-v and T-p correlations the stats stage measured for this lead (LinCov and the
    // Monte Carlo use them; Eq. 10 takes the u-v one).
    for (const auto& summary : db::current_lead_summaries(catalog, m_site))
        if (summary.lead_h == lead_h && summary.estimator == m_estimator) {
            m.uv_correlation = summary.corr_uv.value_or(0.0);
            m.tp_correlation = summary.corr_tp.value_or(0.0);
        }
    m_provenance["uv_correlation"] = m.uv_correlation;
    m_provenance["tp_correlation"] = m.tp_correlation;
    m_provenance["source"] = "catalog";
    m_provenance["db"] = m_db;
    m_provenance["site"] = m_site;
    m_provenance["estimator"] = m_estimator;
    m_provenance["covariance"] = m_covariance;
    m_provenance["models"] = used;
    return m;
}

ErrorModelSource::WindTau ErrorModelSource::wind_tau(double lead_h) const {
    if (!from_catalog())
        throw DataError(
            fmt::format("{} holds no temporal statistic of the wind errors (a catalog does: bdisp stats)", m_models));
    db::Catalog catalog(m_db, db::OpenMode::read_only);
    std::optional<db::StoredTemporalModel> u, v;
    for (auto& t : db::current_temporal_models(catalog, m_site, lead_h)) {
        if (t.variable == "u")
            u = std::move(t);
        else if (t.variable == "v")
            v = std::move(t);
    }
    if (!u || !v)
        throw DataError(fmt::format("{}: site '{}' has no current temporal model of '{}' for lead {} h", m_db, m_site,
                                    u ? "v" : "u", lead_h));
    WindTau w;
    w.tau_u_h = u->tau_h;
    w.tau_v_h = v->tau_h;
    w.source = fmt::format("catalog {} site '{}' lead {:g} h (stats run {}, {} runs of {} to {})", m_db, m_site, lead_h,
                           u->run_id, u->n_runs, format_iso8601(u->from), format_iso8601(u->to));
    return w;
}

ErrorModelSource::WindTau ErrorModelSource::float_tau(std::optional<double> tau_h, double lead_h) const {
    if (tau_h) {
        WindTau w;
        w.tau_u_h = w.tau_v_h = *tau_h;
        w.source = fmt::format("--float-tau-h {:g}", *tau_h);
        return w;
    }
    try {
        return wind_tau(lead_h);
    } catch (const DataError& e) {
        throw DataError(fmt::format("{}; give --float-tau-h", e.what()));
    }
}

model::FloatErrorModel float_error_model(const model::PropagationModels& models, const ErrorModelSource::WindTau& tau) {
    model::FloatErrorModel fm;
    fm.r0_u_m2_s2 = models.u.r0;
    fm.r0_v_m2_s2 = models.v.r0;
    fm.tau_u_s = tau.tau_u_h * 3600.0;
    fm.tau_v_s = tau.tau_v_h * 3600.0;
    fm.corr_uv = models.uv_correlation;
    return fm;
}

std::vector<double> ErrorModelSource::stored_leads() const {
    std::set<double> leads;
    if (!m_models.empty()) {
        for (const auto& m : synth::ErrorTruth::read(m_models).models) leads.insert(m.lead_h);
    } else {
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        db::ErrorModelQuery q;
        q.site = m_site;
        q.estimator = m_estimator;
        for (const auto& r : db::error_models(catalog, q)) leads.insert(r.lead_h);
    }
    if (leads.empty())
        throw DataError(fmt::format("{} holds no error models{} (run bdisp stats)", m_models.empty() ? m_db : m_models,
                                    m_models.empty() ? fmt::format(" of site '{}'", m_site) : std::string{}));
    return {leads.begin(), leads.end()};
}

double launch_models_lead(const ErrorModelSource& source, std::optional<double> lead_h, std::optional<UtcSeconds> base,
                          UtcSeconds launch, std::string& note) {
    note.clear();
    if (lead_h) return *lead_h;
    if (!base) throw DataError("the lead of the launch is not known: no forecast run was flown on");
    const double derived = static_cast<double>(launch - *base) / 3600.0;
    const std::vector<double> stored = source.stored_leads();
    const double used = nearest_lead(stored, derived);
    note = used == derived ? fmt::format("lead {:g} h (launch {} - run {}): its error models", derived,
                                         format_iso8601(launch), format_iso8601(*base))
                           : fmt::format(
                                 "lead {:g} h (launch {} - run {}): the error models of the nearest "
                                 "stored lead, {:g} h (stored: {})",
                                 derived, format_iso8601(launch), format_iso8601(*base), used, fmt::join(stored, ", "));
    return used;
}

double nearest_lead(const std::vector<double>& leads, double lead_h) {
    double best = leads.front();
    for (double l : leads)
        if (std::abs(l - lead_h) <= std::abs(best - lead_h)) best = l;
    return best;
}

}  // namespace bdisp::tools
