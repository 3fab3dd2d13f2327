// bdisp stats / query / plot acf as users run them: the real binary on a `bdisp synth` archive
// (40 days, steps 6 and 18 h, runs 00 and 12 UTC, analyses every 6 h) ingested with `bdisp ingest`.
// Truth: the archive's truth.json (the statistics synth injected) and the archive's calendar
// (which forecasts have an analysis at their valid time, in which month), computed here.

#include "core/random.hpp"
#include "db/catalog.hpp"
#include "db/statement.hpp"
#include "tests/support/cli.hpp"
#include "tests/support/shared_folder.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

using bdisp::test::run_bdisp;
using bdisp::test::shared_folder;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

constexpr int days = 40;
constexpr std::int64_t start_utc = 1167609600;  // 2007-01-01T00:00:00Z
const int run_hours[] = {0, 12};
constexpr int last_analysis_hour = 18;  // analyses at 0, 6, 12, 18 UTC

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Forecasts of `lead_h` with an analysis at their valid time (and, with month > 0, a valid time in
// that month; with from/to, a valid time in [from, to]): the archive's calendar, by gmtime rather
// than bdisp's date code.
long expected_pairs(int lead_h, int month, std::int64_t from = 0, std::int64_t to = 1LL << 40) {
    long n = 0;
    const std::int64_t last_an = start_utc + (days - 1) * 86400 + last_analysis_hour * 3600;
    for (int d = 0; d < days; ++d)
        for (int run : run_hours) {
            const std::time_t valid = start_utc + d * 86400 + run * 3600 + lead_h * 3600;
            if (valid > last_an || valid < from || valid > to) continue;
            std::tm tm{};
            gmtime_r(&valid, &tm);
            if (month > 0 && tm.tm_mon + 1 != month) continue;
            ++n;
        }
    return n;
}

class CliStats : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        // Made once for every test process of the build (tests/support/shared_folder.hpp); the tests
        // copy the catalog before writing to it.
        const std::string synth = " --days " + std::to_string(days) +
                                  " --start 2007-01-01 --run-hours 0,12 --analysis-hours 0,6,12,18 "
                                  "--bbox-deg 41/9/39/10.5 --steps-h 6,18";
        const std::string ingest = " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress ";
        s_dir = new fs::path(shared_folder("cli-stats", synth + ingest, [&](const fs::path& dir) {
            const auto r = run_bdisp("synth --out " + q(dir / "archive") + synth);
            EXPECT_EQ(r.exit_code, 0) << r.err;
            const auto i = run_bdisp("ingest --db " + q(dir / "base.sqlite") + ingest + q(dir / "archive"));
            EXPECT_EQ(i.exit_code, 0) << i.err;
            return r.exit_code == 0 && i.exit_code == 0;
        }));
        const auto archive = *s_dir / "archive";
        const auto truth = nlohmann::json::parse(slurp(archive / "truth.json"));
        s_truth = new std::map<std::pair<double, std::string>, std::pair<double, double>>;
        for (const auto& m : truth["models"])
            (*s_truth)[{m["lead_h"].get<double>(), m["variable"].get<std::string>()}] = {m["r0"].get<double>(),
                                                                                         m["z_m"].get<double>()};
    }
    static void TearDownTestSuite() {
        delete s_dir;
        delete s_truth;
    }
    // A fresh copy of the ingested catalog (stats writes to it).
    fs::path catalog(const std::string& name) {
        const auto p = temp_dir("cli-stats-" + name) / "cat.sqlite";
        fs::copy_file(*s_dir / "base.sqlite", p);
        return p;
    }
    static nlohmann::json query_json(const fs::path& db, const std::string& extra = "") {
        const auto r = run_bdisp("query --db " + q(db) + " --format json " + extra);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return nlohmann::json::parse(r.out);
    }

    static fs::path* s_dir;
    static std::map<std::pair<double, std::string>, std::pair<double, double>>* s_truth;
};
fs::path* CliStats::s_dir = nullptr;
std::map<std::pair<double, std::string>, std::pair<double, double>>* CliStats::s_truth = nullptr;

}  // namespace

