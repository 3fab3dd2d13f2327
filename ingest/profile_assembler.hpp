#pragma once
// Assembling the site profile of one ProfileKey from the values of its messages, gathered from
// any number of files in any order. Pure: no I/O.

#include "core/field_value.hpp"
#include "core/site_profile.hpp"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::ingest {

struct AssembleOptions {
    /// A profile needs at least this many levels.
    std::size_t min_levels = 2;
};

/// Either the profile or what is missing for it.
struct AssemblyResult {
    std::optional<SiteProfile> profile;
    /// What is missing, one item per variable, e.g. "z or gh at 500 hPa", "q at model levels 2-4",
    /// "lnsp (surface)"; empty when the profile is complete.
    std::vector<std::string> missing;
    bool complete() const noexcept { return profile.has_value(); }
    /// The missing items joined with "; ".
    std::string missing_text() const;
};

/// The values grouped by their profile key (order within a group kept).
std::map<ProfileKey, std::vector<FieldValue>> group_by_key(const std::vector<FieldValue>& values);

/// Builds the profile of `key` from `values` (all must have this key; any order; duplicates of
/// the same message allowed). Two families of levels are considered:
/// - isobaric: every pressure level seen needs u, v, t and z (or gh); altitude from
///   H = z/g0 (or gh) by h = R H/(R - H);
/// - hybrid: t, u, v, q on every model level from the highest seen down to NLEV (from the PV
///   coefficients), plus lnsp and the surface geopotential z; pressures and geopotential from
///   integrate_hybrid_column.
/// When both are complete the hybrid profile (denser) is returned. Levels are sorted by increasing
/// altitude. Throws DataError when two values for the same (level type, level, variable) differ,
/// naming both messages, or when the PV arrays of the hybrid values differ.
AssemblyResult assemble_profile(const ProfileKey& key, const std::vector<FieldValue>& values,
                                const AssembleOptions& options = {});

}  // namespace bdisp::ingest
