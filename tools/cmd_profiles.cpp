// bdisp profiles: the stored profiles of a site, one row per level (CSV) or one object per
// profile (JSON), so a person can look at what ingest made.

#include "tools/cmd_profiles.hpp"
#include "tools/options.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace bdisp::tools {
namespace {

class ProfilesCommand : public Command {
public:
    ProfilesCommand() : Command("profiles", "list the profiles stored in the catalog for a site (CSV or JSON)") {
        m_app.add_option("--db", m_db, "catalog file (SQLite)")->required();
        m_app.add_option("--site", m_site, "launch site name")->required();
        m_app.add_option("--kind", m_kind, "an (analyses) or fc (forecasts); default both")
            ->check(CLI::IsMember({"an", "fc"}));
        m_app.add_option("--step-h,--step", m_step_h, "forecast step, hours (0..10000; default every step)")
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--from", m_from, "first valid time, UTC (YYYY-MM-DD[THH:MM[:SS]][Z]), inclusive");
        m_app.add_option("--to", m_to, "last valid time, UTC, inclusive (a bare date means its 00:00)");
        m_app.add_flag("--incomplete", m_incomplete,
                       "list instead the profiles kept aside as incomplete, with what they miss");
        m_app.add_option("--format", m_format, "csv (one row per level) or json (one object per profile)")
            ->check(CLI::IsMember({"csv", "json"}))
            ->capture_default_str();
    }

protected:
    void validate() override {
        if (!m_from.empty()) m_query.valid_from = parse_time_flag(m_from, "--from");
        if (!m_to.empty()) m_query.valid_to = parse_time_flag(m_to, "--to");
        if (m_query.valid_from && m_query.valid_to && *m_query.valid_from > *m_query.valid_to)
            throw UsageError("--from " + m_from + " is after --to " + m_to);
        m_query.site = m_site;
        if (!m_kind.empty()) m_query.kind = m_kind == "an" ? ProfileKind::analysis : ProfileKind::forecast;
        if (m_step_h >= 0) m_query.step_h = m_step_h;
    }

public:
    int run() override {
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        if (m_incomplete) return list_incomplete(catalog);
        long n = 0;
        if (m_format == "csv") {
            std::fputs(
                "kind,base_utc,step_h,valid_utc,number,level_type,level,level_unit,pressure_pa,altitude_m,u_m_s,v_m_s,"
                "temperature_k\n",
                stdout);
            const std::int64_t site_id = catalog.require_site(m_site).id;
            catalog.for_each_profile(m_query, [&](const SiteProfile& p) {
                ++n;
                const std::string head =
                    fmt::format("{},{},{},{},{},{}", to_string(p.key.kind), format_iso8601(p.key.base_time),
                                p.key.step_h, format_iso8601(p.key.valid_time()), p.key.ensemble_number, p.level_type);
                // The GRIB level of each row, as the messages give it: isobaric levels in hPa from
                // 1 hPa up (isobaricInhPa), in Pa below (isobaricInPa); model level numbers.
                std::vector<double> model_levels;
                if (p.level_type == "hybrid") model_levels = catalog.model_level_numbers(site_id, p.key);
                for (std::size_t i = 0; i < p.levels.size(); ++i) {
                    const auto& l = p.levels[i];
                    std::string level, unit;
                    if (p.level_type == "hybrid") {
                        unit = "model_level";
                        // A hybrid profile holds every model level from the last of its PV
                        // coefficients (the lowest, the largest number) up to the highest one present,
                        // without a gap (ingest/profile_assembler), bottom-up: row i is the lowest
                        // level's number minus i.
                        if (!model_levels.empty() && model_levels.front() >= static_cast<double>(p.levels.size()))
                            level = fmt::format("{}", model_levels.front() - static_cast<double>(i));
                    } else if (l.pressure_pa >= 100.0) {
                        level = fmt::format("{}", l.pressure_pa / 100.0), unit = "hPa";
                    } else {
                        level = fmt::format("{}", l.pressure_pa), unit = "Pa";
                    }
                    fmt::print("{},{},{},{},{},{},{},{}\n", head, level, unit, l.pressure_pa, l.altitude_m, l.u_m_s,
                               l.v_m_s, l.temperature_k);
                }
            });
        } else {
            // One JSON array, written profile by profile so memory does not grow with the catalog.
            std::fputs("[", stdout);
            catalog.for_each_profile(m_query, [&](const SiteProfile& p) {
                nlohmann::json levels = nlohmann::json::array();
                for (const auto& l : p.levels)
                    levels.push_back({{"pressure_pa", l.pressure_pa},
                                      {"altitude_m", l.altitude_m},
                                      {"u_m_s", l.u_m_s},
                                      {"v_m_s", l.v_m_s},
                                      {"temperature_k", l.temperature_k}});
                const nlohmann::json j = {
                    {"kind", to_string(p.key.kind)},   {"base_utc", format_iso8601(p.key.base_time)},
                    {"step_h", p.key.step_h},          {"valid_utc", format_iso8601(p.key.valid_time())},
                    {"number", p.key.ensemble_number}, {"level_type", p.level_type},
                    {"n_levels", p.levels.size()},     {"levels", levels}};
                fmt::print("{}\n{}", n++ == 0 ? "" : ",", j.dump());
            });
            std::fputs(n == 0 ? "]\n" : "\n]\n", stdout);
        }
        if (n == 0) say("no profiles of site '{}' match in {}", m_site, m_db);
        return 0;
    }

private:
    int list_incomplete(db::Catalog& catalog) {
        const db::Site site = catalog.require_site(m_site);
        nlohmann::json rows = nlohmann::json::array();
        if (m_format == "csv") std::fputs("kind,base_utc,step_h,valid_utc,number,missing\n", stdout);
        for (const auto& inc : catalog.incomplete_profiles(site.id)) {
            const auto& k = inc.key;
            if (m_query.kind && k.kind != *m_query.kind) continue;
            if (m_query.step_h && k.step_h != *m_query.step_h) continue;
            if (m_query.valid_from && k.valid_time() < *m_query.valid_from) continue;
            if (m_query.valid_to && k.valid_time() > *m_query.valid_to) continue;
            if (m_format == "csv") {
                // The missing text has commas: quote it (RFC 4180; it holds no quotes).
                fmt::print("{},{},{},{},{},\"{}\"\n", to_string(k.kind), format_iso8601(k.base_time), k.step_h,
                           format_iso8601(k.valid_time()), k.ensemble_number, inc.missing);
            } else {
                rows.push_back({{"kind", to_string(k.kind)},
                                {"base_utc", format_iso8601(k.base_time)},
                                {"step_h", k.step_h},
                                {"valid_utc", format_iso8601(k.valid_time())},
                                {"number", k.ensemble_number},
                                {"missing", inc.missing}});
            }
        }
        if (m_format == "json") fmt::print("{}\n", rows.dump(1));
        return 0;
    }

    bool m_incomplete = false;
    std::string m_db;
    std::string m_site;
    std::string m_kind;
    double m_step_h = -1.0;
    std::string m_from;
    std::string m_to;
    std::string m_format = "csv";
    db::ProfileQuery m_query;
};

}  // namespace

std::unique_ptr<Command> make_profiles_command() { return std::make_unique<ProfilesCommand>(); }

}  // namespace bdisp::tools