TEST_F(CliStats, FitsEveryLeadVariableAndEstimatorNearTheInjectedTruth) {
    const auto db = catalog("fit");
    const auto r = run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6,18 --bootstrap 100");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("per-altitude mean"), std::string::npos) << r.err;
    const auto rows = query_json(db, "--site arbatax");
    ASSERT_EQ(rows.size(), 2u * 4u * 2u);  // leads x variables x estimators
    for (const auto& m : rows) {
        for (const char* k : {"site", "lead_h", "variable", "estimator", "r0", "z_m", "r0_ci", "z_ci", "pairs",
                              "from_utc", "to_utc", "fit_rmse", "run"})
            EXPECT_TRUE(m.contains(k)) << k;
        const double lead = m["lead_h"];
        EXPECT_EQ(m["pairs"].get<long>(), expected_pairs(static_cast<int>(lead), 0)) << m.dump();
        EXPECT_EQ(m["from_utc"], "2007-01-01T00:00:00Z");
        if (m["estimator"] != "levels") continue;  // grid: biased on pressure levels (docs/stats.md 7)
        const auto [r0, z] = s_truth->at({lead, m["variable"].get<std::string>()});
        EXPECT_NEAR(m["r0"].get<double>() / r0, 1.0, 0.30) << m.dump();
        EXPECT_NEAR(m["z_m"].get<double>() / z, 1.0, 0.50) << m.dump();
        EXPECT_LT(m["r0_ci"][0].get<double>(), m["r0_ci"][1].get<double>());
    }
    // The table names the estimator and units.
    const auto t = run_bdisp("query --db " + q(db) + " --lead 6 --var u,p --estimator levels");
    EXPECT_EQ(t.exit_code, 0);
    EXPECT_NE(t.out.find("m2/s2"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("Pa2"), std::string::npos) << t.out;
    EXPECT_EQ(t.out.find(" grid "), std::string::npos) << t.out;
}

// disperse with the catalog's models of Arbatax warns, naming the site and its position
// from the catalog, when the launch is more than 500 km away (34S 179.5W), and not near the site.
TEST_F(CliStats, DisperseWarnsWhenTheLaunchIsFarFromTheSiteOfTheCatalogModels) {
    const auto db = catalog("far");
    const auto r = run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6 --bootstrap 0");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto dir = temp_dir("cli-stats-far");
    auto trajectory = [&](const std::string& name, double lat, double lon) {
        const fs::path p = dir / name;
        std::ofstream out(p);
        out << "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,gas_mass_kg,dvz_dp,"
               "dvz_dt,dvz_dm\n";
        for (int i = 0; i <= 200; ++i)
            out << 10.0 * i << "," << 50.0 * i << "," << lat << "," << lon << ",0,0,5,250,20000,792,-4e-5,0.01,0.002\n";
        return p;
    };
    const std::string args = "disperse --method eq10 --db " + q(db) + " --site arbatax --lead 6 --no-plots";
    const auto far =
        run_bdisp(args + " --trajectory " + q(trajectory("far.csv", -34.0, -179.5)) + " --out " + q(dir / "far"));
    EXPECT_EQ(far.exit_code, 0) << far.err;
    EXPECT_NE(
        far.err.find("disperse: warning: the launch at 34.0000S 179.5000W is 18966 km from the site 'arbatax' of " +
                     db.string() + " (39.9300N 9.7000E), where the error models were measured (more than 500 km)"),
        std::string::npos)
        << far.err;
    const auto near =
        run_bdisp(args + " --trajectory " + q(trajectory("near.csv", 40.5, 9.0)) + " --out " + q(dir / "near"));
    EXPECT_EQ(near.exit_code, 0) << near.err;
    EXPECT_EQ(near.err.find("warning"), std::string::npos) << near.err;
}

TEST_F(CliStats, QueryAcfCarriesTheEmpiricalAndTheFittedCurve) {
    const auto db = catalog("acf");
    ASSERT_EQ(run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6 --bootstrap 0 --estimator levels").exit_code,
              0);
    const auto rows = query_json(db, "--lead 6 --var t --acf");
    ASSERT_EQ(rows.size(), 1u);
    const auto& m = rows[0];
    EXPECT_TRUE(m["r0_ci"][0].is_null());  // no bootstrap, no interval
    const auto& lag = m["empirical"]["lag_m"];
    const auto& fit = m["fitted"]["r"];
    ASSERT_EQ(lag.size(), 151u);  // lags 0..15000 m by 100 m
    ASSERT_EQ(fit.size(), lag.size());
    const double r0 = m["r0"], z = m["z_m"];
    for (std::size_t i = 0; i < lag.size(); ++i)
        EXPECT_NEAR(fit[i].get<double>(), r0 * std::exp(-lag[i].get<double>() / z), 1e-12 * r0);
    // The first bin holds the squares: R(0) is near the fitted R0.
    EXPECT_NEAR(m["empirical"]["r"][0].get<double>() / r0, 1.0, 0.2);
    const auto csv = run_bdisp("query --db " + q(db) + " --lead 6 --var t --acf --format csv");
    EXPECT_EQ(csv.exit_code, 0);
    EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 1 + 151);
}

