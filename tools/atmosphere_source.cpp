#include "tools/atmosphere_source.hpp"
#include "tools/options.hpp"
#include "tools/progress.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/ascent_simulator.hpp"
#include "model/profile_csv.hpp"
#include "model/profile_extension.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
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

void add_member_option(CLI::App& app, long& member) {
    app.add_option("--member", member,
                   "ensemble member to fly (GRIB key number); default 0: the deterministic or control forecast")
        ->check(CLI::Range(0L, 10000L));
}

forecast::ForecastDecoding forecast_decoding(double timeout_s, bool no_isolation, long member) {
    forecast::ForecastDecoding d;
    d.member = member;
    d.scans = forecast::make_reference_scans();  // the command's decodes read the files' headers once
    if (!no_isolation) {
        ingest::IsolationOptions isolation;
        isolation.timeout_s = timeout_s;
        d.workers = std::make_shared<const ingest::WorkerPool>(isolation);
    }
    return d;
}

double flight_area_half_width_deg(double max_wind_m_s, double flight_s, double spacing_deg, double floor_deg) {
    // One degree of latitude on the sphere of the mean Earth radius (6371 km): 111.19 km.
    constexpr double metres_per_degree = 6371000.0 * constants::deg_to_rad;
    const double reach_deg = max_wind_m_s * flight_s / metres_per_degree + spacing_deg;
    const double rounded = std::ceil(reach_deg / spacing_deg - 1e-9) * spacing_deg;
    return std::min(30.0, std::max(floor_deg, rounded));
}

namespace {

/// The fastest horizontal wind met and the duration of the ascent of `balloon` on the launch
/// site's profiles of the lattice `fc` (the lattice point nearest the site; continued above their
/// top with `fill_top`): (m/s, s).
std::pair<double, double> flight_reach(const model::Balloon& balloon, UtcSeconds launch,
                                       const forecast::ForecastLattice& fc, bool fill_top) {
    const auto nearest = [](const std::vector<double>& xs, double x) {
        std::size_t best = 0;
        for (std::size_t i = 1; i < xs.size(); ++i)
            if (std::abs(xs[i] - x) < std::abs(xs[best] - x)) best = i;
        return best;
    };
    const std::size_t i_lat = nearest(fc.lats_deg, balloon.launch_lat_deg);
    const std::size_t i_lon = nearest(fc.lons_deg, balloon.launch_lon_deg);
    std::vector<SiteProfile> profiles = fc.sites[i_lat * fc.lons_deg.size() + i_lon];
    if (profiles.empty()) return {0.0, 0.0};
    if (fill_top)
        for (SiteProfile& p : profiles) model::extend_profile_up_standard(p);
    const model::ProfileAtmosphereField field(profiles);
    const model::AscentSimulator simulator(balloon, model::SimulationOptions{});
    const model::Trajectory t = simulator.run(field, static_cast<double>(launch));
    double max_wind_m_s = 0.0;
    for (const auto& p : t.points) max_wind_m_s = std::max(max_wind_m_s, std::hypot(p.v_east_m_s, p.v_north_m_s));
    return {max_wind_m_s, t.points.empty() ? 0.0 : t.points.back().time_s};
}

/// The lowest and highest top of some profiles, and the lowest one's pressure.
struct TopRange {
    double lowest_m = INFINITY, highest_m = -INFINITY, lowest_pa = NAN;
};

TopRange top_range(const std::vector<const std::vector<SiteProfile>*>& sets) {
    TopRange r;
    for (const auto* set : sets)
        for (const SiteProfile& p : *set) {
            if (p.levels.empty()) continue;
            if (p.levels.back().altitude_m < r.lowest_m) r.lowest_pa = p.levels.back().pressure_pa;
            r.lowest_m = std::min(r.lowest_m, p.levels.back().altitude_m);
            r.highest_m = std::max(r.highest_m, p.levels.back().altitude_m);
        }
    return r;
}

void say_fill_top(const TopRange& range, const std::string& command) {
    const model::FillTopOptions options;
    fmt::print(stderr,
               "bdisp {}: --fill-top standard: the profiles stop at {:.0f} to {:.0f} m ({:.0f} hPa); above their top "
               "they continue with the US Standard Atmosphere 1976 up to {:.0f} m, the top's temperature offset "
               "and wind decaying over {:.0f} m, pressure hydrostatic (docs/model.md)\n",
               command, range.lowest_m, range.highest_m, range.lowest_pa / 100.0, options.to_altitude_m,
               options.blend_depth_m);
}

}  // namespace

