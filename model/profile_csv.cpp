#include "model/profile_csv.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/physical_limits.hpp"

#include <fmt/core.h>

#include <charconv>
#include <fstream>
#include <initializer_list>
#include <map>
#include <optional>
#include <sstream>
#include <string>

namespace bdisp::model {
namespace {

std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream ss(line);
    while (std::getline(ss, cell, ',')) {
        while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
        while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
        out.push_back(cell);
    }
    return out;
}

struct Table {
    std::string file;
    std::vector<std::string> header;
    std::vector<std::pair<std::size_t, std::vector<std::string>>> rows;  // line number, cells

    std::size_t column(const std::string& name) const {
        for (std::size_t i = 0; i < header.size(); ++i)
            if (header[i] == name) return i;
        throw DataError(fmt::format("{}: the column '{}' is missing from the header", file, name));
    }
    bool has(const std::string& name) const {
        for (const auto& h : header)
            if (h == name) return true;
        return false;
    }
    // The column of the first of `names` the header has: the current name, then the names older files use.
    std::optional<std::size_t> find(std::initializer_list<const char*> names) const {
        for (const char* name : names)
            if (has(name)) return column(name);
        return std::nullopt;
    }
    double number(std::size_t row, std::size_t col) const {
        const auto& [line, cells] = rows[row];
        if (col >= cells.size())
            throw DataError(fmt::format("{}:{}: the column '{}' is empty", file, line, header[col]));
        const std::string& s = cells[col];
        double x = 0.0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size())
            throw DataError(fmt::format("{}:{}: the column '{}' holds '{}', not a number", file, line, header[col], s));
        return x;
    }
};

Table read_table(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot open the profile file '{}'", path.string()));
    Table t;
    t.file = path.string();
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
        ++n;
        if (line.empty() || line[0] == '#' || line == "\r") continue;
        if (t.header.empty())
            t.header = split(line);
        else
            t.rows.emplace_back(n, split(line));
    }
    if (t.header.empty()) throw DataError(fmt::format("{}: the file is empty", t.file));
    if (t.rows.size() < 2) throw DataError(fmt::format("{}: a profile needs at least two rows", t.file));
    return t;
}

}  // namespace

WindProfile read_wind_profile_csv(const std::filesystem::path& path) {
    const Table t = read_table(path);
    const std::size_t cz = t.column("altitude_m"), cu = t.column("u_m_s"), cv = t.column("v_m_s");
    std::vector<WindLevel> levels;
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
        levels.push_back({t.number(i, cz), t.number(i, cu), t.number(i, cv)});
        const WindLevel& l = levels.back();
        if (const std::string problem = wind_level_problem(l); !problem.empty())
            throw DataError(fmt::format("{}:{}: {}", t.file, t.rows[i].first, problem));
    }
    try {
        return WindProfile(std::move(levels));
    } catch (const DataError& e) {
        throw DataError(fmt::format("{}: {}", t.file, e.what()));
    }
}

std::vector<SiteProfile> read_site_profiles_csv(const std::filesystem::path& path) {
    const Table t = read_table(path);
    const std::size_t cz = t.column("altitude_m"), cp = t.column("pressure_pa"), ct = t.column("temperature_k"),
                      cu = t.column("u_m_s"), cv = t.column("v_m_s");
    // valid_utc (`bdisp profiles` wrote valid_time before every UTC time column ended in _utc).
    const std::optional<std::size_t> time_column = t.find({"valid_utc", "valid_time"});
    const bool timed = time_column.has_value();
    const std::size_t ctime = time_column.value_or(0);
    // A listing of `bdisp profiles --format csv` names the run of every row: one run per valid time,
    // or the levels of two runs would be mixed into one profile.
    std::vector<std::size_t> run_columns;
    for (const auto& names : {std::initializer_list<const char*>{"kind"}, {"base_utc", "base_time"}, {"number"}})
        if (const auto c = t.find(names)) run_columns.push_back(*c);
    std::map<UtcSeconds, std::string> run_of_time;
    std::map<UtcSeconds, SiteProfile> by_time;
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
        UtcSeconds valid = 0;
        if (timed) {
            const auto& [line, cells] = t.rows[i];
            if (ctime >= cells.size())
                throw DataError(fmt::format("{}:{}: the column '{}' is empty", t.file, line, t.header[ctime]));
            valid = parse_iso8601(cells[ctime], fmt::format("{}:{} {}", t.file, line, t.header[ctime]));
        }
        if (!run_columns.empty()) {
            const auto& [line, cells] = t.rows[i];
            std::string run;
            for (std::size_t c : run_columns) run += (c < cells.size() ? cells[c] : std::string()) + " ";
            const auto [it, fresh] = run_of_time.emplace(valid, run);
            if (!fresh && it->second != run)
                throw DataError(
                    fmt::format("{}:{}: the valid time {} has rows of two runs ({}and {}); a profile "
                                "file holds one run (one kind, base time and member) per valid time",
                                t.file, line, format_iso8601(valid), it->second, run));
        }
        auto& prof = by_time[valid];
        prof.key.kind = ProfileKind::forecast;
        prof.key.base_time = valid;
        prof.level_type = "csv";
        prof.levels.push_back({t.number(i, cp), t.number(i, cz), t.number(i, cu), t.number(i, cv), t.number(i, ct)});
        if (const std::string problem = profile_level_problem(prof.levels.back()); !problem.empty())
            throw DataError(fmt::format("{}:{}: {}", t.file, t.rows[i].first, problem));
    }
    std::vector<SiteProfile> out;
    out.reserve(by_time.size());
    for (auto& [time, p] : by_time) out.push_back(std::move(p));
    return out;
}

}  // namespace bdisp::model