TEST_F(CliStats, ARerunReplacesTheCurrentModelsAndKeepsTheHistory) {
    const auto db = catalog("history");
    const std::string args = "stats --db " + q(db) + " --site arbatax --leads 6 --bootstrap 0";
    ASSERT_EQ(run_bdisp(args).exit_code, 0);
    ASSERT_EQ(run_bdisp(args).exit_code, 0);
    EXPECT_EQ(query_json(db).size(), 8u);
    const auto all = query_json(db, "--history");
    ASSERT_EQ(all.size(), 16u);
    long current = 0;
    for (const auto& m : all) current += m["current"].get<bool>() ? 1 : 0;
    EXPECT_EQ(current, 8);
    // Another option set is stored beside it.
    ASSERT_EQ(run_bdisp(args + " --zmax 30000").exit_code, 0);
    EXPECT_EQ(query_json(db).size(), 16u);
}

// Every stored number of a run as SQLite's quote() writes it (a double's 17 significant digits):
// two runs that store the same bits give the same text.
std::string stored_results(const fs::path& db) {
    bdisp::db::Database d(db, bdisp::db::OpenMode::read_only);
    std::string out;
    const std::pair<const char*, int> queries[] = {
        {"SELECT lead_h, variable, estimator, option_key, quote(r0), quote(z_m), quote(r0_ci_lo), quote(r0_ci_hi), "
         "quote(z_ci_lo_m), quote(z_ci_hi_m), quote(fit_rmse), n_pairs, from_time, to_time, n_bootstrap, "
         "n_bootstrap_failed FROM error_models WHERE current = 1 ORDER BY 1, 2, 3",
         16},
        {"SELECT m.lead_h, m.variable, m.estimator, a.lag_index, quote(a.lag_m), quote(a.r), a.n_products, "
         "quote(a.r_fit) FROM acf a JOIN error_models m USING (model_id) WHERE m.current = 1 ORDER BY 1, 2, 3, 4",
         8},
        {"SELECT lead_h, variable, n, n_pairs, hex(matrix) FROM covariances WHERE current = 1 ORDER BY 1, 2", 5},
        {"SELECT lead_h, variable, quote(tau_h), quote(tau_ci_lo_h), quote(tau_ci_hi_h), quote(fit_rmse), n_runs "
         "FROM temporal_models WHERE current = 1 ORDER BY 1, 2",
         7}};
    for (const auto& [sql, n_columns] : queries) {
        bdisp::db::Statement st(d, sql);
        long rows = 0;
        while (st.step()) {
            ++rows;
            for (int c = 0; c < n_columns; ++c) out += (c ? "|" : "") + st.column_text(c);
            out += "\n";
        }
        EXPECT_GT(rows, 0) << sql;
    }
    return out;
}