void AtmosphereSource::add_options(CLI::App& app) {
    app.add_flag("--standard-atmosphere", m_standard,
                 "US Standard Atmosphere 1976 for T and p (the default without --profile or --forecast)");
    app.add_option("--wind-profile", m_wind_profile,
                   "wind on the standard atmosphere: CSV with altitude_m,u_m_s,v_m_s (default calm)");
    app.add_option("--profile", m_profile,
                   "site profile(s): CSV with altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s[,valid_utc] (what "
                   "bdisp profiles --format csv writes, for one run)");
    app.add_option("--forecast", m_forecast,
                   "forecast GRIB files or directories (u, v, t and z/gh on pressure or model levels)")
        ->expected(1, -1);
    app.add_option("--base", m_base, "forecast run to use, ISO 8601 UTC (default: the latest before --launch)");
    app.add_flag("--profile-only", m_profile_only,
                 "use the forecast's vertical profile at the launch site everywhere (default: interpolate the "
                 "fields horizontally over --area-deg around the site)");
    m_area_option = app.add_option("--area-deg", m_area.half_width_deg,
                                   "half-width of the forecast area decoded around the launch site, degrees of "
                                   "latitude (longitude: divided by cos(lat)); default 3, or, where the grid holds "
                                   "more, the flight's reach (max wind x flight time, docs/cli.md)")
                        ->check(number_range(0.1, 30.0));
    m_spacing_option =
        app.add_option("--area-spacing-deg", m_area.spacing_deg,
                       "spacing of the points at which the forecast is decoded, degrees of latitude; default 0.5 "
                       "(coarser for an area wider than 15 degrees: half-width / 30)")
            ->check(number_range(0.01, 5.0));
    m_top_fill.add_option(app);
    add_isolation_options(app, m_decode_timeout_s, m_no_isolation, "the command");
    add_member_option(app, m_member);
}

void AtmosphereSource::validate() {
    if (!m_base.empty()) {
        m_base_s = parse_time_flag(m_base, "--base");
        if (m_forecast.empty()) throw UsageError("--base chooses a forecast run: it needs --forecast");
    }
    if (m_member != 0 && m_forecast.empty())
        throw UsageError("--member picks an ensemble member of a forecast: it needs --forecast");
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
                                                                const std::string& command, bool progress) const {
    if (!m_forecast.empty()) {
        // Folders are walked for their GRIB files; what else they hold (a README, truth.json) is
        // named on stderr and left out.
        std::vector<std::string> notes;
        const std::vector<std::filesystem::path> paths =
            forecast::forecast_files(std::vector<std::filesystem::path>(m_forecast.begin(), m_forecast.end()), &notes);
        for (const auto& n : notes) fmt::print(stderr, "bdisp {}: {}\n", command, n);
        return build_forecast(balloon, launch, command, progress, paths,
                              forecast_decoding(m_decode_timeout_s, m_no_isolation, m_member));
    }
    return build_other(balloon, command);
}

