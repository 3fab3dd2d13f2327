#pragma once
// The content of a catalog by site, as sorted lines, for comparing a catalog built by one run of
// several sites (ingest --sites) or of several processes (mpirun) with catalogs built by separate
// serial runs. Left out, because they say when and by which run a row was written, not what it
// holds: sources.ingested_at, sources.run_id, sources.mtime (the same file, read by both), row
// ids, the runs table. Everything else of sites, sources, site_values, profiles and
// incomplete_profiles is compared, values to the bit (hex of the REAL).

#include "db/catalog.hpp"
#include "db/statement.hpp"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::test {

inline std::vector<std::string> site_content_lines(const std::filesystem::path& catalog_path) {
    db::Catalog cat(catalog_path, db::OpenMode::read_only);
    std::vector<std::string> out;
    auto rows = [&](const char* title, int n_cols, const std::string& sql) {
        db::Statement st(cat.database(), sql);
        while (st.step()) {
            std::string line = title;
            for (int c = 0; c < n_cols; ++c) line += " | " + st.column_text(c);
            out.push_back(std::move(line));
        }
    };
    rows("site", 3, "SELECT name, lat_deg, lon_deg FROM sites");
    rows("source", 12,
         "SELECT t.name, path, size_bytes, content_hash, decode_options, status, n_messages, n_used, n_skipped, "
         "coalesce(error_text, ''), coalesce(notes, ''), coalesce(quick_hash, '') FROM sources JOIN sites t USING "
         "(site_id)");
    rows("value", 12,
         "SELECT t.name, s.path, v.kind, v.base_time, v.step_h, v.ensemble_number, v.level_type, v.level, "
         "v.variable, printf('%!.17g', v.value), v.message_index, coalesce(hex(p.pv), '') "
         "FROM site_values v JOIN sources s USING (source_id) JOIN sites t ON t.site_id = v.site_id "
         "LEFT JOIN pv_arrays p USING (pv_id)");
    rows("profile", 9,
         "SELECT t.name, kind, base_time, step_h, ensemble_number, valid_time, level_type, n_levels, hex(levels) "
         "FROM profiles JOIN sites t USING (site_id)");
    rows("incomplete", 7,
         "SELECT t.name, kind, base_time, step_h, ensemble_number, valid_time, missing FROM incomplete_profiles "
         "JOIN sites t USING (site_id)");
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace bdisp::test
