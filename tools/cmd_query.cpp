// bdisp query: the error models stored by bdisp stats, as a table, CSV or JSON, optionally with
// the empirical and fitted autocorrelation curves and the history of replaced models.

#include "tools/cmd_query.hpp"

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/error_models.hpp"
#include "stats/variable.hpp"
#include "tools/options.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <sstream>

namespace bdisp::tools {
namespace {

nlohmann::json nullable(const std::optional<double>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); }

std::string csv_num(const std::optional<double>& x) { return x ? fmt::format("{}", *x) : ""; }

const char* r0_unit(const std::string& variable) {
    if (variable == "t") return "K2";
    if (variable == "p") return "Pa2";
    return "m2/s2";
}

class QueryCommand final : public Command {
public:
    QueryCommand() : Command("query", "print the error models stored in the catalog (table, CSV or JSON)") {
        m_app.add_option("--db", m_db, "catalog file (SQLite)")->required();
        m_app.add_option("--site", m_site, "launch site name; default every site");
        m_app.add_option("--lead-h,--lead", m_lead_h, "lead time, hours (0..10000); default every lead")
            ->check(number_range(0.0, max_lead_h));
        m_app.add_option("--var", m_vars, "variables, comma-separated: u, v (m/s), t (K), p (Pa at fixed altitude)");
        m_app.add_option("--estimator", m_estimator, "levels or grid; default both")
            ->check(CLI::IsMember({"levels", "grid"}));
        m_app.add_option("--options", m_option_key, "only this option set (the option_key column)");
        m_app.add_flag("--acf", m_acf, "add the empirical autocorrelation (lag_m, r, n_products) and the fitted curve");
        m_app.add_flag("--temporal", m_temporal,
                       "the correlation in time instead: per lead and variable tau_h of rho(dt) = exp(-dt/tau) between "
                       "a run's steps at fixed altitude, its 95% interval, and (with --acf) the points rho(lag_h)");
        m_app.add_flag("--history", m_history, "also the models replaced by later runs (current = 0)");
        m_app.add_option("--format", m_format, "table, csv or json")
            ->check(CLI::IsMember({"table", "csv", "json"}))
            ->capture_default_str();
    }

protected:
    void validate() override {
        m_query.site = m_site;
        if (m_lead_h >= 0) m_query.lead_h = m_lead_h;
        if (!m_vars.empty()) {
            std::stringstream ss(m_vars);
            std::string item;
            while (std::getline(ss, item, ',')) {
                if (!stats::parse_variable(item))
                    throw UsageError("--var: '" + item + "' is not a variable (u, v, t or p)");
                m_query.variables.push_back(item);
            }
        }
        if (!m_estimator.empty()) m_query.estimator = m_estimator;
        if (!m_option_key.empty()) m_query.option_key = m_option_key;
        m_query.history = m_history;
        m_query.with_acf = m_acf;
    }

public:
    int run() override {
        db::Catalog catalog(m_db, db::OpenMode::read_only);
        if (m_temporal) {
            const auto t = db::temporal_models(catalog, m_query);
            if (m_format == "json")
                print_temporal_json(t);
            else if (m_format == "csv")
                print_temporal_csv(t);
            else
                print_temporal_table(t);
            if (t.empty())
                say("no {}temporal models match in {}{}", m_history ? "" : "current ", m_db,
                    catalog.schema_version() < 3 ? " (the catalog has none yet: run bdisp stats)" : "");
            return 0;
        }
        const auto models = db::error_models(catalog, m_query);
        if (m_format == "json")
            print_json(models);
        else if (m_format == "csv")
            print_csv(models);
        else
            print_table(models);
        // Nothing to show is a data error, as for plot, disperse and montecarlo (exit 1); the empty
        // table, CSV header or JSON array is still printed for scripts.
        if (models.empty())
            throw DataError(
                fmt::format("no {}error models match in {}{}", m_history ? "" : "current ", m_db,
                            catalog.schema_version() < 2 ? " (the catalog has none yet: run bdisp stats)" : ""));
        return 0;
    }

private:
    void print_json(const std::vector<db::StoredErrorModel>& models) const {
        nlohmann::json rows = nlohmann::json::array();
        for (const auto& m : models) {
            nlohmann::json j = {{"site", m.site},
                                {"lead_h", m.lead_h},
                                {"variable", m.variable},
                                {"estimator", m.estimator},
                                {"r0", m.r0},
                                {"r0_unit", r0_unit(m.variable)},
                                {"z_m", m.z_m},
                                {"r0_ci", {nullable(m.r0_ci_lo), nullable(m.r0_ci_hi)}},
                                {"z_ci", {nullable(m.z_ci_lo_m), nullable(m.z_ci_hi_m)}},
                                {"pairs", m.n_pairs},
                                {"from_utc", format_iso8601(m.from)},
                                {"to_utc", format_iso8601(m.to)},
                                {"fit_rmse", m.fit_rmse},
                                {"n_bootstrap", m.n_bootstrap},
                                {"n_bootstrap_failed", m.n_bootstrap_failed},
                                {"run", m.run_id},
                                {"run_started_at", format_iso8601(m.run_started_at)},
                                {"current", m.current},
                                {"option_key", m.option_key}};
            if (m_acf) {
                nlohmann::json lag = nlohmann::json::array(), r = nlohmann::json::array(), n = nlohmann::json::array(),
                               fit = nlohmann::json::array();
                for (const auto& p : m.acf) {
                    lag.push_back(p.lag_m);
                    r.push_back(nullable(p.r));
                    n.push_back(p.n_products);
                    fit.push_back(p.r_fit);
                }
                j["empirical"] = {{"lag_m", lag}, {"r", r}, {"n_products", n}};
                j["fitted"] = {{"lag_m", lag}, {"r", fit}};
            }
            rows.push_back(std::move(j));
        }
        fmt::print("{}\n", rows.dump(1));
    }

