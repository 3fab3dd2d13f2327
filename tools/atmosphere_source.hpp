#pragma once
// The atmosphere options shared by `bdisp predict` and `bdisp montecarlo`: forecast GRIB files,
// a site-profile CSV, or the US Standard Atmosphere with a wind profile.

#include "core/datetime.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"
#include "forecast/forecast_profiles.hpp"

#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

namespace bdisp::tools {

class AtmosphereSource {
public:
    /// Declares --forecast, --base, --profile-only, --area-deg, --area-spacing-deg, --profile,
    /// --standard-atmosphere, --wind-profile.
    void add_options(CLI::App& app);
    /// Checks the combination; throws UsageError.
    void validate();
    /// Builds the field for a launch of `balloon` at `launch`; says on stderr which forecast run
    /// is used, prefixed by `command`. Throws DataError.
    std::unique_ptr<model::AtmosphereField> build(const model::Balloon& balloon, UtcSeconds launch,
                                                  const std::string& command) const;
    /// A short description for outputs ("forecast run 2007-02-23T12:00:00Z", "standard atmosphere").
    const std::string& description() const noexcept { return m_description; }

private:
    std::vector<std::string> m_forecast;
    std::string m_base;
    UtcSeconds m_base_s = 0;
    bool m_profile_only = false;
    forecast::ForecastArea m_area;
    std::string m_profile;
    bool m_standard = false;
    std::string m_wind_profile;
    mutable std::string m_description;
};

}  // namespace bdisp::tools
