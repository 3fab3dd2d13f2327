// bdisp sources: the files ingested for a site, with their status and, for failed ones, the error;
// for the others, the notes on what they hold that is not stored.

#include "tools/cmd_sources.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "db/catalog.hpp"

#include <fmt/core.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace bdisp::tools {
namespace {

std::string csv_cell(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
    return out + "\"";
}

class SourcesCommand final : public Command {
public:
    SourcesCommand() : Command("sources", "the files ingested for a site: status, messages, error") {
        m_app.description(
            "Lists the sources rows of a catalog for one site: path, status (ok or failed), size, messages\n"
            "(in the file, used, skipped), the ingest time and, for a failed file, the error that ingest stored;\n"
            "for a file ingested, the notes on what it holds that is not stored (a wanted field whose bitmap masks\n"
            "the site, a file of fields bdisp does not use), one sentence each.\n"
            "Exit status 0 even when some files failed (this command only reports).");
        m_app.add_option("--db", m_db, "catalog file (SQLite)")->required();
        m_app.add_option("--site", m_site, "launch site name")->required();
        m_app.add_option("--status", m_status, "only ok or only failed files")->check(CLI::IsMember({"ok", "failed"}));
        m_app.add_option("--format", m_format, "table, csv or json")
            ->check(CLI::IsMember({"table", "csv", "json"}))
            ->capture_default_str();
    }

    int run() override {
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        const db::Site site = catalog.require_site(m_site);
        const auto sources = catalog.sources(site.id);
        nlohmann::ordered_json rows = nlohmann::ordered_json::array();
        long n_ok = 0, n_failed = 0;
        if (m_format == "csv")
            std::fputs("path,status,size_bytes,n_messages,n_used,n_skipped,ingested_at,error,notes\n", stdout);
        for (const auto& [path, s] : sources) {
            (s.status == "ok" ? n_ok : n_failed) += 1;
            if (!m_status.empty() && s.status != m_status) continue;
            if (m_format == "json")
                rows.push_back({{"path", path},
                                {"status", s.status},
                                {"size_bytes", s.file.size_bytes},
                                {"n_messages", s.n_messages},
                                {"n_used", s.n_used},
                                {"n_skipped", s.n_skipped},
                                {"ingested_at", format_iso8601(s.ingested_at)},
                                {"error", s.error_text},
                                {"notes", s.notes}});
            else if (m_format == "csv")
                fmt::print("{},{},{},{},{},{},{},{},{}\n", csv_cell(path), s.status, s.file.size_bytes, s.n_messages,
                           s.n_used, s.n_skipped, format_iso8601(s.ingested_at), csv_cell(s.error_text),
                           csv_cell(fmt::format("{}", fmt::join(s.notes, " | "))));
            else {
                fmt::print("{:<6} {:>6} msgs {:>6} used  {}{}\n", s.status, s.n_messages, s.n_used, path,
                           s.error_text.empty() ? "" : "\n       error: " + s.error_text);
                for (const auto& n : s.notes) fmt::print("       note: {}\n", n);
            }
        }
        if (m_format == "json") fmt::print("{}\n", rows.dump(2));
        say("{} file(s) for site '{}': {} ok, {} failed", sources.size(), m_site, n_ok, n_failed);
        return 0;
    }

private:
    std::string m_db, m_site, m_status, m_format = "table";
};

}  // namespace

std::unique_ptr<Command> make_sources_command() { return std::make_unique<SourcesCommand>(); }

}  // namespace bdisp::tools
