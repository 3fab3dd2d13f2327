#pragma once
// The atmosphere options shared by `bdisp predict` and `bdisp montecarlo`: forecast GRIB files,
// a site-profile CSV, or the US Standard Atmosphere with a wind profile.

#include "core/datetime.hpp"
#include "forecast/forecast_profiles.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"

#include <CLI/CLI.hpp>

#include <array>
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
/// How those options say to decode: null workers with --no-isolation, else a pool.
forecast::ForecastDecoding forecast_decoding(double timeout_s, bool no_isolation);

class AtmosphereSource {
public:
    /// Declares --forecast, --base, --profile-only, --area-deg, --area-spacing-deg, --profile,
    /// --standard-atmosphere, --wind-profile, --decode-timeout, --no-isolation.
    void add_options(CLI::App& app);
    /// Checks the combination; throws UsageError.
    void validate();
    /// Builds the field for a launch of `balloon` at `launch`; says on stderr which forecast run
    /// is used, prefixed by `command`. Throws DataError.
    std::unique_ptr<model::AtmosphereField> build(const model::Balloon& balloon, UtcSeconds launch,
                                                  const std::string& command) const;
    /// A short description for outputs ("forecast run 2007-02-23T12:00:00Z", "standard atmosphere").
    const std::string& description() const noexcept { return m_description; }
    /// After build() on an interpolated forecast: when a flight stopped at (lat, lon) within one
    /// lattice spacing of the decoded area's edge (or outside it), the sentence that says how to
    /// widen it with --area-deg; else "". The lattice spans --area-deg around the launch site.
    std::string widen_area_hint(double lat_deg, double lon_deg) const;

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
    mutable std::string m_description;
    /// The decoded lattice's extent (lat_lo, lat_hi, lon_lo, lon_hi, degrees) and spacing (degrees
    /// of latitude, of longitude) once an interpolated forecast is built.
    mutable std::optional<std::array<double, 6>> m_decoded;
};

}  // namespace bdisp::tools
