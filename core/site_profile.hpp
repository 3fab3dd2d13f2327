#pragma once
// The profile vocabulary shared by ingest, db, stats and model (in core, so that none of them
// depends on another for it): the vertical profile of one forecast or analysis at the launch site,
// as the ingest stage assembles it, the catalog stores it and stats and model read it.

#include "core/datetime.hpp"

#include <string>
#include <vector>

namespace bdisp {

enum class ProfileKind { analysis, forecast };

inline const char* to_string(ProfileKind k) noexcept { return k == ProfileKind::analysis ? "an" : "fc"; }

/// What identifies a profile: kind, base (reference) time, step and ensemble member.
/// Analyses have step 0. Control forecasts (cf) are forecasts; perturbed members keep their number.
struct ProfileKey {
    ProfileKind kind = ProfileKind::analysis;
    UtcSeconds base_time = 0;
    double step_h = 0.0;       ///< forecast step in hours (any GRIB step unit converted)
    long ensemble_number = 0;  ///< GRIB `number`; 0 for deterministic and control forecasts

    UtcSeconds valid_time() const noexcept {
        return base_time + static_cast<UtcSeconds>(step_h * 3600.0 + (step_h >= 0 ? 0.5 : -0.5));
    }
    friend bool operator==(const ProfileKey&, const ProfileKey&) = default;
    friend auto operator<=>(const ProfileKey&, const ProfileKey&) = default;
};

/// One level of a site profile, SI units.
struct ProfileLevel {
    double pressure_pa = 0.0;
    double altitude_m = 0.0;  ///< geometric altitude above mean sea level
    double u_m_s = 0.0;       ///< eastward wind
    double v_m_s = 0.0;       ///< northward wind
    double temperature_k = 0.0;
};

/// A vertical profile at the site, levels sorted by increasing altitude (decreasing pressure).
struct SiteProfile {
    ProfileKey key;
    std::string level_type;  ///< "isobaric" or "hybrid"
    std::vector<ProfileLevel> levels;
};

}  // namespace bdisp
