#include "db/transaction.hpp"

#include "db/database.hpp"

#include <sqlite3.h>

namespace bdisp::db {

SqlScope::SqlScope(Database& db, const char* begin_sql, const char* finish_sql, const char* undo_sql)
    : m_db(db), m_finish_sql(finish_sql), m_undo_sql(undo_sql) {
    m_db.exec(begin_sql);
}

SqlScope::~SqlScope() {
    // Nothing to report from a destructor: a failed rollback leaves SQLite to roll back itself
    // when the connection closes, or the journal is rolled back by the next opener.
    if (m_open && sqlite3_get_autocommit(m_db.handle()) == 0)
        sqlite3_exec(m_db.handle(), m_undo_sql, nullptr, nullptr, nullptr);
}

void SqlScope::finish() {
    m_db.exec(m_finish_sql);
    m_open = false;
}

Transaction::Transaction(Database& db) : SqlScope(db, "BEGIN IMMEDIATE", "COMMIT", "ROLLBACK") {}

Savepoint::Savepoint(Database& db)
    : SqlScope(db, "SAVEPOINT bdisp_file", "RELEASE bdisp_file", "ROLLBACK TO bdisp_file; RELEASE bdisp_file") {}

}  // namespace bdisp::db