    void print_csv(const std::vector<db::StoredErrorModel>& models) const {
        std::string head =
            "site,lead_h,variable,estimator,r0,z_m,r0_ci_lo,r0_ci_hi,z_ci_lo_m,z_ci_hi_m,pairs,from_utc,to_utc,fit_"
            "rmse,run,"
            "current,option_key";
        if (m_acf) head += ",lag_m,r,n_products,r_fit";
        fmt::print("{}\n", head);
        for (const auto& m : models) {
            const std::string row =
                fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"", m.site, m.lead_h, m.variable,
                            m.estimator, m.r0, m.z_m, csv_num(m.r0_ci_lo), csv_num(m.r0_ci_hi), csv_num(m.z_ci_lo_m),
                            csv_num(m.z_ci_hi_m), m.n_pairs, format_iso8601(m.from), format_iso8601(m.to), m.fit_rmse,
                            m.run_id, m.current ? 1 : 0, m.option_key);
            if (!m_acf) {
                fmt::print("{}\n", row);
                continue;
            }
            for (const auto& p : m.acf)
                fmt::print("{},{},{},{},{}\n", row, p.lag_m, csv_num(p.r), p.n_products, p.r_fit);
        }
    }

    void print_table(const std::vector<db::StoredErrorModel>& models) const {
        std::vector<std::string> keys;  // the option sets, numbered in the last column
        for (const auto& m : models)
            if (std::find(keys.begin(), keys.end(), m.option_key) == keys.end()) keys.push_back(m.option_key);
        const auto key_number = [&](const std::string& k) {
            return std::find(keys.begin(), keys.end(), k) - keys.begin() + 1;
        };
        fmt::print(
            "{:<12} {:>6} {:>3} {:>7} {:>12} {:>6} {:>25} {:>9} {:>17} {:>6} {:>10} {:>10} {:>10} {:>4} {:>4} {}\n",
            "site", "lead_h", "var", "estim", "r0", "unit", "r0_ci", "z_m", "z_ci", "pairs", "from", "to", "fit_rmse",
            "run", "opts", m_history ? "current" : "");
        const auto ci = [](const std::optional<double>& lo, const std::optional<double>& hi, int digits) {
            if (!lo || !hi) return std::string("[-]");
            return fmt::format("[{:.{}g}, {:.{}g}]", *lo, digits, *hi, digits);
        };
        for (const auto& m : models) {
            fmt::print(
                "{:<12} {:>6g} {:>3} {:>7} {:>12.5g} {:>6} {:>25} {:>9.1f} {:>17} {:>6} {:>10} {:>10} {:>10.3g} "
                "{:>4} {:>4} {}\n",
                m.site, m.lead_h, m.variable, m.estimator, m.r0, r0_unit(m.variable), ci(m.r0_ci_lo, m.r0_ci_hi, 5),
                m.z_m, ci(m.z_ci_lo_m, m.z_ci_hi_m, 5), m.n_pairs, format_iso8601(m.from).substr(0, 10),
                format_iso8601(m.to).substr(0, 10), m.fit_rmse, m.run_id, key_number(m.option_key),
                m_history ? (m.current ? "yes" : "no") : "");
            if (m_acf) {
                fmt::print("    {:>10} {:>14} {:>12} {:>14}\n", "lag_m", "r", "n_products", "r_fit");
                for (const auto& p : m.acf)
                    fmt::print("    {:>10.1f} {:>14} {:>12g} {:>14.6g}\n", p.lag_m,
                               p.r ? fmt::format("{:.6g}", *p.r) : "-", p.n_products, p.r_fit);
            }
        }
        for (std::size_t i = 0; i < keys.size(); ++i) fmt::print("option set {}: {}\n", i + 1, keys[i]);
    }