std::unique_ptr<model::AtmosphereField> AtmosphereSource::build_forecast(
    const model::Balloon& balloon, UtcSeconds launch, const std::string& command, bool progress,
    const std::vector<std::filesystem::path>& paths, forecast::ForecastDecoding decoding) const {
    std::optional<UtcSeconds> base;
    if (!m_base.empty()) base = m_base_s;
    auto others = [](const std::vector<UtcSeconds>& o) {
        return o.empty() ? std::string{} : fmt::format("; {} other run(s) ignored", o.size());
    };
    // The files the scan of their headers found to hold only other runs are not read past those.
    auto files_read = [](long n_read, long n_files) {
        return n_read == n_files ? std::string{}
                                 : fmt::format(
                                       ", from {} of the files: the others hold only other runs and were read to their "
                                       "headers only",
                                       n_read);
    };
    const std::string member = member_text();
    ProgressLine line(command, progress);
    if (line.enabled())
        decoding.on_file = [&line](long done, long total) { line.count(done, total, "forecast files decoded"); };
    if (m_profile_only) {
        forecast::ForecastProfiles fc =
            forecast::load_forecast_profiles(paths, balloon.launch_lat_deg, balloon.launch_lon_deg, launch,
                                             balloon.launch_altitude_m, base, 3.0 * 3600.0, decoding);
        line.finish();
        fmt::print(stderr,
                   "bdisp {}: forecast run {}{} at the launch site ({} step(s), {} message(s) in {} file(s){}){}\n",
                   command, format_iso8601(fc.base_time), member, fc.profiles.size(), fc.n_messages, fc.n_files,
                   files_read(fc.n_files_read, fc.n_files), others(fc.other_runs));
        m_description = "forecast run " + format_iso8601(fc.base_time) + member + ", site profile";
        m_base_used = fc.base_time;
        m_top_fill.apply(fc.profiles, command, m_description);
        return std::make_unique<model::ProfileAtmosphereField>(std::move(fc.profiles));
    }
    m_area_used = m_area;
    forecast::ForecastLattice fc =
        forecast::load_forecast_lattice(paths, balloon.launch_lat_deg, balloon.launch_lon_deg, launch,
                                        balloon.launch_altitude_m, base, m_area, 3.0 * 3600.0, decoding);
    line.finish();
    // Without --area-deg, a grid that holds the whole default area (a global field, or a wider
    // regional one) is decoded again over the flight's reach when that is wider.
    if (m_area_option->count() == 0 && fc.n_sites_missing == 0) {
        auto reach = flight_reach(balloon, launch, fc, m_top_fill.enabled());
        reach.second += m_float_duration_s;
        forecast::ForecastArea wider = m_area;
        wider.half_width_deg =
            flight_area_half_width_deg(reach.first, reach.second, wider.spacing_deg, m_area.half_width_deg);
        if (m_spacing_option->count() == 0 && wider.half_width_deg > 15.0)
            wider.spacing_deg = wider.half_width_deg / 30.0;
        if (wider.half_width_deg > m_area.half_width_deg) {
            fmt::print(stderr,
                       "bdisp {}: the forecast's grid holds more than the default area (+-{:g} deg) and the "
                       "flight may reach {:.0f} km (max wind {:.1f} m/s x {:.0f} s of flight on the launch "
                       "site's profile{}): decoding +-{:g} deg around the site, spacing {:g} deg (--area-deg "
                       "chooses)\n",
                       command, m_area.half_width_deg, reach.first * reach.second / 1000.0, reach.first, reach.second,
                       m_float_duration_s > 0.0 ? fmt::format(", {:g} s of them at float", m_float_duration_s) : "",
                       wider.half_width_deg, wider.spacing_deg);
            m_area_used = wider;
            ProgressLine again(command, progress);
            if (again.enabled())
                decoding.on_file = [&again](long done, long total) {
                    again.count(done, total, "forecast files decoded");
                };
            else
                decoding.on_file = {};
            fc = forecast::load_forecast_lattice(paths, balloon.launch_lat_deg, balloon.launch_lon_deg, launch,
                                                 balloon.launch_altitude_m, base, wider, 3.0 * 3600.0, decoding);
        }
    }
    fmt::print(stderr,
               "bdisp {}: forecast run {}{} on {} x {} points {:.2f}..{:.2f}N {:.2f}..{:.2f}E ({} without a "
               "complete profile; {} of the {} message(s) in {} file(s) decoded{}){}\n",
               command, format_iso8601(fc.base_time), member, fc.lats_deg.size(), fc.lons_deg.size(),
               fc.lats_deg.front(), fc.lats_deg.back(), fc.lons_deg.front(), fc.lons_deg.back(), fc.n_sites_missing,
               fc.n_messages_decoded, fc.n_messages, fc.n_files, files_read(fc.n_files_read, fc.n_files),
               others(fc.other_runs));
    m_description = "forecast run " + format_iso8601(fc.base_time) + member + ", interpolated horizontally";
    m_base_used = fc.base_time;
    m_top_fill.apply(fc, command, m_description);
    const double dlat = fc.lats_deg.size() > 1 ? fc.lats_deg[1] - fc.lats_deg[0] : 0.0;
    const double dlon = fc.lons_deg.size() > 1 ? fc.lons_deg[1] - fc.lons_deg[0] : 0.0;
    m_decoded = {fc.lats_deg.front(), fc.lats_deg.back(), fc.lons_deg.front(), fc.lons_deg.back(), dlat, dlon};
    m_decoded_data = forecast::lattice_data(fc);
    return std::make_unique<forecast::AreaAtmosphereField>(std::move(fc));
}

