#pragma once
// Damage checks of a catalog file (docs/catalog.md, "Damage"): the quick check every command runs
// when it opens a catalog, and the full check of `bdisp check`.

#include "db/database.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::db {

/// Catalogs up to this size get a full PRAGMA quick_check on every open; larger ones a check of
/// their small tables (docs/catalog.md, "Damage", has the measured cost).
inline constexpr std::uintmax_t quick_check_max_bytes = 32ull << 20;

/// What SQLite's `PRAGMA quick_check` (quick = true: b-tree pages, no index-to-table
/// cross-check, O(file size)) or `PRAGMA integrity_check` (also every index against its table)
/// finds wrong in `db`, at most `max_problems` lines; empty when the file is sound. `table` limits
/// the check to one table and its indexes (empty: the whole file). A file too damaged to run the
/// check at all gives SQLite's error as the one problem.
std::vector<std::string> integrity_problems(Database& db, bool quick, int max_problems = 100,
                                            const std::string& table = {});

/// Throws DbError "the catalog FILE is damaged ..." when the quick check (whole file up to
/// quick_check_max_bytes, else every table but the bulk ones) finds a problem.
void check_not_damaged(Database& db);

/// What `bdisp check` reports: the full PRAGMA integrity_check of a catalog file.
struct CatalogCheck {
    std::vector<std::string> problems;  ///< SQLite's lines, at most 100; empty when sound
    long long n_pages = 0;
    std::uintmax_t n_bytes = 0;
};

/// Runs PRAGMA integrity_check (every page, every index against its table) on the catalog at
/// `path`, read-only. Throws DbError when the file does not exist or cannot be opened.
CatalogCheck check_catalog(const std::filesystem::path& path);

}  // namespace bdisp::db
