// bdisp check: SQLite's full PRAGMA integrity_check of a catalog (docs/catalog.md, "Damage").
// Every other command runs the cheaper quick check when it opens the catalog.

#include "tools/cmd_check.hpp"

#include "core/error.hpp"
#include "db/catalog_check.hpp"

#include <fmt/core.h>

namespace bdisp::tools {
namespace {

class CheckCommand final : public Command {
public:
    CheckCommand() : Command("check", "run the full integrity check of a catalog (exit 0 sound, 1 damaged)") {
        m_app.add_option("--db", m_db, "catalog file (SQLite)")->required();
    }

    int run() override {
        const db::CatalogCheck c = db::check_catalog(m_db);
        if (!c.problems.empty()) {
            for (const auto& p : c.problems) say("{}: {}", m_db, p);
            throw DataError(
                fmt::format("the catalog {} is damaged: SQLite's integrity_check found {}{} problem(s); "
                            "restore it from a copy",
                            m_db, c.problems.size() >= 100 ? "at least " : "", c.problems.size()));
        }
        fmt::print("bdisp check: the catalog {} is sound (integrity_check ok on {} pages, {} bytes)\n", m_db, c.n_pages,
                   c.n_bytes);
        return 0;
    }

private:
    std::string m_db;
};

}  // namespace

std::unique_ptr<Command> make_check_command() { return std::make_unique<CheckCommand>(); }

}  // namespace bdisp::tools