std::unique_ptr<model::AtmosphereField> AtmosphereSource::build_other(const model::Balloon& balloon,
                                                                      const std::string& command) const {
    if (!m_profile.empty()) {
        m_description = "site profiles " + m_profile;
        // Extended down to the launch as a forecast's profiles are (forecast/forecast_profiles.cpp).
        std::vector<SiteProfile> profiles = model::read_site_profiles_csv(m_profile);
        for (auto& p : profiles) model::extend_profile_down(p, balloon.launch_altitude_m);
        m_top_fill.apply(profiles, command, m_description);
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

void TopFill::add_option(CLI::App& app) {
    app.add_option("--fill-top", m_mode,
                   "standard: continue profiles that stop below the flight (a forecast up to 50 hPa) with the US "
                   "Standard Atmosphere 1976 above their top, blended over 5 km (docs/model.md); default: a flight "
                   "above the top stops there with an error")
        ->check(CLI::IsMember({"standard"}));
}

void TopFill::apply(std::vector<SiteProfile>& profiles, const std::string& command, std::string& description) const {
    const TopRange range = top_range({&profiles});
    if (!std::isfinite(range.lowest_m)) return;
    if (std::isnan(m_top_m) || range.lowest_m < m_top_m) m_top_m = range.lowest_m;
    if (!enabled()) return;
    for (SiteProfile& p : profiles) model::extend_profile_up_standard(p, model::FillTopOptions{});
    if (m_said) return;  // one sentence for all the lattice's points
    say_fill_top(range, command);
    m_said = true;
    description += ", US Standard Atmosphere 1976 above the top (--fill-top standard)";
}

void TopFill::apply(forecast::ForecastLattice& lattice, const std::string& command, std::string& description) const {
    if (enabled() && !m_said) {
        // One sentence for the whole lattice, with the range of its tops.
        std::vector<const std::vector<SiteProfile>*> sets;
        for (const auto& site : lattice.sites) sets.push_back(&site);
        const TopRange range = top_range(sets);
        if (std::isfinite(range.lowest_m)) {
            say_fill_top(range, command);
            m_said = true;
            description += ", US Standard Atmosphere 1976 above the top (--fill-top standard)";
        }
    }
    for (auto& site : lattice.sites) apply(site, command, description);
}

std::string TopFill::hint(double altitude_m, double below_m) const {
    if (enabled() || std::isnan(m_top_m) || altitude_m < m_top_m - below_m) return {};
    return fmt::format(
        "the flight reached the top of the atmosphere given ({:.0f} m): --fill-top standard continues it with the "
        "standard atmosphere above (docs/model.md)",
        m_top_m);
}

std::string AtmosphereSource::widen_area_hint(double lat_deg, double lon_deg) const {
    if (!m_decoded) return {};
    const auto& [lat_lo, lat_hi, lon_lo, lon_hi, dlat, dlon] = *m_decoded;
    const forecast::LatticeData& d = m_decoded_data;
    // The edge of the points with a profile: the lattice's own, or where the forecast's grid ends inside it.
    // A wider decode helps only where the flight is near a side of those points that is the lattice's edge.
    const double s = d.any ? d.lat_lo_deg : lat_lo, n = d.any ? d.lat_hi_deg : lat_hi;
    const double w = d.any ? d.lon_lo_deg : lon_lo, e = d.any ? d.lon_hi_deg : lon_hi;
    const std::array<std::pair<bool, bool>, 4> sides{{{lat_deg <= s + dlat, !d.any || d.south_edge},
                                                      {lat_deg >= n - dlat, !d.any || d.north_edge},
                                                      {lon_deg <= w + dlon, !d.any || d.west_edge},
                                                      {lon_deg >= e - dlon, !d.any || d.east_edge}}};
    bool near = false, widens = false;
    for (const auto& [is_near, is_lattice_edge] : sides) {
        near = near || is_near;
        widens = widens || (is_near && is_lattice_edge);
    }
    if (!near) return {};
    return widens ? widen_area_advice() : grid_ends_advice();
}

std::string AtmosphereSource::grid_ends_advice() const {
    const auto& [lat_lo, lat_hi, lon_lo, lon_hi, dlat, dlon] = *m_decoded;
    const forecast::LatticeData& d = m_decoded_data;
    return fmt::format(
        "the flight reached the edge of the forecast files' grid ({:.2f}..{:.2f}N, {:.2f}..{:.2f}E hold profiles, "
        "inside the decoded area {:.2f}..{:.2f}N, {:.2f}..{:.2f}E): a wider --area-deg holds no more of it there; "
        "use forecast files of a wider area, or --profile-only (the site's profile everywhere)",
        d.lat_lo_deg, d.lat_hi_deg, d.lon_lo_deg, d.lon_hi_deg, lat_lo, lat_hi, lon_lo, lon_hi);
}

std::string AtmosphereSource::widen_area_advice() const {
    if (!m_decoded) return {};
    const auto& [lat_lo, lat_hi, lon_lo, lon_hi, dlat, dlon] = *m_decoded;
    if (m_decoded_data.any && !m_decoded_data.reaches_edge()) return grid_ends_advice();
    // Twice the half-width, within the flag's range: a flight that reached the edge of A degrees
    // needs more than A; 2A is one step that usually holds it without decoding the globe.
    const double wider = std::min(30.0, 2.0 * m_area_used.half_width_deg);
    if (wider <= m_area_used.half_width_deg)
        return fmt::format(
            "the flight reached the edge of the decoded area ({:.2f}..{:.2f}N, {:.2f}..{:.2f}E, "
            "--area-deg {:g}, the widest): use --profile-only, the site's profile everywhere",
            lat_lo, lat_hi, lon_lo, lon_hi, m_area_used.half_width_deg);
    return fmt::format(
        "the flight reached the edge of the decoded area ({:.2f}..{:.2f}N, {:.2f}..{:.2f}E, "
        "--area-deg {:g} around the site): widen it, e.g. --area-deg {:g}",
        lat_lo, lat_hi, lon_lo, lon_hi, m_area_used.half_width_deg, wider);
}

}  // namespace bdisp::tools