    void print_temporal_json(const std::vector<db::StoredTemporalModel>& models) const {
        nlohmann::json rows = nlohmann::json::array();
        for (const auto& m : models) {
            nlohmann::json j = {{"site", m.site},
                                {"lead_h", m.lead_h},
                                {"variable", m.variable},
                                {"tau_h", m.tau_h},
                                {"tau_ci_h", {nullable(m.tau_ci_lo_h), nullable(m.tau_ci_hi_h)}},
                                {"runs", m.n_runs},
                                {"from_utc", format_iso8601(m.from)},
                                {"to_utc", format_iso8601(m.to)},
                                {"fit_rmse", m.fit_rmse},
                                {"n_bootstrap", m.n_bootstrap},
                                {"n_bootstrap_failed", m.n_bootstrap_failed},
                                {"run", m.run_id},
                                {"current", m.current},
                                {"option_key", m.option_key}};
            if (m_acf) {
                nlohmann::json lag = nlohmann::json::array(), rho = nlohmann::json::array(),
                               n = nlohmann::json::array(), fit = nlohmann::json::array();
                for (const auto& p : m.points) {
                    lag.push_back(p.lag_h);
                    rho.push_back(nullable(p.rho));
                    n.push_back(p.n_pairs);
                    fit.push_back(p.rho_fit);
                }
                j["empirical"] = {{"lag_h", lag}, {"rho", rho}, {"n_pairs", n}};
                j["fitted"] = {{"lag_h", lag}, {"rho", fit}};
            }
            rows.push_back(std::move(j));
        }
        fmt::print("{}\n", rows.dump(1));
    }

    void print_temporal_csv(const std::vector<db::StoredTemporalModel>& models) const {
        std::string head =
            "site,lead_h,variable,tau_h,tau_ci_lo_h,tau_ci_hi_h,runs,from_utc,to_utc,fit_rmse,run,current,option_key";
        if (m_acf) head += ",lag_h,rho,n_pairs,rho_fit";
        fmt::print("{}\n", head);
        for (const auto& m : models) {
            const std::string row =
                fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"", m.site, m.lead_h, m.variable, m.tau_h,
                            csv_num(m.tau_ci_lo_h), csv_num(m.tau_ci_hi_h), m.n_runs, format_iso8601(m.from),
                            format_iso8601(m.to), m.fit_rmse, m.run_id, m.current ? 1 : 0, m.option_key);
            if (!m_acf) {
                fmt::print("{}\n", row);
                continue;
            }
            for (const auto& p : m.points)
                fmt::print("{},{},{},{},{}\n", row, p.lag_h, csv_num(p.rho), p.n_pairs, p.rho_fit);
        }
    }

    void print_temporal_table(const std::vector<db::StoredTemporalModel>& models) const {
        fmt::print("{:<12} {:>6} {:>3} {:>9} {:>19} {:>6} {:>10} {:>10} {:>9} {:>4} {}\n", "site", "lead_h", "var",
                   "tau_h", "tau_ci_h", "runs", "from", "to", "fit_rmse", "run", m_history ? "current" : "");
        for (const auto& m : models) {
            const std::string ci = m.tau_ci_lo_h && m.tau_ci_hi_h
                                       ? fmt::format("[{:.1f}, {:.1f}]", *m.tau_ci_lo_h, *m.tau_ci_hi_h)
                                       : std::string("[-]");
            fmt::print("{:<12} {:>6g} {:>3} {:>9.1f} {:>19} {:>6} {:>10} {:>10} {:>9.3g} {:>4} {}\n", m.site, m.lead_h,
                       m.variable, m.tau_h, ci, m.n_runs, format_iso8601(m.from).substr(0, 10),
                       format_iso8601(m.to).substr(0, 10), m.fit_rmse, m.run_id,
                       m_history ? (m.current ? "yes" : "no") : "");
            if (m_acf) {
                fmt::print("    {:>8} {:>9} {:>8} {:>9}\n", "lag_h", "rho", "n_pairs", "rho_fit");
                for (const auto& p : m.points)
                    fmt::print("    {:>8g} {:>9} {:>8} {:>9.4f}\n", p.lag_h,
                               p.rho ? fmt::format("{:.4f}", *p.rho) : "-", p.n_pairs, p.rho_fit);
            }
        }
    }

    std::string m_db, m_site, m_vars, m_estimator, m_option_key;
    double m_lead_h = -1.0;
    bool m_acf = false, m_history = false, m_temporal = false;
    std::string m_format = "table";
    db::ErrorModelQuery m_query;
};

}  // namespace

std::unique_ptr<Command> make_query_command() { return std::make_unique<QueryCommand>(); }

}  // namespace bdisp::tools
