#pragma once
// RAII around one prepared statement: finalized in its destructor, every bind and step checked.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

struct sqlite3_stmt;

namespace bdisp::db {

class Database;

/// Finalizes a prepared statement (the deleter of Statement's handle).
struct StatementFinalizer {
    void operator()(sqlite3_stmt* stmt) const noexcept;
};

class Statement {
public:
    /// Prepares `sql` on `db` (which must outlive the statement). Throws DbError.
    Statement(Database& db, std::string sql);
    Statement(Statement&& other) noexcept = default;
    Statement& operator=(Statement&&) = delete;
    Statement(const Statement&) = delete;
    Statement& operator=(const Statement&) = delete;

    /// Binds by 1-based index. Throws DbError (index out of range, out of memory).
    Statement& bind(int index, long long value);
    Statement& bind(int index, int value) { return bind(index, static_cast<long long>(value)); }
    Statement& bind(int index, long value) { return bind(index, static_cast<long long>(value)); }
    Statement& bind(int index, double value);
    Statement& bind(int index, std::string_view text);
    Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
    Statement& bind(int index, const std::string& text) { return bind(index, std::string_view(text)); }
    Statement& bind_blob(int index, std::span<const std::byte> blob);
    Statement& bind_null(int index);
    template <class T>
    Statement& bind(int index, const std::optional<T>& value) {
        return value ? bind(index, *value) : bind_null(index);
    }

    /// Steps once: true when a row is available, false when done. Throws DbError on failure.
    bool step();
    /// Steps a statement that returns no rows to completion, then resets it for reuse.
    void run();
    /// Resets the statement and clears its bindings for the next use.
    void reset() noexcept;

    std::int64_t column_int64(int col) const noexcept;
    double column_double(int col) const noexcept;
    std::string column_text(int col) const;
    bool column_is_null(int col) const noexcept;
    /// The blob as bytes (empty for NULL).
    std::vector<std::byte> column_blob(int col) const;

    const std::string& sql() const noexcept { return m_sql; }

private:
    void check_bind(int rc, int index);

    Database* m_db;
    std::unique_ptr<sqlite3_stmt, StatementFinalizer> m_stmt;
    std::string m_sql;
};

}  // namespace bdisp::db