TEST_F(CliStats, TwoThreadsStoreTheSameBitsAsOne) {
    // Leads are accumulated and fitted on worker threads (--threads): the stored models, curves,
    // covariances and temporal models are the serial run's to the bit, and stdout is the same.
    const std::string args = " --site arbatax --leads-h 6,18 --bootstrap 40 --min-pairs 5";
    const auto one = catalog("threads-1"), two = catalog("threads-2");
    const auto r1 = run_bdisp("stats --db " + q(one) + args + " --threads 1");
    ASSERT_EQ(r1.exit_code, 0) << r1.err;
    const auto r2 = run_bdisp("stats --db " + q(two) + args + " --threads 2");
    ASSERT_EQ(r2.exit_code, 0) << r2.err;
    EXPECT_EQ(r1.out, r2.out);
    EXPECT_EQ(stored_results(one), stored_results(two));
}

TEST_F(CliStats, MonthsUsesOnlyThosePairs) {
    const auto db = catalog("months");
    const auto r =
        run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6,18 --months 2 --min-pairs 5 --bootstrap 0");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = query_json(db);
    ASSERT_EQ(rows.size(), 16u);
    for (const auto& m : rows) {
        const int lead = static_cast<int>(m["lead_h"].get<double>());
        EXPECT_EQ(m["pairs"].get<long>(), expected_pairs(lead, 2)) << m.dump();
        EXPECT_GE(m["from_utc"].get<std::string>(),
                  std::string("2007-01-31"));  // lead 18 of Jan 31 12 UTC is valid in Feb
        EXPECT_NE(m["option_key"].get<std::string>().find("months=2"), std::string::npos);
    }
    EXPECT_EQ(expected_pairs(6, 2), 18);  // Feb 1..9, two runs a day
    // The default minimum of 30 pairs refuses such a season, saying how many are needed.
    const auto few = run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6 --months 2 --bootstrap 0");
    EXPECT_EQ(few.exit_code, 1);
    EXPECT_NE(few.err.find("a fit needs at least 30"), std::string::npos) << few.err;
}

TEST_F(CliStats, FromAndToFilterTheValidTimeInclusively) {
    const auto db = catalog("fromto");
    const auto r =
        run_bdisp("stats --db " + q(db) +
                  " --site arbatax --leads 6,18 --from 2007-01-05T06:00 --to 2007-01-25T18:00 --bootstrap 0");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::int64_t from = start_utc + 4 * 86400 + 6 * 3600, to = start_utc + 24 * 86400 + 18 * 3600;
    const auto rows = query_json(db);
    ASSERT_EQ(rows.size(), 16u);
    for (const auto& m : rows) {
        const int lead = static_cast<int>(m["lead_h"].get<double>());
        EXPECT_EQ(m["pairs"].get<long>(), expected_pairs(lead, 0, from, to)) << m.dump();
    }
    EXPECT_EQ(expected_pairs(6, 0, from, to), 42);  // 21 days x 2 runs: 5 Jan 06 UTC .. 25 Jan 18 UTC, both ends in
}

