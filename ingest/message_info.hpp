#pragma once
// The metadata of one GRIB message that decides whether and where it enters a site profile.

#include "core/field_value.hpp"
#include "ingest/codes.hpp"

#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

namespace bdisp::ingest {

/// Options of the message selection.
struct SelectOptions {
    /// Let forecasts at step 0 stand in for analyses (archives without an analysis stream).
    /// They are then emitted as analyses (kind an, step 0), not as forecasts.
    bool analysis_from_step0 = false;
};

/// Where a wanted message goes: its profile key, level and variable (value still to be read).
struct MessageSlot {
    ProfileKey key;
    LevelType level_type = LevelType::isobaric;
    double level = 0.0;     ///< Pa for isobaric, model level number for hybrid, 0 for surface
    std::string variable;   ///< see FieldValue::variable
    std::string grid_type;  ///< ecCodes gridType
};

/// Result of classifying one message: either a slot, or the reason it is skipped.
struct Classification {
    std::optional<MessageSlot> slot;
    std::string skip_reason;  ///< e.g. "shortName r", "typeOfLevel heightAboveGround"; empty if wanted
};

/// The ecCodes concepts shortName, typeOfLevel and gridType are slow to evaluate (a scan of the
/// parameter tables: ~0.5 ms a message, more than reading the message). They are functions of a
/// few coded keys (edition, centre, tables, parameter numbers, level type and value, templates),
/// so this cache evaluates them once per distinct set of those keys. Thread-safe.
class ConceptCache {
public:
    struct Concepts {
        std::string short_name, type_of_level, grid_type;
    };
    /// The concepts of this message, evaluated by ecCodes on the first message of its kind.
    Concepts get(codes_handle* h, const std::string& file, long index);
    std::size_t size() const;

private:
    mutable std::mutex m_mutex;
    std::unordered_map<std::string, Concepts> m_map;
};

/// Reads the keys of message `index` of `file` and decides whether it is wanted: upper-air u, v,
/// t, z or gh on pressure levels (isobaricInhPa, isobaricInPa; level converted to Pa); t, u, v, q
/// on hybrid levels; lnsp and geopotential z on hybrid level 1 or the surface (both stored as
/// LevelType::surface, level 0). dataType an -> analysis (step must be 0), fc and cf -> forecast,
/// pf -> forecast; `number` is kept (0 for cf and when absent), so members never mix.
/// Step in any unit -> hours. Keys are read lazily so that
/// unwanted messages cost little. Throws DataError for a wanted field in spherical harmonics
/// (with the hint to retrieve on a grid) and GribError when a key cannot be read.
/// `cache` (optional) speeds up the concept keys; the result is the same with or without it.
Classification classify_message(codes_handle* h, const SelectOptions& options, const std::string& file, long index,
                                ConceptCache* cache = nullptr);

/// The forecast step of a message in hours, whatever its stepUnits (minutes, seconds, days...).
double read_step_h(codes_handle* h, const std::string& file, long index);

namespace detail {
/// Typed key readers that name file, message and key on failure.
std::string get_string(codes_handle* h, const char* key, const std::string& file, long index);
long get_long(codes_handle* h, const char* key, const std::string& file, long index);
double get_double(codes_handle* h, const char* key, const std::string& file, long index);
/// True when the key exists and is not "missing".
bool has_key(codes_handle* h, const char* key);
}  // namespace detail

}  // namespace bdisp::ingest
