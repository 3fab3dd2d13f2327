#pragma once
// The sites of `bdisp ingest --sites FILE`: a CSV with a header row naming the columns name,
// lat_deg and lon_deg (lat and lon accepted), any order, other columns ignored.

#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::tools {

struct SiteRow {
    std::string name;
    double lat_deg = 0.0;  ///< -90..90
    double lon_deg = 0.0;  ///< -180..360, either convention
};

/// The rows of the file, in file order (blank lines skipped). Throws DataError with one sentence
/// naming the file and the line at fault: a missing column, an empty name, a number that is not
/// one or out of range, a name given twice, no row at all.
std::vector<SiteRow> read_site_list(const std::filesystem::path& path);

}  // namespace bdisp::tools
