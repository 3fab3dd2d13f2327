#include "db/catalog.hpp"

#include "db/catalog_check.hpp"

#include "core/error.hpp"
#include "db/content_hash.hpp"
#include "db/schema.hpp"
#include "db/statement.hpp"
#include "db/transaction.hpp"
#include "db/value_sets.hpp"

#include <fmt/core.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <map>
#include <set>
#include <thread>
#include <unordered_map>

namespace bdisp::db {
namespace {

UtcSeconds now_utc() { return static_cast<UtcSeconds>(std::time(nullptr)); }

ProfileKind parse_kind(const std::string& s) {
    if (s == "an") return ProfileKind::analysis;
    if (s == "fc") return ProfileKind::forecast;
    throw DataError("the catalog holds an unknown profile kind '" + s + "'");
}

// Binds kind, base_time, step_h, ensemble_number at indices first..first+3.
void bind_key(Statement& st, int first, const ProfileKey& k) {
    st.bind(first, to_string(k.kind));
    st.bind(first + 1, static_cast<std::int64_t>(k.base_time));
    st.bind(first + 2, k.step_h);
    st.bind(first + 3, static_cast<std::int64_t>(k.ensemble_number));
}

ProfileKey read_key(const Statement& st, int first) {
    ProfileKey k;
    k.kind = parse_kind(st.column_text(first));
    k.base_time = st.column_int64(first + 1);
    k.step_h = st.column_double(first + 2);
    k.ensemble_number = static_cast<long>(st.column_int64(first + 3));
    return k;
}

Database open_database(const std::filesystem::path& path, OpenMode mode) {
    if (mode != OpenMode::create && !std::filesystem::exists(path))
        throw DbError("the catalog " + path.string() + " does not exist", 0, {});
    if (std::filesystem::exists(path) && !std::filesystem::is_regular_file(path))
        throw DbError("the catalog " + path.string() + " is not a regular file", 0, {});
    return Database(path, mode);
}

}  // namespace

std::vector<std::byte> encode_levels(const std::vector<ProfileLevel>& levels) {
    std::vector<std::byte> out(levels.size() * 5 * sizeof(double));
    std::byte* p = out.data();
    for (const auto& l : levels) {
        const double rec[5] = {l.pressure_pa, l.altitude_m, l.u_m_s, l.v_m_s, l.temperature_k};
        std::memcpy(p, rec, sizeof rec);
        p += sizeof rec;
    }
    return out;
}

std::vector<ProfileLevel> decode_levels(const std::vector<std::byte>& blob) {
    constexpr std::size_t rec_bytes = 5 * sizeof(double);
    if (blob.size() % rec_bytes != 0)
        throw DataError(
            fmt::format("a profile's levels blob has {} bytes, not a multiple of {}", blob.size(), rec_bytes));
    std::vector<ProfileLevel> levels(blob.size() / rec_bytes);
    const std::byte* p = blob.data();
    for (auto& l : levels) {
        double rec[5];
        std::memcpy(rec, p, sizeof rec);
        p += sizeof rec;
        l = {rec[0], rec[1], rec[2], rec[3], rec[4]};
    }
    return levels;
}

namespace {

// Switching a catalog to WAL takes an exclusive lock, and SQLite does not wait for it through the
// busy handler: two processes opening one new catalog at the same moment saw "database is locked".
// Retried every 20 ms for up to 10 s, the busy timeout of every other statement.
void use_wal(Database& db) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (;;) {
        try {
            db.exec("PRAGMA journal_mode = WAL");
            return;
        } catch (const DbError& e) {
            if ((e.extended_rc() & 0xff) != SQLITE_BUSY || std::chrono::steady_clock::now() > until) throw;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

}  // namespace

Catalog::Catalog(const std::filesystem::path& path, OpenMode mode) : m_db(open_database(path, mode)) {
    const std::string name = path.string();
    // Before any read: a write-protected WAL catalog would otherwise fail later with a less
    // clear message about its -shm file.
    if ((mode == OpenMode::read_write || mode == OpenMode::create) && m_db.is_read_only())
        throw DbError(name +
                          " is read-only (file permissions); bdisp needs to write the catalog: make it writable "
                          "or use another catalog file",
                      SQLITE_READONLY, {});
    // One statement, so one snapshot: another process may be initialising the catalog right now,
    // and separate reads could see its application_id before and its user_version after.
    struct Header {
        long long app_id = 0, version = 0, n_objects = 0;
    };
    auto read_header = [&] {
        Statement st(m_db,
                     "SELECT (SELECT application_id FROM pragma_application_id), "
                     "(SELECT user_version FROM pragma_user_version), (SELECT count(*) FROM sqlite_master)");
        Header h;
        if (st.step()) h = {st.column_int64(0), st.column_int64(1), st.column_int64(2)};
        return h;
    };
    Header header;
    try {
        // The first read of the file: a text file fails here with SQLITE_NOTADB, which
        // Database::fail turns into "... is not a bdisp catalog (not a SQLite database ...)".
        header = read_header();
    } catch (const DbError& e) {
        // A WAL catalog that is write-protected in a write-protected folder: SQLite cannot make the
        // -shm file a WAL reader needs. Nobody can write it either, so read it as immutable.
        if (mode != OpenMode::read_only || (e.extended_rc() & 0xff) != SQLITE_READONLY) throw;
        m_db = Database(path, OpenMode::immutable);
        header = read_header();
    }
    const long long app_id = header.app_id, version = header.version, n_objects = header.n_objects;
    const bool fresh = app_id == 0 && version == 0 && n_objects == 0;
    if (!fresh && app_id != catalog_application_id)
        throw DbError(fmt::format("{} is a SQLite database but not a bdisp catalog (application_id {:#x}, "
                                  "user_version {}, {} schema objects); use a new or a bdisp catalog file",
                                  name, app_id, version, n_objects),
                      0, {});
    if (version > latest_schema_version())
        throw DbError(fmt::format("{} has catalog schema v{}, newer than this bdisp {} knows (v{}); use a newer bdisp",
                                  name, version, BDISP_VERSION, latest_schema_version()),
                      0, {});
    if (!fresh) check_not_damaged(m_db);
    if (mode == OpenMode::read_only || mode == OpenMode::immutable) {
        if (fresh)
            throw DbError(name + " is an empty database, not a bdisp catalog yet; run bdisp ingest first", 0, {});
        if (version < latest_schema_version())
            throw DbError(fmt::format("{} has catalog schema v{}, older than v{}; open it once with a writing "
                                      "command (bdisp ingest) to migrate it",
                                      name, version, latest_schema_version()),
                          0, {});
        return;
    }
    use_wal(m_db);
    m_db.exec("PRAGMA synchronous = NORMAL");
    migrate(m_db);
}

int Catalog::schema_version() { return static_cast<int>(m_db.pragma_int("user_version")); }

std::optional<Site> Catalog::find_site(const std::string& name) {
    Statement st(m_db, "SELECT site_id, name, lat_deg, lon_deg FROM sites WHERE name = ?1");
    st.bind(1, name);
    if (!st.step()) return std::nullopt;
    return Site{st.column_int64(0), st.column_text(1), st.column_double(2), st.column_double(3)};
}

Site Catalog::require_site(const std::string& name) {
    if (auto s = find_site(name)) return *s;
    std::string known;
    Statement st(m_db, "SELECT name FROM sites ORDER BY name");
    while (st.step()) known += (known.empty() ? "" : ", ") + st.column_text(0);
    throw DataError(fmt::format("the catalog {} has no site '{}' ({})", m_db.path().string(), name,
                                known.empty() ? "it has no sites yet" : "its sites: " + known));
}

Site Catalog::ensure_site(const std::string& name, double lat_deg, double lon_deg) {
    if (name.empty()) throw DataError("the site name is empty");
    if (!(lat_deg >= -90 && lat_deg <= 90))
        throw DataError(fmt::format("site latitude {} is outside -90..90", lat_deg));
    if (!(lon_deg >= -360 && lon_deg <= 360))
        throw DataError(fmt::format("site longitude {} is outside -360..360", lon_deg));
    Transaction tx(m_db);
    if (auto s = find_site(name)) {
        // Longitudes in either convention name the same place: -170 and 190 agree.
        double dlon = std::fmod(std::fabs(s->lon_deg - lon_deg), 360.0);
        dlon = std::min(dlon, 360.0 - dlon);
        if (std::fabs(s->lat_deg - lat_deg) > 1e-9 || dlon > 1e-9)
            throw DataError(
                fmt::format("site '{}' is at lat {} lon {} in the catalog {}, not at lat {} lon {}; another "
                            "place needs another site name",
                            name, s->lat_deg, s->lon_deg, m_db.path().string(), lat_deg, lon_deg));
        return *s;
    }
    Statement st(m_db, "INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES (?1, ?2, ?3, ?4)");
    st.bind(1, name).bind(2, lat_deg).bind(3, lon_deg).bind(4, static_cast<std::int64_t>(now_utc()));
    st.run();
    Site site{m_db.last_insert_rowid(), name, lat_deg, lon_deg};
    tx.commit();
    return site;
}

namespace {

// The notes column: the sentences one per line (a sentence holds no line break), NULL for none.
std::optional<std::string> join_notes(const std::vector<std::string>& notes) {
    if (notes.empty()) return std::nullopt;
    std::string out;
    for (const auto& n : notes) {
        if (n.find('\n') != std::string::npos) throw DataError("a note of a source holds a line break: " + n);
        out += (out.empty() ? "" : "\n") + n;
    }
    return out;
}

}  // namespace

std::vector<std::string> split_notes(const std::string& column) {
    std::vector<std::string> out;
    std::size_t at = 0;
    while (at < column.size()) {
        const std::size_t nl = std::min(column.find('\n', at), column.size());
        out.push_back(column.substr(at, nl - at));
        at = nl + 1;
    }
    return out;
}

std::map<std::string, SourceRecord> Catalog::sources(std::int64_t site_id) {
    std::map<std::string, SourceRecord> out;
    Statement st(m_db,
                 "SELECT source_id, path, size_bytes, mtime, content_hash, decode_options, status, n_messages, "
                 "n_used, n_skipped, coalesce(error_text, ''), ingested_at, coalesce(notes, ''), "
                 "coalesce(quick_hash, '') FROM sources WHERE site_id = ?1");
    st.bind(1, site_id);
    while (st.step()) {
        SourceRecord r;
        r.id = st.column_int64(0);
        r.file = {st.column_text(1), st.column_int64(2), st.column_int64(3),
                  st.column_text(4), st.column_text(5),  st.column_text(13)};
        r.status = st.column_text(6);
        r.n_messages = static_cast<long>(st.column_int64(7));
        r.n_used = static_cast<long>(st.column_int64(8));
        r.n_skipped = static_cast<long>(st.column_int64(9));
        r.error_text = st.column_text(10);
        r.ingested_at = st.column_int64(11);
        r.notes = split_notes(st.column_text(12));
        out.emplace(r.file.path, std::move(r));
    }
    return out;
}

// What Catalog::ingest_file does, inside the caller's transaction or savepoint, with statements
// prepared once per catalog.
struct Catalog::Writer {
    explicit Writer(Database& db)
        : find_source(db, "SELECT source_id FROM sources WHERE site_id = ?1 AND path = ?2"),
          old_keys(db, "SELECT kind, base_time, step_h, ensemble_number FROM site_value_sets WHERE source_id = ?1"),
          del_sets(db, "DELETE FROM site_value_sets WHERE source_id = ?1"),
          upd_source(db,
                     "UPDATE sources SET size_bytes = ?2, mtime = ?3, content_hash = ?4, decode_options = ?5, "
                     "status = 'ok', n_messages = ?6, n_used = ?7, n_skipped = ?8, error_text = NULL, "
                     "ingested_at = ?9, run_id = ?10, notes = ?11, quick_hash = ?12 WHERE source_id = ?1"),
          ins_source(db,
                     "INSERT INTO sources (site_id, path, size_bytes, mtime, content_hash, decode_options, status, "
                     "n_messages, n_used, n_skipped, error_text, ingested_at, run_id, notes, quick_hash) "
                     "VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'ok', ?7, ?8, ?9, NULL, ?10, ?11, ?12, ?13)"),
          find_pv(db, "SELECT pv_id FROM pv_arrays WHERE pv_hash = ?1"),
          ins_pv(db, "INSERT INTO pv_arrays (pv_hash, n_pv, pv) VALUES (?1, ?2, ?3)"),
          read_pv(db, "SELECT pv FROM pv_arrays WHERE pv_id = ?1"),
          ins_set(db,
                  "INSERT INTO site_value_sets (source_id, site_id, kind, base_time, step_h, ensemble_number, "
                  "n_values, value_list) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)"),
          n_other_sets(db,
                       "SELECT count(*) FROM site_value_sets WHERE site_id = ?1 AND kind = ?2 AND base_time = ?3 "
                       "AND step_h = ?4 AND ensemble_number = ?5 AND source_id != ?6"),
          gather(db,
                 "SELECT v.value_list, s.path FROM site_value_sets v JOIN sources s ON s.source_id = v.source_id "
                 "WHERE v.site_id = ?1 AND v.kind = ?2 AND v.base_time = ?3 AND v.step_h = ?4 "
                 "AND v.ensemble_number = ?5"),
          upsert_profile(db,
                         "INSERT INTO profiles (site_id, kind, base_time, step_h, ensemble_number, valid_time, "
                         "level_type, n_levels, levels) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) "
                         "ON CONFLICT (site_id, kind, base_time, step_h, ensemble_number) DO UPDATE SET "
                         "valid_time = excluded.valid_time, level_type = excluded.level_type, "
                         "n_levels = excluded.n_levels, levels = excluded.levels"),
          del_profile(db,
                      "DELETE FROM profiles WHERE site_id = ?1 AND kind = ?2 AND base_time = ?3 AND step_h = ?4 "
                      "AND ensemble_number = ?5"),
          del_incomplete(db,
                         "DELETE FROM incomplete_profiles WHERE site_id = ?1 AND kind = ?2 AND base_time = ?3 "
                         "AND step_h = ?4 AND ensemble_number = ?5"),
          upsert_incomplete(db,
                            "INSERT INTO incomplete_profiles (site_id, kind, base_time, step_h, ensemble_number, "
                            "valid_time, missing) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) "
                            "ON CONFLICT (site_id, kind, base_time, step_h, ensemble_number) DO UPDATE SET "
                            "valid_time = excluded.valid_time, missing = excluded.missing"),
          failed_source(db,
                        "INSERT INTO sources (site_id, path, size_bytes, mtime, content_hash, decode_options, "
                        "status, n_messages, n_used, n_skipped, error_text, ingested_at, run_id, quick_hash) "
                        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'failed', ?7, 0, 0, ?8, ?9, ?10, ?11) "
                        "ON CONFLICT (site_id, path) DO UPDATE SET size_bytes = excluded.size_bytes, "
                        "mtime = excluded.mtime, content_hash = excluded.content_hash, "
                        "decode_options = excluded.decode_options, status = 'failed', "
                        "n_messages = excluded.n_messages, error_text = excluded.error_text, "
                        "ingested_at = excluded.ingested_at, run_id = excluded.run_id, notes = NULL, "
                        "quick_hash = excluded.quick_hash"),
          refresh_identity(db, "UPDATE sources SET mtime = ?3, quick_hash = ?4 WHERE site_id = ?1 AND path = ?2") {}

    Statement find_source, old_keys, del_sets, upd_source, ins_source;
    Statement find_pv, ins_pv, read_pv;
    Statement ins_set, n_other_sets, gather;
    Statement upsert_profile, del_profile, del_incomplete, upsert_incomplete;
    Statement failed_source, refresh_identity;
    // PV arrays read back by id; cleared for every file (a rolled-back file's ids may be reused).
    std::unordered_map<std::int64_t, std::shared_ptr<const std::vector<double>>> pv_cache;
};

namespace {

std::optional<std::string> quick_hash_or_null(const SourceFile& file) {
    if (file.quick_hash.empty()) return std::nullopt;
    return file.quick_hash;
}

// Binds site_id at 1 and the key at 2..5, runs the statement.
void run_for_key(Statement& st, std::int64_t site_id, const ProfileKey& key) {
    st.bind(1, site_id);
    bind_key(st, 2, key);
    st.run();
}

// One file's writes: a transaction of its own, or a savepoint inside the catalog's open batch.
class WriteScope {
public:
    WriteScope(Database& db, bool in_batch) {
        if (in_batch)
            m_savepoint.emplace(db);
        else
            m_transaction.emplace(db);
    }
    void commit() {
        if (m_savepoint)
            m_savepoint->release();
        else
            m_transaction->commit();
    }

private:
    std::optional<Transaction> m_transaction;
    std::optional<Savepoint> m_savepoint;
};

// 1. The sources row of `file` (inserted, or updated when the path was ingested before, whose
// values are then deleted). Returns its id; the keys the old version gave go into `touched`.
std::int64_t write_source_row(Catalog::Writer& w, Database& db, const Site& site, const SourceFile& file,
                              const DecodedFile& decoded, std::optional<std::int64_t> run_id,
                              std::set<ProfileKey>& touched, bool& replaced) {
    long n_used = 0;
    {
        std::vector<long> messages;
        messages.reserve(decoded.values.size());
        for (const auto& fv : decoded.values) messages.push_back(fv.message_index);
        std::sort(messages.begin(), messages.end());
        n_used = static_cast<long>(std::unique(messages.begin(), messages.end()) - messages.begin());
    }
    std::int64_t source_id = 0;
    w.find_source.bind(1, site.id).bind(2, file.path);
    if (w.find_source.step()) source_id = w.find_source.column_int64(0);
    w.find_source.reset();
    replaced = source_id != 0;
    if (source_id != 0) {
        w.old_keys.bind(1, source_id);
        while (w.old_keys.step()) touched.insert(read_key(w.old_keys, 0));
        w.old_keys.reset();
        w.del_sets.bind(1, source_id);
        w.del_sets.run();
        Statement& upd = w.upd_source;
        upd.bind(1, source_id).bind(2, file.size_bytes).bind(3, static_cast<std::int64_t>(file.mtime));
        upd.bind(4, file.content_hash).bind(5, file.decode_options).bind(6, decoded.n_messages).bind(7, n_used);
        upd.bind(8, decoded.n_skipped).bind(9, static_cast<std::int64_t>(now_utc())).bind(10, run_id);
        upd.bind(11, join_notes(decoded.notes)).bind(12, quick_hash_or_null(file));
        upd.run();
        return source_id;
    }
    Statement& ins = w.ins_source;
    ins.bind(1, site.id).bind(2, file.path).bind(3, file.size_bytes).bind(4, static_cast<std::int64_t>(file.mtime));
    ins.bind(5, file.content_hash).bind(6, file.decode_options).bind(7, decoded.n_messages).bind(8, n_used);
    ins.bind(9, decoded.n_skipped).bind(10, static_cast<std::int64_t>(now_utc())).bind(11, run_id);
    ins.bind(12, join_notes(decoded.notes)).bind(13, quick_hash_or_null(file));
    ins.run();
    return db.last_insert_rowid();
}

// The pv_arrays id of each value of `set` (0: none), PV arrays stored once by content hash.
std::vector<std::int64_t> pv_ids_of(Catalog::Writer& w, Database& db, const KeyValueSet& set,
                                    std::unordered_map<const std::vector<double>*, std::int64_t>& known) {
    std::vector<std::int64_t> ids(set.values.size(), 0);
    for (std::size_t i = 0; i < set.values.size(); ++i) {
        const FieldValue& fv = set.values[i];
        if (!fv.pv) continue;
        auto it = known.find(fv.pv.get());
        if (it == known.end()) {
            const auto bytes = std::as_bytes(std::span<const double>(*fv.pv));
            const std::string hash = fmt::format("{:016x}-{}", xxh64(bytes), fv.pv->size());
            w.find_pv.bind(1, hash);
            std::int64_t id = 0;
            if (w.find_pv.step()) {
                id = w.find_pv.column_int64(0);
            } else {
                w.ins_pv.bind(1, hash).bind(2, static_cast<std::int64_t>(fv.pv->size())).bind_blob(3, bytes);
                w.ins_pv.run();
                id = db.last_insert_rowid();
            }
            w.find_pv.reset();
            it = known.emplace(fv.pv.get(), id).first;
        }
        ids[i] = it->second;
    }
    return ids;
}

// 2. The file's value sets, one row per key; their keys go into `touched`. Returns the number of
// values stored. A value that is not finite fails the file.
long insert_sets(Catalog::Writer& w, Database& db, const Site& site, std::int64_t source_id, const SourceFile& file,
                 const std::vector<KeyValueSet>& sets, std::set<ProfileKey>& touched) {
    std::unordered_map<const std::vector<double>*, std::int64_t> pv_ids;
    long n_values = 0;
    for (const KeyValueSet& set : sets) {
        for (const FieldValue& fv : set.values)
            if (!std::isfinite(fv.value))
                throw DataError(fmt::format(
                    "{} message {}: {} of {} is not a finite number", file.path, fv.message_index,
                    detail::describe_field(fv.level_type, fv.level, fv.variable), detail::describe_key(fv.key)));
        if (set.values.empty()) continue;
        const std::string list =
            set.value_list.empty() ? encode_value_list(set.values, pv_ids_of(w, db, set, pv_ids)) : std::string();
        w.ins_set.bind(1, source_id).bind(2, site.id);
        bind_key(w.ins_set, 3, set.key);
        w.ins_set.bind(7, static_cast<std::int64_t>(set.values.size()));
        w.ins_set.bind(8, set.value_list.empty() ? list : set.value_list);
        w.ins_set.run();
        touched.insert(set.key);
        n_values += static_cast<long>(set.values.size());
    }
    return n_values;
}

std::shared_ptr<const std::vector<double>> stored_pv(Catalog::Writer& w, std::int64_t pv_id) {
    auto it = w.pv_cache.find(pv_id);
    if (it != w.pv_cache.end()) return it->second;
    w.read_pv.bind(1, pv_id);
    std::vector<double> pv;
    if (w.read_pv.step()) {
        const auto blob = w.read_pv.column_blob(0);
        pv.resize(blob.size() / sizeof(double));
        if (!pv.empty()) std::memcpy(pv.data(), blob.data(), pv.size() * sizeof(double));
    }
    w.read_pv.reset();
    return w.pv_cache.emplace(pv_id, std::make_shared<const std::vector<double>>(std::move(pv))).first->second;
}

// 3. Every value the catalog holds for one key, from all sources, in canonical_values' order (a
// later value of a field that disagrees with the first fails the file).
std::vector<FieldValue> gather_values(Catalog::Writer& w, const Site& site, const ProfileKey& key) {
    std::vector<FieldValue> values;
    w.gather.bind(1, site.id);
    bind_key(w.gather, 2, key);
    try {
        while (w.gather.step()) {
            const std::string path = w.gather.column_text(1);
            for (StoredValue& v :
                 decode_value_list(w.gather.column_text(0), path + " at " + detail::describe_key(key))) {
                FieldValue fv;
                fv.key = key;
                fv.level_type = v.level_type;
                fv.level = v.level;
                fv.variable = std::move(v.variable);
                fv.value = v.value;
                fv.message_index = v.message_index;
                fv.file = path;
                if (v.pv_id != 0) fv.pv = stored_pv(w, v.pv_id);
                values.push_back(std::move(fv));
            }
        }
    } catch (...) {
        w.gather.reset();
        throw;
    }
    w.gather.reset();
    return canonical_values(key, std::move(values));
}

// 4. What the assembler made of one key's values, stored: a complete profile (and no incomplete
// record), an incomplete record with what is missing (and no profile).
void store_profile(Catalog::Writer& w, const Site& site, const ProfileKey& key, AssembledProfile assembled,
                   FileIngestResult& result) {
    if (assembled.profile && !assembled.profile->levels.empty()) {
        const auto blob = encode_levels(assembled.profile->levels);
        w.upsert_profile.bind(1, site.id);
        bind_key(w.upsert_profile, 2, key);
        w.upsert_profile.bind(6, static_cast<std::int64_t>(key.valid_time())).bind(7, assembled.profile->level_type);
        w.upsert_profile.bind(8, static_cast<std::int64_t>(assembled.profile->levels.size())).bind_blob(9, blob);
        w.upsert_profile.run();
        run_for_key(w.del_incomplete, site.id, key);
        ++result.n_complete;
        result.complete_keys.push_back(key);
        return;
    }
    if (assembled.missing.empty()) assembled.missing = "no levels";
    run_for_key(w.del_profile, site.id, key);
    w.upsert_incomplete.bind(1, site.id);
    bind_key(w.upsert_incomplete, 2, key);
    w.upsert_incomplete.bind(6, static_cast<std::int64_t>(key.valid_time())).bind(7, assembled.missing);
    w.upsert_incomplete.run();
    result.incomplete.push_back({key, assembled.missing});
}

// A key with no values left loses its profile and its incomplete record.
void remove_profile(Catalog::Writer& w, const Site& site, const ProfileKey& key, FileIngestResult& result) {
    run_for_key(w.del_profile, site.id, key);
    run_for_key(w.del_incomplete, site.id, key);
    ++result.n_removed;
    result.removed_keys.push_back(key);
}

// Whether another source than `source_id` holds values of `key`.
bool other_sets(Catalog::Writer& w, const Site& site, const ProfileKey& key, std::int64_t source_id) {
    w.n_other_sets.bind(1, site.id);
    bind_key(w.n_other_sets, 2, key);
    w.n_other_sets.bind(6, source_id);
    const bool any = w.n_other_sets.step() && w.n_other_sets.column_int64(0) > 0;
    w.n_other_sets.reset();
    return any;
}

}  // namespace

Catalog::~Catalog() = default;

Catalog::Writer& Catalog::writer() {
    if (!m_writer) m_writer = std::make_unique<Writer>(m_db);
    return *m_writer;
}

void Catalog::begin_batch() {
    if (!m_batch) m_batch = std::make_unique<Transaction>(m_db);
}

void Catalog::commit_batch() {
    if (!m_batch) return;
    std::unique_ptr<Transaction> batch = std::move(m_batch);
    batch->commit();
}

FileIngestResult Catalog::ingest_file(const Site& site, const SourceFile& file, const DecodedFile& decoded,
                                      const ProfileAssembler& assemble, std::optional<std::int64_t> run_id) {
    return ingest_file(site, file, decoded, prepare_value_sets(file.path, decoded, nullptr), assemble, run_id);
}

FileIngestResult Catalog::ingest_file(const Site& site, const SourceFile& file, const DecodedFile& decoded,
                                      const std::vector<KeyValueSet>& sets, const ProfileAssembler& assemble,
                                      std::optional<std::int64_t> run_id) {
    FileIngestResult result;
    Writer& w = writer();
    w.pv_cache.clear();
    WriteScope scope(m_db, m_batch != nullptr);
    std::set<ProfileKey> touched;  // this file's keys and its old version's
    const std::int64_t source_id = write_source_row(w, m_db, site, file, decoded, run_id, touched, result.replaced);
    result.n_values = insert_sets(w, m_db, site, source_id, file, sets, touched);
    std::map<ProfileKey, const KeyValueSet*> own;
    for (const KeyValueSet& set : sets) own.emplace(set.key, &set);
    for (const ProfileKey& key : touched) {
        ++result.n_keys;
        // A key only this file holds: the profile its values make alone, assembled off the writer.
        const auto it = own.find(key);
        if (it != own.end() && it->second->alone && !other_sets(w, site, key, source_id)) {
            store_profile(w, site, key, *it->second->alone, result);
            continue;
        }
        const std::vector<FieldValue> values = gather_values(w, site, key);
        if (values.empty())
            remove_profile(w, site, key, result);
        else
            store_profile(w, site, key, assemble(key, values), result);
    }
    scope.commit();
    return result;
}

void Catalog::refresh_source_identity(const Site& site, const SourceFile& file) {
    Writer& w = writer();
    WriteScope scope(m_db, m_batch != nullptr);
    w.refresh_identity.bind(1, site.id).bind(2, file.path).bind(3, static_cast<std::int64_t>(file.mtime));
    w.refresh_identity.bind(4, quick_hash_or_null(file));
    w.refresh_identity.run();
    scope.commit();
}

void Catalog::record_failed(const Site& site, const SourceFile& file, long n_messages, const std::string& error_text,
                            std::optional<std::int64_t> run_id) {
    Writer& w = writer();
    WriteScope scope(m_db, m_batch != nullptr);
    Statement& st = w.failed_source;
    st.bind(1, site.id).bind(2, file.path).bind(3, file.size_bytes).bind(4, static_cast<std::int64_t>(file.mtime));
    st.bind(5, file.content_hash).bind(6, file.decode_options).bind(7, n_messages).bind(8, error_text);
    st.bind(9, static_cast<std::int64_t>(now_utc())).bind(10, run_id).bind(11, quick_hash_or_null(file));
    st.run();
    scope.commit();
}

std::int64_t Catalog::begin_run(const RunInfo& run) {
    Transaction tx(m_db);
    Statement st(m_db,
                 "INSERT INTO runs (tool_version, command, options_json, inputs_json, started_at) "
                 "VALUES (?1, ?2, ?3, ?4, ?5)");
    st.bind(1, run.tool_version).bind(2, run.command).bind(3, run.options_json).bind(4, run.inputs_json);
    st.bind(5, static_cast<std::int64_t>(run.started_at));
    st.run();
    const std::int64_t id = m_db.last_insert_rowid();
    tx.commit();
    return id;
}

void Catalog::end_run(std::int64_t run_id, UtcSeconds ended_at, int exit_code, const std::string& summary_json) {
    Transaction tx(m_db);
    Statement st(m_db, "UPDATE runs SET ended_at = ?2, exit_code = ?3, summary_json = ?4 WHERE run_id = ?1");
    st.bind(1, run_id).bind(2, static_cast<std::int64_t>(ended_at)).bind(3, exit_code).bind(4, summary_json);
    st.run();
    tx.commit();
}

void Catalog::for_each_profile(const ProfileQuery& q, const std::function<void(const SiteProfile&)>& fn) {
    const Site site = require_site(q.site);
    std::string sql =
        "SELECT kind, base_time, step_h, ensemble_number, level_type, levels FROM profiles WHERE site_id = ?1";
    if (q.kind) sql += " AND kind = ?2";
    if (q.step_h) sql += " AND step_h = ?3";
    if (q.valid_from) sql += " AND valid_time >= ?4";
    if (q.valid_to) sql += " AND valid_time <= ?5";
    if (q.ensemble_number) sql += " AND ensemble_number = ?6";
    sql += " ORDER BY kind, base_time, step_h, ensemble_number";
    Statement st(m_db, sql);
    st.bind(1, site.id);
    if (q.kind) st.bind(2, to_string(*q.kind));
    if (q.step_h) st.bind(3, *q.step_h);
    if (q.valid_from) st.bind(4, static_cast<std::int64_t>(*q.valid_from));
    if (q.valid_to) st.bind(5, static_cast<std::int64_t>(*q.valid_to));
    if (q.ensemble_number) st.bind(6, static_cast<std::int64_t>(*q.ensemble_number));
    while (st.step()) {
        SiteProfile p;
        p.key = read_key(st, 0);
        if (!q.months.empty() &&
            std::find(q.months.begin(), q.months.end(), month_of(p.key.valid_time())) == q.months.end())
            continue;
        p.level_type = st.column_text(4);
        p.levels = decode_levels(st.column_blob(5));
        fn(p);
    }
}

std::vector<double> Catalog::model_level_numbers(std::int64_t site_id, const ProfileKey& key) {
    Statement st(
        m_db,
        "SELECT DISTINCT level FROM site_values WHERE site_id = ?1 AND kind = ?2 AND base_time = ?3 AND "
        "step_h = ?4 AND ensemble_number = ?5 AND level_type = 'hybrid' AND variable = 't' ORDER BY level DESC");
    st.bind(1, site_id);
    bind_key(st, 2, key);
    std::vector<double> out;
    while (st.step()) out.push_back(st.column_double(0));
    return out;
}

std::vector<SiteProfile> Catalog::profiles(const ProfileQuery& query) {
    std::vector<SiteProfile> out;
    for_each_profile(query, [&](const SiteProfile& p) { out.push_back(p); });
    return out;
}

std::vector<IncompleteProfile> Catalog::incomplete_profiles(std::int64_t site_id) {
    std::vector<IncompleteProfile> out;
    Statement st(m_db,
                 "SELECT kind, base_time, step_h, ensemble_number, missing FROM incomplete_profiles "
                 "WHERE site_id = ?1 ORDER BY kind, base_time, step_h, ensemble_number");
    st.bind(1, site_id);
    while (st.step()) out.push_back({read_key(st, 0), st.column_text(4)});
    return out;
}

long long Catalog::count_profiles(std::int64_t site_id) {
    Statement st(m_db, "SELECT count(*) FROM profiles WHERE site_id = ?1");
    st.bind(1, site_id);
    return st.step() ? st.column_int64(0) : 0;
}

}  // namespace bdisp::db
