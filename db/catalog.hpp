#pragma once
// The bdisp catalog: one SQLite file holding sites, ingested sources, their values at the site,
// the profiles assembled from them, and the runs that wrote them (docs/catalog.md).

#include "core/datetime.hpp"
#include "core/field_value.hpp"
#include "core/site_profile.hpp"
#include "db/database.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::db {

class Transaction;
struct KeyValueSet;  // db/value_sets.hpp

struct Site {
    std::int64_t id = 0;
    std::string name;
    double lat_deg = 0.0;
    double lon_deg = 0.0;
};

/// What identifies the bytes and the decoding of one file.
struct SourceFile {
    std::string path;  ///< absolute, lexically normal
    std::int64_t size_bytes = 0;
    UtcSeconds mtime = 0;
    std::string content_hash;    ///< file_content_hash()
    std::string decode_options;  ///< e.g. "interp=bilinear analysis_from_step0=0"
    std::string quick_hash;      ///< file_quick_hash() (schema v5); empty: not known (rows of older runs)
};

/// A sources row.
struct SourceRecord {
    std::int64_t id = 0;
    SourceFile file;
    std::string status;  ///< "ok" or "failed"
    long n_messages = 0;
    long n_used = 0;
    long n_skipped = 0;
    std::string error_text;
    UtcSeconds ingested_at = 0;
    /// What the file holds that is not stored, one sentence each (DecodedFile::notes); empty for a
    /// failed file.
    std::vector<std::string> notes;
};

/// What the decoder made of one file.
struct DecodedFile {
    std::vector<FieldValue> values;
    long n_messages = 0;  ///< messages in the file
    long n_skipped = 0;   ///< messages that are not used
    /// What the file holds that is not stored, one sentence each without a line break (e.g. "F,
    /// message 3, t at 1 Pa, is not stored: its bitmap marks every grid point around the site
    /// missing"); kept in the sources row (schema v4).
    std::vector<std::string> notes;
    /// file_content_hash() of the file when the decoder read every byte of it anyway (it is then
    /// free), else empty: the ingest stores it, or hashes nothing (docs/catalog.md, "Unchanged files").
    std::string content_hash;
};

/// The assembler's answer for one key: a complete profile, or what is missing.
struct AssembledProfile {
    std::optional<SiteProfile> profile;
    std::string missing;  ///< when !profile: e.g. "z at 50000 Pa"
};

/// Builds the profile of `key` from every value the catalog holds for it (all sources, one value
/// per (level type, level, variable), sorted by level type, level, variable). May throw DataError.
using ProfileAssembler = std::function<AssembledProfile(const ProfileKey& key, const std::vector<FieldValue>& values)>;

struct IncompleteProfile {
    ProfileKey key;
    std::string missing;
};

/// What ingesting one file changed.
struct FileIngestResult {
    bool replaced = false;                      ///< the path had been ingested before (other content or options)
    long n_values = 0;                          ///< values stored for this file
    long n_keys = 0;                            ///< profile keys re-assembled (this file's, and its old version's)
    long n_complete = 0;                        ///< of those, complete and stored
    long n_removed = 0;                         ///< of those, with no value left (profile and record deleted)
    std::vector<IncompleteProfile> incomplete;  ///< of those, incomplete (kept aside)
    std::vector<ProfileKey> complete_keys;      ///< the n_complete keys
    std::vector<ProfileKey> removed_keys;       ///< the n_removed keys
};

/// Which profiles to read. Times filter the valid time, inclusive.
struct ProfileQuery {
    std::string site;
    std::optional<ProfileKind> kind{};
    std::optional<double> step_h{};
    std::optional<UtcSeconds> valid_from{};
    std::optional<UtcSeconds> valid_to{};
    std::vector<int> months{};  ///< months 1..12 of the valid time; empty: all
    std::optional<long> ensemble_number{};
};

struct RunInfo {
    std::string tool_version;
    std::string command;
    std::string options_json;
    std::string inputs_json;
    UtcSeconds started_at = 0;
};

/// Two values of the same field from different messages agree when
/// |a - b| <= value_tolerance_frac * max(|a|, |b|, 1); otherwise the file that brings the second
/// one fails. 1e-6 is far below any GRIB packing step of the same field and far above rounding.
inline constexpr double value_tolerance_frac = 1e-6;

class Catalog {
public:
    /// Opens (OpenMode::create: creates) the catalog at `path` and brings its schema up to date
    /// (writable modes). Throws DbError with one clear sentence when the file is not a catalog
    /// (not SQLite, or another application's database), is of a newer schema, or is read-only
    /// while a writable mode was asked for.
    Catalog(const std::filesystem::path& path, OpenMode mode);
    ~Catalog();
    Catalog(const Catalog&) = delete;
    Catalog& operator=(const Catalog&) = delete;

