#pragma once
// Reading atmosphere profiles from CSV for `bdisp predict` (docs/model.md, "Profile files").

#include "core/site_profile.hpp"
#include "model/atmosphere_field.hpp"

#include <filesystem>
#include <vector>

namespace bdisp::model {

/// A wind profile CSV with header columns altitude_m,u_m_s,v_m_s (any order, others ignored).
/// Throws DataError naming the file, line and column.
WindProfile read_wind_profile_csv(const std::filesystem::path& path);

/// Site profiles from a CSV with columns altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s and an
/// optional valid_utc (ISO 8601, UTC; valid_time in older files): one profile per distinct valid time (all rows one
/// profile when the column is absent). Throws DataError naming the file, line and column.
std::vector<SiteProfile> read_site_profiles_csv(const std::filesystem::path& path);

}  // namespace bdisp::model
