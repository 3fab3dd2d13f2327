#include "db/database.hpp"

#include "core/error.hpp"
#include "db/statement.hpp"

#include <fmt/core.h>
#include <sqlite3.h>

#include <utility>

namespace bdisp::db {

Database::Database(const std::filesystem::path& path, OpenMode mode, int busy_timeout_ms) : m_path(path) {
    int flags = SQLITE_OPEN_NOMUTEX;  // one connection per thread, no shared use
    switch (mode) {
        case OpenMode::read_only:
            flags |= SQLITE_OPEN_READONLY;
            break;
        case OpenMode::read_write:
            flags |= SQLITE_OPEN_READWRITE;
            break;
        case OpenMode::create:
            flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
            break;
        case OpenMode::immutable:
            flags |= SQLITE_OPEN_READONLY | SQLITE_OPEN_URI;
            break;
    }
    std::string name = path.string();
    if (mode == OpenMode::immutable) {
        std::string uri = "file:";
        for (char c : name) {
            if (c == '%' || c == '?' || c == '#')
                uri += fmt::format("%{:02X}", static_cast<unsigned char>(c));
            else
                uri += c;
        }
        name = uri + "?immutable=1";
    }
    sqlite3* opened = nullptr;
    const int rc = sqlite3_open_v2(name.c_str(), &opened, flags, nullptr);
    // sqlite3_open_v2 may allocate a handle even when it fails: owned from here on, so that it is
    // closed on every path out of the constructor (members are destroyed when it throws).
    m_db.reset(opened);
    if (rc != SQLITE_OK) {
        const int erc = m_db ? sqlite3_extended_errcode(m_db.get()) : rc;
        std::string msg = "cannot open the catalog " + path.string() + ": " +
                          (m_db ? sqlite3_errmsg(m_db.get()) : sqlite3_errstr(rc));
        if (mode != OpenMode::create && !std::filesystem::exists(path)) msg += " (the file does not exist)";
        throw DbError(msg, erc, {});
    }
    sqlite3_extended_result_codes(m_db.get(), 1);
    if (busy_timeout_ms < 0 || busy_timeout_ms > 600000)
        throw DbError("busy timeout " + std::to_string(busy_timeout_ms) + " ms is outside 0..600000", 0, {});
    sqlite3_busy_timeout(m_db.get(), busy_timeout_ms);
    exec("PRAGMA foreign_keys = ON");
}

void ConnectionCloser::operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }

void Database::fail(int rc, const std::string& what, const std::string& sql) const {
    const int erc = m_db != nullptr ? sqlite3_extended_errcode(m_db.get()) : rc;
    std::string detail = m_db != nullptr ? sqlite3_errmsg(m_db.get()) : sqlite3_errstr(rc);
    std::string msg = what + " in the catalog " + m_path.string() + ": " + detail;
    const int primary = erc & 0xff;
    if (primary == SQLITE_CORRUPT)
        msg = "the catalog " + m_path.string() + " is damaged (SQLite: " + detail + "; " + what +
              "); bdisp check on it says more; restore it from a copy";
    else if (primary == SQLITE_IOERR || primary == SQLITE_FULL)
        msg += " (the disk is full, a file-size limit such as ulimit -f was reached, or the disk failed)";
    else if (primary == SQLITE_NOTADB)
        msg = m_path.string() + " is not a bdisp catalog (not a SQLite database: " + detail + ")";
    else if (primary == SQLITE_READONLY)
        msg += " (the file or its folder is read-only)";
    else if (primary == SQLITE_BUSY)
        msg += " (another process holds the catalog; try again when it has finished)";
    throw DbError(msg, erc, sql);
}

void Database::exec(const std::string& sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(m_db.get(), sql.c_str(), nullptr, nullptr, &err);
    sqlite3_free(err);  // the same text is available from sqlite3_errmsg
    if (rc != SQLITE_OK) fail(rc, "cannot run '" + sql.substr(0, 60) + (sql.size() > 60 ? "...'" : "'"), sql);
}

long long Database::pragma_int(const std::string& name) {
    Statement st(*this, "PRAGMA " + name);
    if (!st.step()) return 0;
    return st.column_int64(0);
}

bool Database::is_read_only() const noexcept { return sqlite3_db_readonly(m_db.get(), "main") == 1; }
long long Database::changes() const noexcept { return sqlite3_changes64(m_db.get()); }
long long Database::last_insert_rowid() const noexcept { return sqlite3_last_insert_rowid(m_db.get()); }

}  // namespace bdisp::db
