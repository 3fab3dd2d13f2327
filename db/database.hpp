#pragma once
// RAII around one SQLite connection (PROJ's SQLiteHandle). The only code that includes sqlite3.h
// is in db/ (DESIGN.md); the header keeps it out with a forward declaration.

#include <filesystem>
#include <memory>
#include <string>

struct sqlite3;

namespace bdisp::db {

enum class OpenMode {
    read_only,   ///< the file must exist; never written
    read_write,  ///< the file must exist and be writable
    create,      ///< read-write, created when absent
    /// read-only, and SQLite is told the file cannot change while open (URI immutable=1): how a
    /// write-protected WAL catalog in a write-protected folder can still be read, where SQLite
    /// cannot create the -shm file that WAL readers otherwise need.
    immutable,
};

/// Closes a connection with sqlite3_close_v2 (the deleter of Database's handle).
struct ConnectionCloser {
    void operator()(sqlite3* db) const noexcept;
};

/// One connection. Movable, not copyable. Closes with sqlite3_close_v2 even after a failed open.
/// Every failure throws DbError{extended_rc, sql} with a message naming the database file.
class Database {
public:
    /// Opens `path`. Writable connections get WAL journaling, synchronous=NORMAL (durable across a
    /// killed process; a power loss may lose the last commits, never consistency), foreign keys on
    /// and a busy timeout of `busy_timeout_ms` (0..600000).
    Database(const std::filesystem::path& path, OpenMode mode, int busy_timeout_ms = 10000);
    Database(Database&& other) noexcept = default;
    Database& operator=(Database&& other) noexcept = default;
    Database(const Database&) = delete;
    Database& operator=(const Database&) = delete;

    /// Runs one or more statements without results. Throws DbError.
    void exec(const std::string& sql);
    /// The value of an integer PRAGMA (e.g. "user_version"). Throws DbError.
    long long pragma_int(const std::string& name);

    /// True when SQLite opened the file read-only (asked for, or write-protected).
    bool is_read_only() const noexcept;
    /// Rows changed by the last INSERT/UPDATE/DELETE.
    long long changes() const noexcept;
    /// ROWID of the last INSERT.
    long long last_insert_rowid() const noexcept;

    const std::filesystem::path& path() const noexcept { return m_path; }
    sqlite3* handle() const noexcept { return m_db.get(); }

    /// Throws DbError for rc with SQLite's message, naming the file, what was done and the SQL.
    [[noreturn]] void fail(int rc, const std::string& what, const std::string& sql) const;

private:
    std::unique_ptr<sqlite3, ConnectionCloser> m_db;
    std::filesystem::path m_path;
};

}  // namespace bdisp::db