// kill -9 at seeded random instants of `bdisp stats`: every state left behind is a committed one
// (integrity ok; each stats run complete with its end, its 16 models, their curves and covariances,
// or absent), and a run afterwards stores its models as a clean one does.
TEST_F(CliStats, AKilledRunLeavesTheCatalogAsBeforeOrAsAfter) {
    const auto db = catalog("kill");
    const std::string args = "stats --db " + q(db) + " --site arbatax --leads 6,18 --bootstrap 20";
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(run_bdisp(args).exit_code, 0);
    const double clean_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bdisp::Rng rng(20261212);
    const auto count = [](bdisp::db::Catalog& c, const std::string& sql) {
        bdisp::db::Statement st(c.database(), sql);
        return st.step() ? st.column_int64(0) : -1;
    };
    int n_killed = 0;
    for (int round = 0; round < 10; ++round) {
        const pid_t pid = fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            const std::string d = db.string();
            if (!freopen("/dev/null", "w", stderr) || !freopen("/dev/null", "w", stdout)) _exit(126);
            execl(BDISP_BINARY, "bdisp", "stats", "--db", d.c_str(), "--site", "arbatax", "--leads", "6,18",
                  "--bootstrap", "20", static_cast<char*>(nullptr));
            _exit(127);
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(rng.uniform() * clean_s * 1.2));
        kill(pid, SIGKILL);
        int status = 0;
        waitpid(pid, &status, 0);
        if (WIFSIGNALED(status)) ++n_killed;
        bdisp::db::Catalog cat(db, bdisp::db::OpenMode::read_write);
        bdisp::db::Statement ic(cat.database(), "PRAGMA integrity_check");
        ASSERT_TRUE(ic.step());
        EXPECT_EQ(ic.column_text(0), "ok");
        const auto runs = count(cat, "SELECT count(*) FROM runs WHERE command = 'stats'");
        EXPECT_EQ(count(cat, "SELECT count(*) FROM runs WHERE command = 'stats' AND ended_at IS NULL"), 0);
        EXPECT_EQ(count(cat, "SELECT count(*) FROM error_models"), 16 * runs) << "round " << round;
        EXPECT_EQ(count(cat, "SELECT count(*) FROM acf"), 16 * 151 * runs) << "round " << round;
        EXPECT_EQ(count(cat, "SELECT count(*) FROM covariances"), 8 * runs) << "round " << round;
        EXPECT_EQ(count(cat, "SELECT count(*) FROM error_models WHERE current = 1"), 16) << "round " << round;
    }
    EXPECT_GT(n_killed, 0) << "no kill landed during a run";
    EXPECT_EQ(run_bdisp(args).exit_code, 0);
    EXPECT_EQ(query_json(db).size(), 16u);
}

TEST_F(CliStats, BadInputIsOneClearMessageAndTheRestIsStored) {
    const auto db = catalog("bad");
    // Lead 30 has no forecasts in this archive: left out and said, lead 6 stored, exit 0 (what could
    // be fitted is stored).
    const auto r = run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6,30 --bootstrap 0");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.err.find("lead 30 h has no forecast-analysis pairs"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("8 lead/variable/estimator fit(s) left out: lead 30 h (every variable: no pairs)"),
              std::string::npos)
        << r.err;
    auto rows = query_json(db);
    EXPECT_EQ(rows.size(), 8u);
    for (const auto& m : rows) EXPECT_EQ(m["lead_h"], 6.0);

    // A correlation length outside the lag range (lags up to 300 m, Z > 1 km): nothing stored for it.
    const auto z = run_bdisp("stats --db " + q(db) + " --site arbatax --leads 18 --max-lag 300 --bootstrap 0");
    EXPECT_NE(z.err.find("outside the lag range"), std::string::npos) << z.err;
    // query exits 1 when nothing matches, still printing the empty JSON array.
    const auto q18 = run_bdisp("query --db " + q(db) + " --format json --lead 18");
    rows = nlohmann::json::parse(q18.out);
    EXPECT_EQ(q18.exit_code, rows.empty() ? 1 : 0) << q18.err;
    EXPECT_EQ(z.exit_code, rows.empty() ? 1 : 0) << "stats fails only when it stores nothing: " << z.err;
    EXPECT_NE(z.err.find("left out: lead 18 h, "), std::string::npos) << z.err;
    EXPECT_LT(rows.size(), 8u);
    for (const auto& m : rows) EXPECT_LE(m["z_m"].get<double>(), 300.0);

    // A site with no profiles, and an unknown site.
    const auto empty = temp_dir("cli-stats-empty") / "empty.sqlite";
    {
        bdisp::db::Catalog c(empty, bdisp::db::OpenMode::create);
        c.ensure_site("nowhere", 10.0, 10.0);
    }
    const auto e = run_bdisp("stats --db " + q(empty) + " --site nowhere");
    EXPECT_EQ(e.exit_code, 1);
    EXPECT_NE(e.err.find("holds no profiles of site 'nowhere'"), std::string::npos) << e.err;
    EXPECT_EQ(run_bdisp("stats --db " + q(db) + " --site atlantis").exit_code, 1);

    // Usage errors name the flag.
    for (const char* bad : {"--months 13", "--leads 6,x", "--estimator both2", "--from 2007-02-30", "--dz 0"}) {
        const auto u = run_bdisp("stats --db " + q(db) + " --site arbatax " + bad);
        EXPECT_EQ(u.exit_code, 2) << bad << ": " << u.err;
        EXPECT_NE(u.err.find(std::string(bad).substr(0, std::string(bad).find(' '))), std::string::npos) << u.err;
    }
    EXPECT_EQ(run_bdisp("query --db " + q(db) + " --var w").exit_code, 2);
}

