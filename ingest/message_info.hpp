#pragma once
// The metadata of one GRIB message that decides whether and where it enters a site profile.

#include "core/field_value.hpp"
#include "ingest/codes.hpp"
#include "ingest/grib_scan.hpp"

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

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

/// The keys classify_message read of one message, in the order it needed them (the keys after a
/// skip are not read: unset). What a message of the same kind (MessageKinds) is classified from.
struct MessageKeys {
    std::optional<ConceptCache::Concepts> concepts;
    std::optional<long> edition;
    std::optional<double> isobaric_level_pa;  ///< isobaric levels: the level in Pa (level-dependent)
    std::optional<long> hybrid_level;         ///< model levels: `level` (level-dependent)
    std::optional<bool> has_data_type;
    std::optional<std::string> data_type;
    std::optional<double> step_h;
    std::optional<long> number;  ///< `number`, 0 when the key is absent
    std::optional<long> data_date, data_time;
    /// False when the type of level in `concepts` may be another one's of the same kind: GRIB2
    /// pressure levels are isobaricInhPa or isobaricInPa by their value (a skip reason names it).
    bool exact_type_of_level = true;
};

/// (CodedLevel, ingest/grib_scan.hpp: the level of a message as its bytes code it.)

/// The kind of a message: every byte that the keys classify_message reads depend on, but its
/// level (GRIB2: discipline, edition, sections 1-4; GRIB1: edition, PDS, GDS and the BDS flags),
/// so that messages of one kind differ in their level alone (a column of 137 model levels is one
/// kind). The level octets are left out (CodedLevel::masked) where grib2_kind_level and
/// grib1_kind_level allow (ingest/grib_scan.hpp: one-surface pressure and model levels);
/// GRIB1's decimal scale factor (PDS octets 27-28) is left out too. From the bytes alone
/// (no ecCodes); `bytes` from "GRIB" to at least the end of section 4 (GRIB1: the BDS's first 11
/// octets). nullopt for bytes it cannot walk.
struct MessageKind {
    std::string key;
    CodedLevel level;
};
std::optional<MessageKind> message_kind(const std::vector<unsigned char>& bytes);

/// Reads the keys of message `index` of `file` and decides whether it is wanted: upper-air u, v,
/// t, z or gh on pressure levels (isobaricInhPa, isobaricInPa; level converted to Pa); t, u, v, q
/// on hybrid levels; lnsp and geopotential z on hybrid level 1 or the surface (both stored as
/// LevelType::surface, level 0). dataType an -> analysis (step must be 0), fc and cf -> forecast,
/// pf -> forecast; `number` is kept (0 for cf and when absent), so members never mix.
/// Step in any unit -> hours. Keys are read lazily so that
/// unwanted messages cost little. Throws DataError for a wanted field in spherical harmonics
/// (with the hint to retrieve on a grid) and GribError when a key cannot be read.
/// `cache` (optional) speeds up the concept keys; the result is the same with or without it.
/// `read` (optional) gets the keys it read.
Classification classify_message(codes_handle* h, const SelectOptions& options, const std::string& file, long index,
                                ConceptCache* cache = nullptr, MessageKeys* read = nullptr);

/// The same decision on keys already read (`keys`: those of another message of the same kind,
/// message_kind; the level from this message's `level`): the classification classify_message gives a message with these
/// keys, or nullopt when the decision needs a key that `keys` does not hold. Throws as classify_message (spherical
/// harmonics, a bad date).
std::optional<Classification> classify_keys(const MessageKeys& keys, const CodedLevel& level,
                                            const SelectOptions& options, const std::string& file, long index);

/// What ecCodes said of each kind of message in an archive (HeaderTemplate::key, ingest/grib_scan.hpp:
/// the header bytes but the date, time, step, packing and, on one-surface pressure levels, the
/// level): the keys classify_message read of the first message of the kind, with the date, time,
/// step and level of each message from its bytes (a column of pressure levels is one kind). A kind
/// is kept only when the keys ecCodes read of the message that taught it hold the date, time and
/// step header_template decoded (or none of them), and never for model levels (their PV array is
/// read from the message). Thread-safe.
class TemplateCache {
public:
    /// The keys of a message of template `t` (its date, time and step the template's), or nullopt
    /// when the kind has not been learnt. Classify them with classify_keys and the template's level
    /// (HeaderTemplate::level).
    std::optional<MessageKeys> find(const HeaderTemplate& t) const;
    /// Keeps what classify_message read (`keys`) of a message of template `t`, when they agree.
    void learn(const HeaderTemplate& t, const MessageKeys& keys);
    std::size_t size() const;

private:
    mutable std::mutex m_mutex;
    std::unordered_map<std::string, MessageKeys> m_map;
};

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
