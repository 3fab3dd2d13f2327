#include "model/trajectory_csv.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "model/ascent_simulator.hpp"
#include "model/balloon.hpp"
#include "model/sensitivity.hpp"

#include <fmt/core.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

namespace bdisp::model {

std::vector<std::string> split_csv_line(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::stringstream ss(line);
    while (std::getline(ss, cell, ',')) {
        while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
        while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
        out.push_back(cell);
    }
    if (!line.empty() && line.back() == ',') out.emplace_back();
    return out;
}

TrajectoryTable read_trajectory_csv(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot open the trajectory {}", path.string()));
    std::string line;
    if (!std::getline(in, line)) throw DataError(fmt::format("{} is empty: no header row", path.string()));
    const auto header = split_csv_line(line);
    std::map<std::string, std::size_t> col;
    for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
    // Files written before the CSV columns took the unit suffix of the rest (u_m_s) say "mps".
    for (const char* v : {"v_east", "v_north", "v_up"})
        if (const auto old = col.find(std::string(v) + "_mps"); old != col.end() && !col.count(std::string(v) + "_m_s"))
            col[std::string(v) + "_m_s"] = old->second;
    TrajectoryTable t;
    const std::vector<std::pair<const char*, std::vector<double>*>> required{
        {"time_s", &t.time_s},     {"altitude_m", &t.altitude_m}, {"lat_deg", &t.lat_deg},
        {"lon_deg", &t.lon_deg},   {"v_east_m_s", &t.v_east_m_s}, {"v_north_m_s", &t.v_north_m_s},
        {"v_up_m_s", &t.v_up_m_s}, {"t_air_k", &t.t_air_k},       {"p_air_pa", &t.p_air_pa}};
    std::string missing;
    for (const auto& [name, _] : required)
        if (!col.count(name)) missing += std::string(missing.empty() ? "" : ", ") + name;
    if (!missing.empty())
        throw DataError(
            fmt::format("{} lacks the column(s) {} (needed: time_s, altitude_m, lat_deg, lon_deg, "
                        "v_east_m_s, v_north_m_s, v_up_m_s, t_air_k, p_air_pa)",
                        path.string(), missing));
    const std::vector<std::pair<const char*, std::vector<double>*>> optional{
        {"dvz_dp", &t.dvz_dp}, {"dvz_dt", &t.dvz_dt}, {"dvz_dm", &t.dvz_dm}};
    const int n_optional = static_cast<int>(col.count("dvz_dp") + col.count("dvz_dt") + col.count("dvz_dm"));
    if (n_optional != 0 && n_optional != 3)
        throw DataError(
            fmt::format("{} has only some of dvz_dp, dvz_dt, dvz_dm: give all three or none", path.string()));
    const bool sensitivities = n_optional == 3;
    long row = 1;
    while (std::getline(in, line)) {
        ++row;
        if (line.empty() || line == "\r") continue;
        const auto cells = split_csv_line(line);
        auto value = [&](const char* name, bool allow_empty) {
            const std::size_t c = col.at(name);
            const std::string cell = c < cells.size() ? cells[c] : "";
            if (cell.empty() && allow_empty) return std::nan("");
            double v = 0;
            const auto [p, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
            if (ec != std::errc() || p != cell.data() + cell.size() || !std::isfinite(v))
                throw DataError(
                    fmt::format("{}: row {}, column {}: '{}' is not a number", path.string(), row, name, cell));
            return v;
        };
        for (const auto& [name, vec] : required) vec->push_back(value(name, false));
        if (sensitivities)
            for (const auto& [name, vec] : optional) vec->push_back(value(name, true));
        if (col.count("gas_mass_kg")) t.gas_mass_kg.push_back(value("gas_mass_kg", false));
        if (col.count("t_gas_k")) t.t_gas_k.push_back(value("t_gas_k", false));
        if (const auto c = col.find("time_utc"); c != col.end()) {
            const std::string cell = c->second < cells.size() ? cells[c->second] : "";
            const double launch =
                parse_iso8601_fractional(cell, fmt::format("{}: row {}, column time_utc", path.string(), row)) -
                t.time_s.back();
            // One launch for every row, to the millisecond the column is written with.
            if (t.launch_utc_s && std::abs(launch - *t.launch_utc_s) > 1.5e-3)
                throw DataError(fmt::format("{}: row {}: time_utc {} is not the launch ({}) plus time_s {}",
                                            path.string(), row, cell, format_iso8601_ms(*t.launch_utc_s),
                                            t.time_s.back()));
            if (!t.launch_utc_s) t.launch_utc_s = launch;
        }
    }
    if (t.size() < 2) throw DataError(fmt::format("{} has fewer than two trajectory rows", path.string()));
    return t;
}

TrajectoryTable to_table(const std::vector<TrajectoryPoint>& points, const std::vector<Sensitivity>& sensitivities) {
    TrajectoryTable t;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        t.time_s.push_back(p.time_s);
        t.altitude_m.push_back(p.altitude_m);
        t.lat_deg.push_back(p.lat_deg);
        t.lon_deg.push_back(p.lon_deg);
        t.v_east_m_s.push_back(p.v_east_m_s);
        t.v_north_m_s.push_back(p.v_north_m_s);
        t.v_up_m_s.push_back(p.v_up_m_s);
        t.t_air_k.push_back(p.t_air_k);
        t.p_air_pa.push_back(p.p_air_pa);
        t.gas_mass_kg.push_back(p.gas_mass_kg);
        if (i < sensitivities.size()) {
            t.dvz_dp.push_back(sensitivities[i].dvz_dp);
            t.dvz_dt.push_back(sensitivities[i].dvz_dt);
            t.dvz_dm.push_back(sensitivities[i].dvz_dm);
        }
    }
    if (t.dvz_dp.size() != t.size()) t.dvz_dp.clear(), t.dvz_dt.clear(), t.dvz_dm.clear();
    return t;
}

void add_analytic_sensitivities(TrajectoryTable& t, const Balloon& balloon) {
    std::vector<TrajectoryPoint> points(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
        TrajectoryPoint& p = points[i];
        p.time_s = t.time_s[i];
        p.altitude_m = t.altitude_m[i];
        p.t_air_k = t.t_air_k[i];
        p.p_air_pa = t.p_air_pa[i];
        p.t_gas_k = t.t_gas_k.empty() ? t.t_air_k[i] : t.t_gas_k[i];
        p.gas_mass_kg = t.gas_mass_kg.empty() ? balloon.gas_mass_kg : t.gas_mass_kg[i];
    }
    const auto s = analytic_sensitivities(balloon, points, std::numeric_limits<double>::infinity());
    t.dvz_dp.resize(t.size());
    t.dvz_dt.resize(t.size());
    t.dvz_dm.resize(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
        t.dvz_dp[i] = s[i].dvz_dp;
        t.dvz_dt[i] = s[i].dvz_dt;
        t.dvz_dm[i] = s[i].dvz_dm;
    }
}

RowRange ascending_rows(const TrajectoryTable& t) {
    RowRange r;
    while (r.first < t.size() && !(t.v_up_m_s[r.first] > 0.0)) ++r.first;
    r.last = r.first;
    while (r.last < t.size() && t.v_up_m_s[r.last] > 0.0 &&
           (r.last == r.first || t.altitude_m[r.last] > t.altitude_m[r.last - 1]))
        ++r.last;
    return r;
}

}  // namespace bdisp::model
