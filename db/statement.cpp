#include "db/statement.hpp"

#include "db/database.hpp"

#include <sqlite3.h>

#include <cstring>
#include <utility>

namespace bdisp::db {

Statement::Statement(Database& db, std::string sql) : m_db(&db), m_sql(std::move(sql)) {
    sqlite3_stmt* prepared = nullptr;
    const int rc = sqlite3_prepare_v2(db.handle(), m_sql.c_str(), static_cast<int>(m_sql.size()), &prepared, nullptr);
    m_stmt.reset(prepared);
    if (rc != SQLITE_OK) {
        m_stmt.reset();
        db.fail(rc, "cannot prepare '" + m_sql.substr(0, 60) + (m_sql.size() > 60 ? "...'" : "'"), m_sql);
    }
}

void StatementFinalizer::operator()(sqlite3_stmt* stmt) const noexcept { sqlite3_finalize(stmt); }

void Statement::check_bind(int rc, int index) {
    if (rc != SQLITE_OK)
        m_db->fail(rc, "cannot bind parameter " + std::to_string(index) + " of '" + m_sql + "'", m_sql);
}

Statement& Statement::bind(int index, long long value) {
    check_bind(sqlite3_bind_int64(m_stmt.get(), index, value), index);
    return *this;
}
Statement& Statement::bind(int index, double value) {
    check_bind(sqlite3_bind_double(m_stmt.get(), index, value), index);
    return *this;
}
Statement& Statement::bind(int index, std::string_view text) {
    check_bind(sqlite3_bind_text64(m_stmt.get(), index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
               index);
    return *this;
}
Statement& Statement::bind_blob(int index, std::span<const std::byte> blob) {
    // A zero-length blob with a null pointer would bind NULL: bind a zero blob instead.
    const int rc = blob.empty() ? sqlite3_bind_zeroblob(m_stmt.get(), index, 0)
                                : sqlite3_bind_blob64(m_stmt.get(), index, blob.data(), blob.size(), SQLITE_TRANSIENT);
    check_bind(rc, index);
    return *this;
}
Statement& Statement::bind_null(int index) {
    check_bind(sqlite3_bind_null(m_stmt.get(), index), index);
    return *this;
}

bool Statement::step() {
    const int rc = sqlite3_step(m_stmt.get());
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    m_db->fail(rc, "cannot run '" + m_sql.substr(0, 60) + (m_sql.size() > 60 ? "...'" : "'"), m_sql);
}

void Statement::run() {
    while (step()) {
    }
    reset();
}

void Statement::reset() noexcept {
    sqlite3_reset(m_stmt.get());
    sqlite3_clear_bindings(m_stmt.get());
}

std::int64_t Statement::column_int64(int col) const noexcept { return sqlite3_column_int64(m_stmt.get(), col); }
double Statement::column_double(int col) const noexcept { return sqlite3_column_double(m_stmt.get(), col); }
bool Statement::column_is_null(int col) const noexcept { return sqlite3_column_type(m_stmt.get(), col) == SQLITE_NULL; }

std::string Statement::column_text(int col) const {
    const auto* p = sqlite3_column_text(m_stmt.get(), col);
    if (p == nullptr) return {};
    return std::string(reinterpret_cast<const char*>(p),
                       static_cast<std::size_t>(sqlite3_column_bytes(m_stmt.get(), col)));
}

std::vector<std::byte> Statement::column_blob(int col) const {
    const void* p = sqlite3_column_blob(m_stmt.get(), col);
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(m_stmt.get(), col));
    std::vector<std::byte> out(n);
    if (n > 0) std::memcpy(out.data(), p, n);
    return out;
}

}  // namespace bdisp::db
