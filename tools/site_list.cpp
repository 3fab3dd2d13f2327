#include "tools/site_list.hpp"

#include "core/error.hpp"
#include "model/trajectory_csv.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>

namespace bdisp::tools {

std::vector<SiteRow> read_site_list(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot read the site list {}", path.string()));
    std::string line;
    long line_no = 0;
    std::vector<std::string> header;
    while (header.empty() && std::getline(in, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") != std::string::npos) header = model::split_csv_line(line);
    }
    if (header.empty())
        throw DataError(
            fmt::format("the site list {} is empty: it needs a header row name,lat_deg,lon_deg", path.string()));
    auto column = [&](std::initializer_list<const char*> names) -> std::optional<std::size_t> {
        for (const char* n : names)
            for (std::size_t i = 0; i < header.size(); ++i)
                if (header[i] == n) return i;
        return std::nullopt;
    };
    const auto c_name = column({"name", "site"});
    const auto c_lat = column({"lat_deg", "lat"});
    const auto c_lon = column({"lon_deg", "lon"});
    if (!c_name || !c_lat || !c_lon)
        throw DataError(
            fmt::format("the site list {}, line {}: the header lacks the column {} (needed: name, lat_deg, "
                        "lon_deg; lat and lon are accepted)",
                        path.string(), line_no,
                        !c_name  ? "name"
                        : !c_lat ? "lat_deg"
                                 : "lon_deg"));
    std::vector<SiteRow> rows;
    std::map<std::string, long> seen;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        const auto cells = model::split_csv_line(line);
        auto cell = [&](std::size_t c, const char* what) -> const std::string& {
            if (c >= cells.size())
                throw DataError(fmt::format("the site list {}, line {}: it has {} cells, no {}", path.string(), line_no,
                                            cells.size(), what));
            return cells[c];
        };
        auto number = [&](std::size_t c, const char* what, double lo, double hi) {
            const std::string& text = cell(c, what);
            char* end = nullptr;
            errno = 0;
            const double x = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size() || errno != 0 || !std::isfinite(x))
                throw DataError(fmt::format("the site list {}, line {}: the {} '{}' is not a number", path.string(),
                                            line_no, what, text));
            if (x < lo || x > hi)
                throw DataError(fmt::format("the site list {}, line {}: the {} {} is outside {}..{} degrees",
                                            path.string(), line_no, what, text, lo, hi));
            return x;
        };
        SiteRow r;
        r.name = cell(*c_name, "name");
        if (r.name.empty())
            throw DataError(fmt::format("the site list {}, line {}: the name is empty", path.string(), line_no));
        r.lat_deg = number(*c_lat, "latitude", -90.0, 90.0);
        r.lon_deg = number(*c_lon, "longitude", -180.0, 360.0);
        if (const auto it = seen.find(r.name); it != seen.end())
            throw DataError(fmt::format("the site list {}, line {}: the site '{}' is also on line {}", path.string(),
                                        line_no, r.name, it->second));
        seen[r.name] = line_no;
        rows.push_back(std::move(r));
    }
    if (rows.empty()) throw DataError(fmt::format("the site list {} has a header but no site", path.string()));
    return rows;
}

}  // namespace bdisp::tools
