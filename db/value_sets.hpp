#pragma once
// A file's values at the site grouped by profile key, as the catalog stores them (one
// site_value_sets row per file and key, docs/catalog.md "Values at the site"), and the order in
// which the values of one key are handed to the profile assembler. Pure functions: the ingest's
// worker threads prepare each file's sets (and the profile of a key no other file holds) so that
// the one writer only writes.

#include "core/field_value.hpp"
#include "db/catalog.hpp"

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bdisp::db {

/// The values of one key, one per (level type, level, variable), in the assembler's order: sorted by
/// level type (its text), level, variable, file path and message number, the first of each field
/// kept. Throws DataError naming both files and messages when a later value of a field disagrees
/// with the first (value_tolerance_frac).
std::vector<FieldValue> canonical_values(const ProfileKey& key, std::vector<FieldValue> values);

/// The value_list column of one set: a JSON array of [level_type, level, variable, value,
/// message_index, pv_id or null], doubles in the shortest text that reads back to the same bits.
/// `pv_ids[i]` is the pv_arrays id of values[i] (0: none; empty vector: no value has one). Throws
/// DataError for a variable that is not a plain name.
std::string encode_value_list(const std::vector<FieldValue>& values, const std::vector<std::int64_t>& pv_ids = {});

/// One value of a value_list; pv_id 0 when null.
struct StoredValue {
    LevelType level_type = LevelType::isobaric;
    double level = 0.0;
    std::string variable;
    double value = 0.0;
    long message_index = 0;
    std::int64_t pv_id = 0;
};

/// The values of a value_list column (as encode_value_list writes it, or as SQLite's JSON
/// functions wrote it in the migration to schema v6). Throws DataError naming `what` when the text
/// is not such a list.
std::vector<StoredValue> decode_value_list(std::string_view text, const std::string& what);

/// What one file brings for one key, prepared before the writer takes it.
struct KeyValueSet {
    ProfileKey key;
    std::vector<FieldValue> values;  ///< the file's values of the key, in the file's order; file = its path
    std::string value_list;          ///< encode_value_list(values) when no value has a PV array, else empty
    /// The assembler's answer for these values alone (what the catalog gives when no other file
    /// holds the key); empty when not prepared, or when the values disagree or the assembler threw
    /// (the writer then finds the same error itself).
    std::optional<AssembledProfile> alone;
};

/// Groups `decoded.values` by key (in key order) and, with an assembler, assembles each key's
/// values alone. `path` is the file's path as its sources row holds it.
std::vector<KeyValueSet> prepare_value_sets(const std::string& path, const DecodedFile& decoded,
                                            const ProfileAssembler* assemble);

namespace detail {
/// "fc 2007-01-01T00:00Z +6 h" (and " member N"), for messages.
std::string describe_key(const ProfileKey& k);
/// "t at 50000 Pa", "t at model level 137", "lnsp at the surface", for messages.
std::string describe_field(LevelType lt, double level, const std::string& variable);
}  // namespace detail

}  // namespace bdisp::db
