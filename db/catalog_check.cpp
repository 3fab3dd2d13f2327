#include "db/catalog_check.hpp"

#include "core/error.hpp"
#include "db/statement.hpp"

#include <fmt/core.h>
#include <sqlite3.h>

#include <algorithm>
#include <iterator>
#include <sstream>
#include <system_error>

namespace bdisp::db {
namespace {

// The tables that grow with the archive; every other table stays small.
constexpr const char* bulk_tables[] = {"site_value_sets", "profiles", "incomplete_profiles"};

}  // namespace

std::vector<std::string> integrity_problems(Database& db, bool quick, int max_problems, const std::string& table) {
    // PRAGMA quick_check(N) / quick_check(TABLE) take one argument: with a table, SQLite's default
    // cap of 100 lines applies and the caller's is applied here.
    std::string sql = std::string("PRAGMA ") + (quick ? "quick_check" : "integrity_check");
    if (!table.empty()) {
        std::string quoted = "\"";
        for (char c : table) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
        sql += "(" + quoted + "\")";
    } else {
        sql += "(" + std::to_string(std::max(1, max_problems)) + ")";
    }
    sqlite3* h = db.handle();
    std::vector<std::string> problems;
    sqlite3_stmt* st = nullptr;
    int rc = sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr);
    if (rc == SQLITE_OK) {
        while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
            // One row may hold several lines ("*** in database main ***\nPage 25: ..."): one
            // problem per line, without SQLite's heading.
            const unsigned char* text = sqlite3_column_text(st, 0);
            std::istringstream rows(text != nullptr ? reinterpret_cast<const char*>(text) : "");
            std::string line;
            while (std::getline(rows, line))
                if (line != "ok" && line.rfind("*** in database", 0) != 0 &&
                    static_cast<int>(problems.size()) < max_problems)
                    problems.push_back(line);
        }
    }
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) {
        // The check itself did not run through: a busy or locked catalog is not damage; anything
        // else (the schema or page 1 unreadable) is.
        const int primary = sqlite3_extended_errcode(h) & 0xff;
        if (primary == SQLITE_BUSY || primary == SQLITE_LOCKED || primary == SQLITE_NOMEM || primary == SQLITE_IOERR)
            db.fail(rc, "cannot run '" + sql + "'", sql);
        problems.push_back(sql + " failed: " + sqlite3_errmsg(h));
    }
    return problems;
}

void check_not_damaged(Database& db) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(db.path(), ec);
    std::vector<std::string> problems;
    if (!ec && size <= quick_check_max_bytes) {
        problems = integrity_problems(db, true, 3);
    } else {
        std::vector<std::string> tables;
        {
            Statement st(db, "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name");
            while (st.step()) tables.push_back(st.column_text(0));
        }
        for (const auto& t : tables) {
            if (std::find(std::begin(bulk_tables), std::end(bulk_tables), t) != std::end(bulk_tables)) continue;
            problems = integrity_problems(db, true, 3, t);
            if (!problems.empty()) break;
        }
    }
    if (!problems.empty())
        throw DbError(fmt::format("the catalog {} is damaged (SQLite's quick_check: {}{}); nothing was read from or "
                                  "written to it: bdisp check on {} says more; restore it from a copy",
                                  db.path().string(), problems.front(),
                                  problems.size() > 1 ? fmt::format(" and {} more", problems.size() - 1) : "",
                                  db.path().string()),
                      SQLITE_CORRUPT, "PRAGMA quick_check");
}

CatalogCheck check_catalog(const std::filesystem::path& path) {
    if (!std::filesystem::exists(path)) throw DbError("the catalog " + path.string() + " does not exist", 0, {});
    Database db(path, OpenMode::read_only);
    CatalogCheck c;
    std::error_code ec;
    c.n_bytes = std::filesystem::file_size(path, ec);
    c.problems = integrity_problems(db, false, 100);
    if (c.problems.empty()) c.n_pages = db.pragma_int("page_count");
    return c;
}

}  // namespace bdisp::db
