#include "tools/atmosphere_source.hpp"
#include "tools/options.hpp"

#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/profile_csv.hpp"
#include "model/profile_extension.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <optional>

namespace bdisp::tools {

void add_isolation_options(CLI::App& app, double& timeout_s, bool& no_isolation, const std::string& what_fails) {
    app.add_option("--decode-timeout-s,--decode-timeout", timeout_s,
                   fmt::format("seconds (1..86400) a file's decoding may take in its worker process before it is "
                               "stopped and {} fails",
                               what_fails))
        ->check(number_range(1.0, 86400.0))
        ->capture_default_str();
    app.add_flag("--no-isolation", no_isolation,
                 fmt::format("decode in this process (no worker processes): a crash of ecCodes on a corrupt file "
                             "then ends {} without a sentence (docs/robustness.md)",
                             what_fails == "the file" ? "the run" : what_fails));
}

forecast::ForecastDecoding forecast_decoding(double timeout_s, bool no_isolation) {
    forecast::ForecastDecoding d;
    if (!no_isolation) {
        ingest::IsolationOptions isolation;
        isolation.timeout_s = timeout_s;
        d.workers = std::make_shared<const ingest::WorkerPool>(isolation);
    }
    return d;
}

void AtmosphereSource::add_options(CLI::App& app) {
    app.add_flag("--standard-atmosphere", m_standard,
                 "US Standard Atmosphere 1976 for T and p (the default without --profile or --forecast)");
    app.add_option("--wind-profile", m_wind_profile,
                   "wind on the standard atmosphere: CSV with altitude_m,u_m_s,v_m_s (default calm)");
    app.add_option("--profile", m_profile,
                   "site profile(s): CSV with altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s[,valid_time] (what "
                   "bdisp profiles --format csv writes, for one run)");
    app.add_option("--forecast", m_forecast,
                   "forecast GRIB files or directories (u, v, t and z/gh on pressure or model levels)")
        ->expected(1, -1);
    app.add_option("--base", m_base, "forecast run to use, ISO 8601 UTC (default: the latest before --launch)");
    app.add_flag("--profile-only", m_profile_only,
                 "use the forecast's vertical profile at the launch site everywhere (default: interpolate the "
                 "fields horizontally over --area-deg around the site)");
    app.add_option("--area-deg", m_area.half_width_deg,
                   "half-width of the forecast area decoded around the launch site, degrees of latitude "
                   "(longitude: divided by cos(lat)); default 3")
        ->check(number_range(0.1, 30.0));
    app.add_option("--area-spacing-deg", m_area.spacing_deg,
                   "spacing of the points at which the forecast is decoded, degrees of latitude; default 0.5")
        ->check(number_range(0.01, 5.0));
    add_isolation_options(app, m_decode_timeout_s, m_no_isolation, "the command");
}

void AtmosphereSource::validate() {
    if (!m_base.empty()) {
        m_base_s = parse_time_flag(m_base, "--base");
        if (m_forecast.empty()) throw UsageError("--base chooses a forecast run: it needs --forecast");
    }
    if (!m_forecast.empty() && (m_standard || !m_wind_profile.empty() || !m_profile.empty()))
        throw UsageError(
            "--forecast gives the whole atmosphere: it cannot be combined with --standard-atmosphere, "
            "--wind-profile or --profile");
    if (m_profile_only && m_forecast.empty()) throw UsageError("--profile-only applies to --forecast");
    if (m_area.spacing_deg > m_area.half_width_deg) throw UsageError("--area-spacing-deg must not exceed --area-deg");
    if (!m_profile.empty() && (m_standard || !m_wind_profile.empty()))
        throw UsageError(
            "--profile gives the whole atmosphere: it cannot be combined with --standard-atmosphere "
            "or --wind-profile");
}

std::unique_ptr<model::AtmosphereField> AtmosphereSource::build(const model::Balloon& balloon, UtcSeconds launch,
                                                                const std::string& command) const {
    if (!m_forecast.empty()) {
        // Folders are walked for their GRIB files; what else they hold (a README, truth.json) is
        // named on stderr and left out.
        std::vector<std::string> notes;
        const std::vector<std::filesystem::path> paths =
            forecast::forecast_files(std::vector<std::filesystem::path>(m_forecast.begin(), m_forecast.end()), &notes);
        for (const auto& n : notes) fmt::print(stderr, "bdisp {}: {}\n", command, n);
        std::optional<UtcSeconds> base;
        if (!m_base.empty()) base = m_base_s;
        const forecast::ForecastDecoding decoding = forecast_decoding(m_decode_timeout_s, m_no_isolation);
        auto others = [](const std::vector<UtcSeconds>& o) {
            return o.empty() ? std::string{} : fmt::format("; {} other run(s) ignored", o.size());
        };
        if (m_profile_only) {
            forecast::ForecastProfiles fc =
                forecast::load_forecast_profiles(paths, balloon.launch_lat_deg, balloon.launch_lon_deg, launch,
                                                 balloon.launch_altitude_m, base, 3.0 * 3600.0, decoding);
            fmt::print(stderr,
                       "bdisp {}: forecast run {} at the launch site ({} step(s), {} message(s) in {} file(s)){}\n",
                       command, format_iso8601(fc.base_time), fc.profiles.size(), fc.n_messages, fc.n_files,
                       others(fc.other_runs));
            m_description = "forecast run " + format_iso8601(fc.base_time) + ", site profile";
            return std::make_unique<model::ProfileAtmosphereField>(std::move(fc.profiles));
        }
        forecast::ForecastLattice fc =
            forecast::load_forecast_lattice(paths, balloon.launch_lat_deg, balloon.launch_lon_deg, launch,
                                            balloon.launch_altitude_m, base, m_area, 3.0 * 3600.0, decoding);
        fmt::print(stderr,
                   "bdisp {}: forecast run {} on {} x {} points {:.2f}..{:.2f}N {:.2f}..{:.2f}E ({} without a complete "
                   "profile; {} message(s) in {} file(s)){}\n",
                   command, format_iso8601(fc.base_time), fc.lats_deg.size(), fc.lons_deg.size(), fc.lats_deg.front(),
                   fc.lats_deg.back(), fc.lons_deg.front(), fc.lons_deg.back(), fc.n_sites_missing, fc.n_messages,
                   fc.n_files, others(fc.other_runs));
        m_description = "forecast run " + format_iso8601(fc.base_time) + ", interpolated horizontally";
        const double dlat = fc.lats_deg.size() > 1 ? fc.lats_deg[1] - fc.lats_deg[0] : 0.0;
        const double dlon = fc.lons_deg.size() > 1 ? fc.lons_deg[1] - fc.lons_deg[0] : 0.0;
        m_decoded = {fc.lats_deg.front(), fc.lats_deg.back(), fc.lons_deg.front(), fc.lons_deg.back(), dlat, dlon};
        return std::make_unique<forecast::AreaAtmosphereField>(std::move(fc));
    }
    if (!m_profile.empty()) {
        m_description = "site profiles " + m_profile;
        // Extended down to the launch as a forecast's profiles are (forecast/forecast_profiles.cpp).
        std::vector<SiteProfile> profiles = model::read_site_profiles_csv(m_profile);
        for (auto& p : profiles) model::extend_profile_down(p, balloon.launch_altitude_m);
        return std::make_unique<model::ProfileAtmosphereField>(std::move(profiles));
    }
    m_description = m_wind_profile.empty() ? "US Standard Atmosphere 1976, calm"
                                           : "US Standard Atmosphere 1976, wind " + m_wind_profile;
    // Never silent about the air it flies in: no atmosphere at all is legal but rarely meant.
    if (!m_standard && m_wind_profile.empty())
        fmt::print(
            stderr,
            "bdisp {}: no --forecast, --profile or --standard-atmosphere: the balloon flies in calm standard air "
            "(US Standard Atmosphere 1976, no wind)\n",
            command);
    else if (m_wind_profile.empty())
        fmt::print(stderr, "bdisp {}: --standard-atmosphere without --wind-profile: calm air (no wind)\n", command);
    return std::make_unique<model::StandardAtmosphereField>(
        m_wind_profile.empty() ? model::WindProfile{} : model::read_wind_profile_csv(m_wind_profile));
}

std::string AtmosphereSource::widen_area_hint(double lat_deg, double lon_deg) const {
    if (!m_decoded) return {};
    const auto& [lat_lo, lat_hi, lon_lo, lon_hi, dlat, dlon] = *m_decoded;
    const bool at_edge =
        lat_deg <= lat_lo + dlat || lat_deg >= lat_hi - dlat || lon_deg <= lon_lo + dlon || lon_deg >= lon_hi - dlon;
    if (!at_edge) return {};
    // Twice the half-width, within the flag's range: a flight that reached the edge of A degrees
    // needs more than A; 2A is one step that usually holds it without decoding the globe.
    const double wider = std::min(30.0, 2.0 * m_area.half_width_deg);
    if (wider <= m_area.half_width_deg)
        return fmt::format(
            "the flight reached the edge of the decoded area ({:.2f}..{:.2f}N, {:.2f}..{:.2f}E, "
            "--area-deg {:g}, the widest): use --profile-only, the site's profile everywhere",
            lat_lo, lat_hi, lon_lo, lon_hi, m_area.half_width_deg);
    return fmt::format(
        "the flight reached the edge of the decoded area ({:.2f}..{:.2f}N, {:.2f}..{:.2f}E, "
        "--area-deg {:g} around the site): widen it, e.g. --area-deg {:g}",
        lat_lo, lat_hi, lon_lo, lon_hi, m_area.half_width_deg, wider);
}

}  // namespace bdisp::tools
