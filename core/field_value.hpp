#pragma once
// What one GRIB message contributes at the site: a single interpolated value. Profiles are
// assembled from the union of these across files and in any order (ingest/profile_assembler),
// and the catalog keeps them so that a later file can complete a profile.

#include "core/site_profile.hpp"

#include <fmt/format.h>

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bdisp {

enum class LevelType { isobaric, hybrid, surface };

inline const char* to_string(LevelType t) noexcept {
    switch (t) {
        case LevelType::isobaric:
            return "isobaric";
        case LevelType::hybrid:
            return "hybrid";
        case LevelType::surface:
            return "surface";
    }
    return "?";
}

/// Inverse of to_string(LevelType); nullopt for any other text.
inline std::optional<LevelType> parse_level_type(std::string_view text) noexcept {
    if (text == "isobaric") return LevelType::isobaric;
    if (text == "hybrid") return LevelType::hybrid;
    if (text == "surface") return LevelType::surface;
    return std::nullopt;
}

/// A level for messages: "500 hPa", "10 Pa" (below 1 hPa, where hPa would need decimals),
/// "model level 137", "surface". `level` as FieldValue::level.
inline std::string level_text(LevelType type, double level) {
    switch (type) {
        case LevelType::isobaric:
            return level < 100.0 ? fmt::format("{:g} Pa", level) : fmt::format("{:g} hPa", level / 100.0);
        case LevelType::hybrid:
            return fmt::format("model level {:g}", level);
        case LevelType::surface:
            return "surface";
    }
    return "?";
}

/// One message's value at the site, in SI units.
struct FieldValue {
    ProfileKey key;
    LevelType level_type = LevelType::isobaric;
    /// isobaric: the level's pressure in Pa (isobaricInhPa and isobaricInPa both converted);
    /// hybrid: the model level number; surface: 0.
    double level = 0.0;
    /// "u", "v", "t", "z" (geopotential, m2/s2), "gh" (geopotential height, gpm), "q" (kg/kg),
    /// "lnsp" (ln of surface pressure in Pa, model-level archives).
    std::string variable;
    double value = 0.0;
    long message_index = 0;  ///< 1-based message number in its file, for messages
    std::string file;        ///< path of the file the message came from (may be empty), for messages
    /// Hybrid-level messages: the PV array (a coefficients in Pa, then b), shared by the messages
    /// of one file that have the same PV; null otherwise.
    std::shared_ptr<const std::vector<double>> pv;
};

}  // namespace bdisp
