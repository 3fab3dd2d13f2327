#pragma once
// The atmosphere options shared by `bdisp predict` and `bdisp montecarlo`: forecast GRIB files,
// a site-profile CSV, or the US Standard Atmosphere with a wind profile.

#include "core/datetime.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"

#include <CLI/CLI.hpp>

#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::tools {

/// The --decode-timeout and --no-isolation options of the commands that decode GRIB files (ingest,
/// and predict, disperse, montecarlo, plot, window for --forecast): each file is decoded in a
/// supervised worker process (docs/robustness.md). `what_fails`: "the file" (ingest goes on with
/// the next one), "the command".
void add_isolation_options(CLI::App& app, double& timeout_s, bool& no_isolation, const std::string& what_fails);
/// How those options say to decode: null workers with --no-isolation, else a pool; one first pass over the
/// files' headers for every decode of the command (forecast::ForecastDecoding::scans).
forecast::ForecastDecoding forecast_decoding(double timeout_s, bool no_isolation, long member = 0);

/// --member: the ensemble member flown (forecast::ForecastDecoding::member).
void add_member_option(CLI::App& app, long& member);

/// --fill-top: profiles that stop below the flight continued above their top with the blended US
/// Standard Atmosphere 1976 (model::extend_profile_up_standard, docs/model.md 3.2), said once on
/// stderr; without it, the lowest top seen, to name it when a flight stops there. Shared by the
/// atmosphere options of predict, disperse, montecarlo, plot and by window's own decode.
class TopFill {
public:
    /// Declares --fill-top on `app`.
    void add_option(CLI::App& app);
    bool enabled() const noexcept { return m_mode == "standard"; }
    /// Records the lowest top of `profiles`; with --fill-top standard continues each of them above
    /// its top and, the first time, says so prefixed by `command` and appends it to `description`.
    void apply(std::vector<SiteProfile>& profiles, const std::string& command, std::string& description) const;
    /// apply() to every point of a lattice, with one sentence for all of them (the range of their tops).
    void apply(forecast::ForecastLattice& lattice, const std::string& command, std::string& description) const;
    /// When a flight stopped at `altitude_m` at (or above, or less than `below_m` below) the lowest
    /// top recorded without --fill-top, the sentence naming the top and --fill-top standard; else "".
    std::string hint(double altitude_m, double below_m = 1.0) const;

private:
    std::string m_mode;            ///< "" (a flight above the top stops with an error) or "standard"
    mutable double m_top_m = NAN;  ///< the lowest top of the profiles seen (before any filling)
    mutable bool m_said = false;
};

class AtmosphereSource {
public:
    /// Declares --forecast, --base, --profile-only, --area-deg, --area-spacing-deg, --profile,
    /// --standard-atmosphere, --wind-profile, --decode-timeout, --no-isolation, --member.
    void add_options(CLI::App& app);
    /// Checks the combination; throws UsageError.
    void validate();
    /// Builds the field for a launch of `balloon` at `launch`; says on stderr which forecast run
    /// is used, prefixed by `command`, and with `progress` shows the files decoded so far
    /// (tools/progress.hpp). Throws DataError.
    std::unique_ptr<model::AtmosphereField> build(const model::Balloon& balloon, UtcSeconds launch,
                                                  const std::string& command, bool progress = false) const;
    /// The flight drifts this long at float after its ascent (montecarlo --float-hours): without --area-deg,
    /// the reach a wide grid is decoded over is the fastest wind times the ascent's duration plus this.
    void set_float_duration_s(double s) noexcept { m_float_duration_s = s; }
    /// A short description for outputs ("forecast run 2007-02-23T12:00:00Z", "standard atmosphere").
    const std::string& description() const noexcept { return m_description; }
    /// Whether --forecast was given (the run, hence the lead of a launch, is then known after build()).
    bool has_forecast() const noexcept { return !m_forecast.empty(); }
    /// After build() on --forecast: the base time of the run used (--base, or the latest before the launch).
    std::optional<UtcSeconds> base_time_used() const noexcept { return m_base_used; }
    /// After build() on an interpolated forecast: when a flight stopped at (lat, lon) within one
    /// lattice spacing of the edge of the decoded points with a profile (or outside them), the sentence
    /// that says how to widen the area with --area-deg, or, where the forecast files' grid ends inside
    /// the decoded area on every side, that a wider one holds no more; else "". The lattice spans
    /// --area-deg around the launch site.
    std::string widen_area_hint(double lat_deg, double lon_deg) const;
    /// The same sentence for a flight known to have left the decoded area (a Monte Carlo run that
    /// stopped with "leaves the forecast area"): "" without an interpolated forecast.
    std::string widen_area_advice() const;
    /// After build() on --forecast or --profile: when a flight stopped at `altitude_m` at (or above, or
    /// less than `below_m` below) the profiles' top without --fill-top, the sentence naming the top and
    /// --fill-top standard; else "" (TopFill::hint).
    std::string fill_top_hint(double altitude_m, double below_m = 1.0) const {
        return m_top_fill.hint(altitude_m, below_m);
    }

private:
    std::vector<std::string> m_forecast;
    std::string m_base;
    UtcSeconds m_base_s = 0;
    bool m_profile_only = false;
    forecast::ForecastArea m_area;
    std::string m_profile;
    bool m_standard = false;
    std::string m_wind_profile;
    double m_decode_timeout_s = 60.0;
    bool m_no_isolation = false;
    long m_member = 0;
    std::string member_text() const { return m_member != 0 ? ", member " + std::to_string(m_member) : ""; }
    mutable std::string m_description;
    mutable std::optional<UtcSeconds> m_base_used;
    /// The decoded lattice's extent (lat_lo, lat_hi, lon_lo, lon_hi, degrees) and spacing (degrees
    /// of latitude, of longitude) once an interpolated forecast is built.
    mutable std::optional<std::array<double, 6>> m_decoded;
    /// The points of that lattice with a profile (forecast::lattice_data).
    mutable forecast::LatticeData m_decoded_data;
    /// The sentence for a flight at the edge of the forecast files' grid inside the decoded area.
    std::string grid_ends_advice() const;
    /// build() on --forecast: the files decoded (`decoding` as the flags say).
    std::unique_ptr<model::AtmosphereField> build_forecast(const model::Balloon& balloon, UtcSeconds launch,
                                                           const std::string& command, bool progress,
                                                           const std::vector<std::filesystem::path>& paths,
                                                           forecast::ForecastDecoding decoding) const;
    /// build() without --forecast: --profile, or the standard atmosphere.
    std::unique_ptr<model::AtmosphereField> build_other(const model::Balloon& balloon,
                                                        const std::string& command) const;
    TopFill m_top_fill;
    double m_float_duration_s = 0.0;
    /// --area-deg and --area-spacing-deg, to know whether they were given.
    CLI::Option* m_area_option = nullptr;
    CLI::Option* m_spacing_option = nullptr;
    /// The area decoded (m_area, or the flight's area when --area-deg is not given).
    mutable forecast::ForecastArea m_area_used;
};

/// The half-width, degrees of latitude, of a forecast area that holds a flight whose fastest wind
/// is `max_wind_m_s` for `flight_s` seconds: the radius max wind x flight time, one lattice spacing
/// beyond it, rounded up to a multiple of the spacing, at least `floor_deg`, at most 30 degrees
/// (docs/cli.md, Forecast area).
double flight_area_half_width_deg(double max_wind_m_s, double flight_s, double spacing_deg, double floor_deg);

}  // namespace bdisp::tools