    /// The schema version of the file (PRAGMA user_version).
    int schema_version();

    /// The site `name`, created at (lat_deg, lon_deg) on first use. Throws DataError when it exists
    /// with another position (more than 1e-9 degrees apart). lat -90..90, lon -360..360.
    Site ensure_site(const std::string& name, double lat_deg, double lon_deg);
    /// The site `name`, if it exists.
    std::optional<Site> find_site(const std::string& name);
    /// Like find_site, but throws DataError naming the catalog and the known sites.
    Site require_site(const std::string& name);

    /// The sources of a site by path.
    std::map<std::string, SourceRecord> sources(std::int64_t site_id);

    /// Ingests one decoded file in ONE transaction: deletes what an earlier version of the path
    /// gave, inserts `decoded.values`, re-assembles every profile key touched (old and new) from the
    /// union of the values of all sources, stores complete profiles, keeps incomplete ones aside
    /// with what is missing, and writes the sources row (status ok). On any failure (two values of
    /// one field that disagree, an assembler error, SQLite) nothing is changed and the error is
    /// thrown: record it with record_failed().
    FileIngestResult ingest_file(const Site& site, const SourceFile& file, const DecodedFile& decoded,
                                 const ProfileAssembler& assemble, std::optional<std::int64_t> run_id);
    /// The same with the file's values already grouped by key (db::prepare_value_sets of the same
    /// path and `decoded`, made off the writer's thread): a key no other file holds takes the
    /// profile prepared with it, without reading its values back.
    FileIngestResult ingest_file(const Site& site, const SourceFile& file, const DecodedFile& decoded,
                                 const std::vector<KeyValueSet>& sets, const ProfileAssembler& assemble,
                                 std::optional<std::int64_t> run_id);

    /// Opens a batch: until commit_batch(), ingest_file, record_failed and refresh_source_identity
    /// each write inside one transaction (BEGIN IMMEDIATE now), every file in a savepoint of its own,
    /// so a file that fails leaves the others of the batch and a killed process leaves every file of
    /// the batch out. No-op when a batch is open.
    void begin_batch();
    /// Commits the open batch (no-op without one). Throws DbError; the batch is then rolled back.
    void commit_batch();
    bool in_batch() const noexcept { return m_batch != nullptr; }

    /// Records a file that failed: its sources row gets status failed and the error text. What an
    /// earlier, successful version of the path gave stays (nothing already in the catalog is lost)
    /// until the file ingests successfully.
    void record_failed(const Site& site, const SourceFile& file, long n_messages, const std::string& error_text,
                       std::optional<std::int64_t> run_id);

    /// Stores the modification time and quick identity of a file found unchanged by its content
    /// hash (touched, or copied with its bytes), so that the next run knows it without reading it
    /// whole; nothing else changes. One transaction.
    void refresh_source_identity(const Site& site, const SourceFile& file);

    /// A runs row; returns its id.
    std::int64_t begin_run(const RunInfo& run);
    void end_run(std::int64_t run_id, UtcSeconds ended_at, int exit_code, const std::string& summary_json);

    /// The profiles matching `query`, ordered by kind (an first), base time, step, member.
    /// Throws DataError when the site does not exist.
    std::vector<SiteProfile> profiles(const ProfileQuery& query);
    /// The same, one at a time (memory does not grow with the catalog).
    void for_each_profile(const ProfileQuery& query, const std::function<void(const SiteProfile&)>& fn);

    /// The model level numbers of the temperature values stored for a hybrid profile's key,
    /// bottom-up (the highest number, nearest the ground, first): the GRIB levels of its levels
    /// when their counts agree.
    std::vector<double> model_level_numbers(std::int64_t site_id, const ProfileKey& key);

    /// The keys kept aside as incomplete, with what is missing.
    std::vector<IncompleteProfile> incomplete_profiles(std::int64_t site_id);
    /// Number of stored profiles of a site.
    long long count_profiles(std::int64_t site_id);

    Database& database() noexcept { return m_db; }

    struct Writer;  ///< the writes' prepared statements (db/catalog.cpp)

private:
    Writer& writer();

    Database m_db;
    std::unique_ptr<Writer> m_writer;      // made on the first write; finalized before m_db closes
    std::unique_ptr<Transaction> m_batch;  // begin_batch(); rolled back first when destroyed
};

/// The sentences of a sources row's notes column (one per line; empty: none).
std::vector<std::string> split_notes(const std::string& column);

/// Serialized levels (5 little-endian doubles per level) and back.
std::vector<std::byte> encode_levels(const std::vector<ProfileLevel>& levels);
std::vector<ProfileLevel> decode_levels(const std::vector<std::byte>& blob);

}  // namespace bdisp::db