TEST_F(CliStats, PlotAcfWritesARealImage) {
    const auto db = catalog("plot");
    ASSERT_EQ(run_bdisp("stats --db " + q(db) + " --site arbatax --leads 6 --bootstrap 50").exit_code, 0);
    const auto dir = temp_dir("cli-stats-plot");
    const auto png = dir / "acf.png";
    const auto r = run_bdisp("plot acf --db " + q(db) + " --site arbatax --lead 6 --out " + q(png));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string bytes = slurp(png);
    ASSERT_GT(bytes.size(), 20000u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    const auto svg = dir / "acf.svg";
    ASSERT_EQ(
        run_bdisp("plot acf --db " + q(db) + " --site arbatax --lead 6 --estimator grid --out " + q(svg)).exit_code, 0);
    const std::string text = slurp(svg);
    EXPECT_NE(text.find("<svg"), std::string::npos);
    EXPECT_NE(text.find("Pa"), std::string::npos);  // the p panel's unit
    EXPECT_EQ(run_bdisp("plot acf --db " + q(db) + " --site arbatax --lead 6 --out " + q(dir / "x.jpg")).exit_code, 2);
    const auto none = run_bdisp("plot acf --db " + q(db) + " --site arbatax --lead 18 --out " + q(dir / "y.png"));
    EXPECT_EQ(none.exit_code, 1);
    EXPECT_NE(none.err.find("lead 18 h"), std::string::npos) << none.err;
    EXPECT_EQ(run_bdisp("plot sensitivity --db " + q(db) + " --site arbatax --lead 6 --out " + q(png)).exit_code, 2);
}

// End to end on a 180-day `bdisp synth` archive (6 leads, 6-66 h, 37 ERA5 levels, GRIB1, 0.25 degree grid
// around Arbatax, run 00 UTC; analyses at 06 and 18 UTC, the valid hours of its leads: synth's values do not
// depend on which others it writes): every lead and variable has R0 within 15% and Z within 25%
// of truth.json (levels estimator, the default for pressure levels), and every lead pairs nearly every day.
// The errors are drawn independently (--independent-errors): the tolerances are sampling errors of N
// independent profiles; synth's default, time-correlated errors are the verify182 tests' archive. synth +
// ingest take about 2 minutes on the 2-core machine (stats itself a few seconds): built into
// test_cli_stats_slow only, labelled `slow` (the sanitizer pass leaves it out).
#ifdef BDISP_SLOW_TESTS
TEST(CliStatsEndToEnd, A180DayArchiveRecoversEveryLeadAndVariable) {
    constexpr int days = 180;
    const auto dir = temp_dir("cli-stats-180");
    const auto archive = dir / "archive";
    const auto s =
        run_bdisp("synth --out " + q(archive) + " --days " + std::to_string(days) +
                  " --run-hours 0 --analysis-hours 6,18 --bbox-deg 40.5/9.25/39.5/10.25 --independent-errors");
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const auto db = dir / "cat.sqlite";
    const auto i = run_bdisp("ingest --db " + q(db) + " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress " +
                             q(archive));
    ASSERT_EQ(i.exit_code, 0) << i.err;
    const auto r = run_bdisp("stats --db " + q(db) + " --site arbatax");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto truth = nlohmann::json::parse(slurp(archive / "truth.json"));
    const auto rows = nlohmann::json::parse(run_bdisp("query --db " + q(db) + " --format json").out);
    ASSERT_EQ(rows.size(), 6u * 4u * 2u);  // leads x variables x estimators
    std::size_t n_checked = 0;
    for (const auto& t : truth["models"])
        for (const auto& m : rows) {
            if (m["lead_h"] != t["lead_h"] || m["variable"] != t["variable"]) continue;
            const double r0 = m["r0"].get<double>() / t["r0"].get<double>() - 1.0,
                         z = m["z_m"].get<double>() / t["z_m"].get<double>() - 1.0;
            std::printf("lead %2.0f h %-6s %s: R0 %+6.1f%%  Z %+6.1f%% of truth\n", m["lead_h"].get<double>(),
                        m["estimator"].get<std::string>().c_str(), m["variable"].get<std::string>().c_str(), 100 * r0,
                        100 * z);
            // The last forecasts may outrun the analyses.
            EXPECT_GE(m["pairs"].get<long>(), days - 3) << m.dump();
            if (m["estimator"] != "levels") continue;  // grid: biased on pressure levels (docs/stats.md 7)
            ++n_checked;
            EXPECT_NEAR(r0, 0.0, 0.15) << m.dump();
            EXPECT_NEAR(z, 0.0, 0.25) << m.dump();
        }
    EXPECT_EQ(n_checked, 24u);
}
#endif  // BDISP_SLOW_TESTS

// Profiles that stop below --zmax-m (an open-data archive: 13 levels up to 50 hPa, about 20.6 km):
// stats names their top and the --zmax-m that uses them; with it the models are stored.
TEST(CliStatsTop, ProfilesBelowTheTopAreNamedWithTheZmaxThatUsesThem) {
    const auto dir = temp_dir("cli-stats-top");
    ASSERT_EQ(
        run_bdisp("synth --out " + q(dir / "a") + " --levels opendata --days 4 --steps-h 6 --bbox-deg 41/9/39/10.5")
            .exit_code,
        0);
    const auto db = dir / "c.sqlite";
    ASSERT_EQ(
        run_bdisp("ingest --db " + q(db) + " --site arbatax --lat-deg 39.93 --lon-deg 9.70 " + q(dir / "a")).exit_code,
        0);
    // The truth: the highest level of every profile of a pair (the forecasts, valid 06 and 18 UTC, and
    // the analyses valid then), read back by bdisp profiles.
    const auto prof = run_bdisp("profiles --db " + q(db) + " --site arbatax --format json");
    ASSERT_EQ(prof.exit_code, 0) << prof.err;
    double lowest_top_m = 1e9;
    for (const auto& p : nlohmann::json::parse(prof.out)) {
        const std::string hour = p["valid_utc"].get<std::string>().substr(11, 2);
        if (hour != "06" && hour != "18") continue;
        double top = -1e9;
        for (const auto& l : p["levels"]) top = std::max(top, l["altitude_m"].get<double>());
        lowest_top_m = std::min(lowest_top_m, top);
    }
    ASSERT_GT(lowest_top_m, 19000.0);
    ASSERT_LT(lowest_top_m, 22000.0);

    const std::string stats = "stats --db " + q(db) + " --site arbatax --leads-h 6 --bootstrap 0 --min-pairs 3";
    const auto low = run_bdisp(stats);
    EXPECT_EQ(low.exit_code, 1) << "nothing stored: " << low.err;
    const std::string hint = "lead 6 h: 8 of the 8 pair(s) stop below --zmax-m 35000 m";
    const auto at = low.err.find(hint);
    ASSERT_NE(at, std::string::npos) << low.err;
    const auto use = low.err.find("--zmax-m ", at + hint.size());
    ASSERT_NE(use, std::string::npos) << low.err;
    const auto end = low.err.find(" uses them all", use);
    ASSERT_NE(end, std::string::npos) << low.err;
    const double suggested = std::stod(low.err.substr(use + 9, end - use - 9));
    // Within the coverage tolerance (500 m) above the lowest top, a multiple of dz (100 m).
    EXPECT_LE(suggested, lowest_top_m + 500.0);
    EXPECT_GT(suggested, lowest_top_m + 400.0);
    EXPECT_EQ(std::fmod(suggested, 100.0), 0.0);

    const auto ok = run_bdisp(stats + " --zmax-m " + low.err.substr(use + 9, end - use - 9));
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_EQ(ok.err.find("stop below --zmax-m"), std::string::npos) << ok.err;
    EXPECT_NE(ok.err.find("lead 6 h: 8 pair(s) used"), std::string::npos) << ok.err;
}
