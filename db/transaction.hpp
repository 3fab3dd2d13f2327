#pragma once
// RAII transaction and savepoint: each rolls back in its noexcept destructor unless it was
// committed (released).

namespace bdisp::db {

class Database;

/// What Transaction and Savepoint share: SQL run at the start, SQL that ends the scope keeping its
/// changes (finish()), and SQL that undoes them, run by the noexcept destructor unless finish()
/// succeeded and only while a transaction is still open (SQLite may already have rolled the whole
/// transaction back on the error that brought us here; then there is nothing left to undo).
class SqlScope {
public:
    SqlScope(const SqlScope&) = delete;
    SqlScope& operator=(const SqlScope&) = delete;

protected:
    SqlScope(Database& db, const char* begin_sql, const char* finish_sql, const char* undo_sql);
    ~SqlScope();
    /// Runs finish_sql. Throws DbError; the destructor then undoes.
    void finish();

private:
    Database& m_db;
    const char* m_finish_sql;
    const char* m_undo_sql;
    bool m_open = true;
};

class Transaction : private SqlScope {
public:
    /// BEGIN IMMEDIATE: takes the write lock now, so a busy catalog fails here and not half-way.
    explicit Transaction(Database& db);
    /// COMMIT. Throws DbError (e.g. disk full); the destructor then rolls back.
    void commit() { finish(); }
};

/// RAII savepoint inside an open transaction: release() keeps its changes in that transaction; the
/// noexcept destructor rolls them back unless release() succeeded (a file of a batch that fails
/// leaves the files before it in the batch).
class Savepoint : private SqlScope {
public:
    explicit Savepoint(Database& db);
    /// RELEASE. Throws DbError; the destructor then rolls back to the savepoint.
    void release() { finish(); }
};

}  // namespace bdisp::db
