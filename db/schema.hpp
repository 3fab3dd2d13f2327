#pragma once
// The catalog's schema as a list of forward migrations. Step N takes a catalog from
// user_version N-1 to N inside one transaction, so a killed migration leaves the old version.
// v2: error_models, acf, covariances, error_summaries, error_profiles (docs/stats.md).
// v3: temporal_models, temporal_acf (docs/stats.md). v4: sources.notes, what was not stored and why.
// v5: sources.quick_hash. v6: site_value_sets (one row per file and key; site_values a view of it).
// v7: covariances as a lower triangle, no matrix for a retired row.

#include <cstdint>
#include <string>
#include <vector>

namespace bdisp::db {

class Database;

/// PRAGMA application_id of every bdisp catalog: "BDIS" in ASCII.
inline constexpr std::int32_t catalog_application_id = 0x42444953;

struct Migration {
    int version;      ///< user_version after this step (1, 2, ...)
    std::string sql;  ///< statements run in the step's transaction
};

/// Every step, in order; migrations().back().version is the newest schema this build knows.
const std::vector<Migration>& migrations();

/// The newest schema version this build knows.
int latest_schema_version();

/// Applies every step above the catalog's user_version, each in its own transaction (BEGIN
/// IMMEDIATE, so two processes racing to migrate do it once). Returns the number applied.
int migrate(Database& db);

}  // namespace bdisp::db
