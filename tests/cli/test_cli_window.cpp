// bdisp window on a small synth archive: each launch's dispersion equals `bdisp disperse` run by
// hand for that launch, the lead is derived from the run each launch takes, the target
// probability is ~0 far away and ~1 around the whole 5-sigma ellipse, and the float phase grows.

#include "tests/support/cli.hpp"
#include "tests/support/shared_folder.hpp"
#include "tests/support/target_square.hpp"
#include "tests/support/window_archive.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
using bdisp::test::write_target_square;
namespace fs = std::filesystem;

namespace {

const std::string src = BDISP_SOURCE_DIR;

const fs::path& archive() { return bdisp::test::window_archive(); }
std::string common() { return bdisp::test::window_archive_flags(); }

// The window of the launches 06, 12 and 18 UTC of 2007-02-21 dropping at 25 km, written to `out`.
std::string three_launch_window(const fs::path& out, const std::string& extra) {
    return "window " + common() +
           " --from 2007-02-21T06:00Z --to 2007-02-21T18:00Z --every 6h --drop-altitude-m 25000 " + extra + " --out '" +
           out.string() + "'";
}

// A window of the one launch at `launch` (ISO 8601) dropping at 25 km, written to `out`.
bdisp::test::CliResult one_launch_drop(const std::string& launch, const fs::path& out, const std::string& extra = "") {
    return run_bdisp("window " + common() + " --from " + launch + " --to " + launch +
                     " --drop-altitude-m 25000 --no-plots " + extra + " --out '" + out.string() + "'");
}

}  // namespace

TEST(CliWindow, EachLaunchEqualsDisperseByHandWithTheLeadOfItsRun) {
    const auto dir = temp_dir("cli-window");
    const auto w = run_bdisp(three_launch_window(dir / "w", "--format json"));
    ASSERT_EQ(w.exit_code, 0) << w.err;
    const auto j = nlohmann::json::parse(slurp(dir / "w" / "window.json"));
    ASSERT_EQ(j["launches"].size(), 3u);
    // 06Z and 12Z fly the 00Z run (a run has no step 0: 12Z is not covered by the 12Z run), 18Z the 12Z run.
    const std::vector<std::pair<std::string, double>> expect{
        {"2007-02-21T00:00:00Z", 6.0}, {"2007-02-21T00:00:00Z", 12.0}, {"2007-02-21T12:00:00Z", 6.0}};
    for (std::size_t i = 0; i < 3; ++i) {
        const auto& l = j["launches"][i];
        EXPECT_EQ(l["base_utc"], expect[i].first) << i;
        EXPECT_DOUBLE_EQ(l["lead_h"].get<double>(), expect[i].second) << i;
        EXPECT_DOUBLE_EQ(l["models_lead_h"].get<double>(), expect[i].second) << i;  // 6 and 12 are stored
    }
    EXPECT_TRUE(fs::exists(dir / "w" / "window.csv"));
    EXPECT_TRUE(fs::exists(dir / "w" / "window.png"));
    EXPECT_NE(slurp(dir / "w" / "window.kml").find("<kml"), std::string::npos);
    // Each launch's track carries its UTC times, starting at its launch.
    const auto geo = nlohmann::json::parse(slurp(dir / "w" / "window.geojson"));
    std::vector<std::string> first_times;
    for (const auto& f : geo["features"])
        if (f["geometry"]["type"] == "LineString") {
            ASSERT_EQ(f["properties"]["times"].size(), f["geometry"]["coordinates"].size());
            first_times.push_back(f["properties"]["times"][0].get<std::string>());
        }
    EXPECT_EQ(first_times,
              (std::vector<std::string>{"2007-02-21T06:00:00Z", "2007-02-21T12:00:00Z", "2007-02-21T18:00:00Z"}));
    // The 18Z launch by hand: disperse (LinCov) on the same run, launch and lead.
    const auto d = run_bdisp("disperse " + common() +
                             " --base 2007-02-21T12:00Z --launch 2007-02-21T18:00Z --lead 6 "
                             "--altitudes 25000 --no-plots --out '" +
                             (dir / "d").string() + "'");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto s = nlohmann::json::parse(slurp(dir / "d" / "summary.json"));
    const auto& row = s["rows"][0];
    const auto& l = j["launches"][2];
    EXPECT_NEAR(l["sigma_east_m"].get<double>(), row["sigma_east_m"].get<double>(),
                1e-9 * row["sigma_east_m"].get<double>());
    EXPECT_NEAR(l["sigma_north_m"].get<double>(), row["sigma_north_m"].get<double>(),
                1e-9 * row["sigma_north_m"].get<double>());
    EXPECT_NEAR(l["lat_deg"].get<double>(), row["lat_deg"].get<double>(), 1e-9);
    EXPECT_NEAR(l["lon_deg"].get<double>(), row["lon_deg"].get<double>(), 1e-9);
    // The gas-mass mixture (disperse's default ellipse) is the same too.
    const auto& wm = l["gas_mass_mixture"];
    const auto& dm = row["gas_mass_mixture"];
    ASSERT_TRUE(wm.is_object()) << l.dump();
    ASSERT_TRUE(dm.is_object()) << row.dump();
    EXPECT_EQ(wm["n_nodes"], dm["n_nodes"]);
    for (const char* k : {"mean_east_m", "mean_north_m", "sigma_east_m", "sigma_north_m"})
        EXPECT_NEAR(wm[k].get<double>(), dm[k].get<double>(), 1e-9 * std::abs(dm["sigma_east_m"].get<double>())) << k;
}

// disperse and montecarlo derive the lead from the run a launch flies on (--launch minus its base time) when
// --lead-h is not given, with the models of the nearest stored lead when that lead has none, and say so.
TEST(CliDisperse, TheLeadIsTheLaunchMinusTheBaseOfTheRunFlown) {
    const auto dir = temp_dir("cli-disperse-lead");
    const std::string at18 =
        " --base 2007-02-21T12:00Z --launch 2007-02-21T18:00Z --altitudes 25000 --gas-mass-nodes 0 --no-plots";
    const auto by_hand = run_bdisp("disperse " + common() + at18 + " --lead 6 --out '" + (dir / "a").string() + "'");
    ASSERT_EQ(by_hand.exit_code, 0) << by_hand.err;
    const auto derived = run_bdisp("disperse " + common() + at18 + " --out '" + (dir / "b").string() + "'");
    ASSERT_EQ(derived.exit_code, 0) << derived.err;
    EXPECT_NE(derived.err.find("lead 6 h (launch 2007-02-21T18:00:00Z - run 2007-02-21T12:00:00Z)"), std::string::npos)
        << derived.err;
    const auto a = nlohmann::json::parse(slurp(dir / "a" / "summary.json"))["rows"][0];
    const auto b = nlohmann::json::parse(slurp(dir / "b" / "summary.json"))["rows"][0];
    EXPECT_EQ(a["sigma_east_m"], b["sigma_east_m"]);
    EXPECT_EQ(a["sigma_north_m"], b["sigma_north_m"]);
    // 21Z flies the 12Z run (the latest before it): lead 9 h, which truth.json does not hold; of 6 and 12 h,
    // equally near, the longer.
    const auto between = run_bdisp("disperse " + common() +
                                   " --launch 2007-02-21T21:00Z --altitudes 25000 --gas-mass-nodes 0 --no-plots " +
                                   "--out '" + (dir / "c").string() + "'");
    ASSERT_EQ(between.exit_code, 0) << between.err;
    EXPECT_NE(between.err.find("lead 9 h"), std::string::npos) << between.err;
    EXPECT_NE(between.err.find("the nearest stored lead, 12 h"), std::string::npos) << between.err;
    EXPECT_EQ(nlohmann::json::parse(slurp(dir / "c" / "summary.json"))["lead_h"], 12.0);
    // Without a forecast the lead is not known: a usage error naming --lead-h.
    for (const char* command : {"disperse", "montecarlo"}) {
        const auto r =
            run_bdisp(std::string(command) + " --models '" + (archive() / "truth.json").string() + "' --balloon '" +
                      src + "/samples/balloon-dtft1.json' --launch 2007-02-21T18:00Z --standard-atmosphere --out '" +
                      (dir / command).string() + "'");
        EXPECT_EQ(r.exit_code, 2) << command << ": " << r.err;
        EXPECT_NE(r.err.find("--lead-h is needed"), std::string::npos) << command << ": " << r.err;
    }
}

TEST(CliWindow, TargetProbabilityIsNearZeroFarAwayAndNearOneAroundTheFiveSigmaEllipse) {
    const auto dir = temp_dir("cli-window-target");
    const auto first = one_launch_drop("2007-02-21T18:00Z", dir / "a");
    ASSERT_EQ(first.exit_code, 0) << first.err;
    const auto l = nlohmann::json::parse(slurp(dir / "a" / "window.json"))["launches"][0];
    const double lat = l["lat_deg"], lon = l["lon_deg"];
    // A square whose half-side is 5 times the larger semi-axis at 1 sigma holds the 5-sigma ellipse.
    const double k997 = std::sqrt(-2.0 * std::log(1.0 - 0.997));
    const double half_m = 5.0 * l["ellipse"]["semi_major_m"].get<double>() / k997;
    const double half_lat = half_m / 111000.0, half_lon = half_m / (111000.0 * std::cos(lat * M_PI / 180.0));
    const fs::path around = write_target_square(dir, "around.geojson", lat, lon, half_lat, half_lon);
    const fs::path far = write_target_square(dir, "far.geojson", lat + 3.0, lon + 3.0, 0.2, 0.2);
    for (const auto& [target, in] : {std::pair{around, true}, std::pair{far, false}}) {
        const fs::path out = dir / target.stem();
        const auto r = one_launch_drop("2007-02-21T18:00Z", out, "--target '" + target.string() + "'");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto l = nlohmann::json::parse(slurp(out / "window.json"))["launches"][0];
        // The default P is the gas-mass mixture's; the single Gaussian's beside it.
        EXPECT_EQ(l["p_target_method"], "mixture");
        for (const double p : {l["p_target"].get<double>(), l["p_target_gaussian"].get<double>()})
            if (in)
                EXPECT_GT(p, 0.999);
            else
                EXPECT_LT(p, 0.001);
    }
}

TEST(CliWindow, FloatPhaseSigmaGrowsEveryHour) {
    const auto dir = temp_dir("cli-window-float");
    const auto r = run_bdisp("window " + common() +
                             " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --float-hours 3 "
                             "--float-tau-h 36 --no-plots --out '" +
                             (dir / "f").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(dir / "f" / "window.json"));
    ASSERT_EQ(j["launches"].size(), 3u);
    double prev = 0.0;
    for (int h = 0; h < 3; ++h) {
        const auto& l = j["launches"][h];
        EXPECT_EQ(l["event"], "float+" + std::to_string(h + 1) + "h");
        EXPECT_GT(l["sigma_east_m"].get<double>(), prev);
        prev = l["sigma_east_m"];
    }
}

// Float rows' P(target) is the gas-mass mixture carried through the float (p_target_method "mixture", the
// mixture's summary beside it); without a gas-mass error that mixture is the single Gaussian: the same P.
TEST(CliWindow, FloatRowsTakeTheMixtureThroughFloatAndWithoutAGasMassErrorItIsTheGaussian) {
    const auto dir = temp_dir("cli-window-float-mixture");
    const auto float_window = [&](const fs::path& out, const std::string& extra) {
        return run_bdisp("window " + common() +
                         " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --float-hours 2 --float-tau-h 36 "
                         "--no-plots " +
                         extra + " --out '" + out.string() + "'");
    };
    const auto first = float_window(dir / "a", "");
    ASSERT_EQ(first.exit_code, 0) << first.err;
    const auto l = nlohmann::json::parse(slurp(dir / "a" / "window.json"))["launches"][0];
    const double lat = l["lat_deg"], lon = l["lon_deg"], s_m = l["sigma_east_m"];
    const fs::path square =
        write_target_square(dir, "square.geojson", lat, lon + s_m / (111000.0 * std::cos(lat * M_PI / 180.0)),
                            s_m / 111000.0, s_m / (111000.0 * std::cos(lat * M_PI / 180.0)));
    for (const bool gas : {true, false}) {
        const fs::path out = dir / (gas ? "gas" : "none");
        const auto r = float_window(out, "--target '" + square.string() + "'" + (gas ? "" : " --gas-mass-error 0"));
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto launches = nlohmann::json::parse(slurp(out / "window.json"))["launches"];
        ASSERT_EQ(launches.size(), 2u);
        for (const auto& w : launches) {
            EXPECT_EQ(w["p_target_method"], "mixture") << w.dump();
            ASSERT_TRUE(w.contains("gas_mass_mixture")) << w.dump();
            EXPECT_EQ(w["gas_mass_mixture"]["n_nodes"], gas ? 9 : 1);
            const double p = w["p_target"], pg = w["p_target_gaussian"];
            if (w["event"] == "float+1h") {  // the square about the first hour's point (the second has drifted on)
                EXPECT_GT(pg, 0.1);
                EXPECT_LT(pg, 0.9);
            }
            if (gas)
                EXPECT_NEAR(p, pg, 0.05);  // the mixture moves it by about 0.01 (docs/planning.md)
            else
                EXPECT_EQ(p, pg);
        }
    }
}

// A window of the 12 UTC launch alone: the 12 UTC run's first step is valid at 18 UTC, so the launch flies
// the 00 UTC run at lead 12 h, as it does in the 06-18 UTC window (the one decode of the window starts
// from the run before the latest one issued at or before its first launch when that one does not cover it).
TEST(CliWindow, ASingleLaunchAtARunsBaseTimeFliesTheRunBefore) {
    const auto dir = temp_dir("cli-window-single");
    const auto one = one_launch_drop("2007-02-21T12:00Z", dir / "one");
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const auto l = nlohmann::json::parse(slurp(dir / "one" / "window.json"))["launches"];
    ASSERT_EQ(l.size(), 1u);
    EXPECT_EQ(l[0]["base_utc"], "2007-02-21T00:00:00Z");
    EXPECT_DOUBLE_EQ(l[0]["lead_h"].get<double>(), 12.0);
    const auto three = run_bdisp(three_launch_window(dir / "three", "--no-plots"));
    ASSERT_EQ(three.exit_code, 0) << three.err;
    const auto t = nlohmann::json::parse(slurp(dir / "three" / "window.json"))["launches"][1];
    ASSERT_EQ(t["launch_utc"], l[0]["launch_utc"]);
    EXPECT_EQ(t["sigma_east_m"], l[0]["sigma_east_m"]);
    EXPECT_EQ(t["sigma_north_m"], l[0]["sigma_north_m"]);
    EXPECT_EQ(t["lat_deg"], l[0]["lat_deg"]);
    // The launches computed on one thread or two (the default): the same bytes.
    const auto serial = run_bdisp(three_launch_window(dir / "serial", "--no-plots --threads 1"));
    ASSERT_EQ(serial.exit_code, 0) << serial.err;
    EXPECT_EQ(slurp(dir / "serial" / "window.csv"), slurp(dir / "three" / "window.csv"));
    // Before every run of the archive: named, exit 1.
    const auto early = one_launch_drop("2007-02-19T12:00Z", dir / "early");
    EXPECT_EQ(early.exit_code, 1) << early.err;
    EXPECT_NE(early.err.find("2007-02-19T12:00:00Z"), std::string::npos) << early.err;
}

namespace {

// Six days of 00/12 UTC runs whose wind errors remember along a run with tau = 12 h (synth --tau-h), ingested
// at Arbatax; tau.sqlite holds the statistics of leads 6..30 h (with their temporal statistic), one.sqlite
// those of lead 6 h alone (no temporal statistic: it needs two leads). Made once per build.
constexpr double truth_tau_h = 12.0;
const fs::path& tau_archive() {
    static const fs::path dir = [] {
        const std::string synth =
            " --start 2007-02-20 --days 6 --steps-h 6,12,18,24,30 --bbox-deg 44/3/36/17 "
            "--grid-step-deg 1 --tau-h 12";
        const std::string ingest = " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress ";
        const std::string stats = " --site arbatax --min-pairs 5 --bootstrap 0 ";
        return bdisp::test::shared_folder("cli-window-tau", synth + ingest + stats, [&](const fs::path& d) {
            const auto q = [](const fs::path& p) { return "'" + p.string() + "'"; };
            bool ok = run_bdisp("synth --out " + q(d / "archive") + synth).exit_code == 0;
            ok = ok && run_bdisp("ingest --db " + q(d / "tau.sqlite") + ingest + q(d / "archive")).exit_code == 0;
            ok = ok && fs::copy_file(d / "tau.sqlite", d / "one.sqlite");
            ok =
                ok && run_bdisp("stats --db " + q(d / "tau.sqlite") + stats + "--leads-h 6,12,18,24,30").exit_code == 0;
            ok = ok && run_bdisp("stats --db " + q(d / "one.sqlite") + stats + "--leads-h 6").exit_code == 0;
            return ok;
        });
    }();
    return dir;
}

std::string tau_window(const std::string& catalog, const fs::path& out, const std::string& extra) {
    return "window --forecast '" + (tau_archive() / "archive" / "fc").string() + "' --balloon '" + src +
           "/samples/balloon-dtft1.json' --db '" + (tau_archive() / catalog).string() +
           "' --site arbatax --from 2007-02-24T06:00Z --to 2007-02-24T06:00Z --float-hours 2 --no-plots " + extra +
           " --out '" + out.string() + "'";
}

}  // namespace

// `bdisp query --temporal` shows the stored temporal models as a table, CSV and JSON: each against the
// sqlite3 shell's reading of the catalog's temporal_models table (the current rows).
TEST(CliQuery, TemporalModelsAreShownAsStoredInTableCsvAndJson) {
    const std::string db = "'" + (tau_archive() / "tau.sqlite").string() + "'";
    const auto sql = bdisp::test::run_shell(
        "sqlite3 -readonly -separator ' ' " + db +
        " \"SELECT lead_h, variable, printf('%.17g', tau_h), n_runs FROM temporal_models WHERE current = 1 ORDER BY "
        "lead_h, variable\"");
    ASSERT_EQ(sql.exit_code, 0) << sql.out;
    struct Row {
        double lead_h = 0.0, tau_h = 0.0;
        std::string variable;
        long runs = 0;
    };
    std::vector<Row> stored;
    {
        std::istringstream in(sql.out);
        Row r;
        while (in >> r.lead_h >> r.variable >> r.tau_h >> r.runs) stored.push_back(r);
    }
    ASSERT_EQ(stored.size(), 5u * 4u) << sql.out;  // 5 leads x u, v, t, p

    const auto csv = run_bdisp("query --db " + db + " --site arbatax --temporal --format csv");
    ASSERT_EQ(csv.exit_code, 0) << csv.err;
    const auto table = run_bdisp("query --db " + db + " --site arbatax --temporal");
    ASSERT_EQ(table.exit_code, 0) << table.err;
    const auto json = run_bdisp("query --db " + db + " --site arbatax --temporal --format json");
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const auto j = nlohmann::json::parse(json.out);
    ASSERT_EQ(j.size(), stored.size());
    std::istringstream lines(csv.out);
    std::string line;
    std::getline(lines, line);
    EXPECT_EQ(line.rfind("site,lead_h,variable,tau_h,tau_ci_lo_h,tau_ci_hi_h,runs,", 0), 0u) << line;
    std::size_t n = 0;
    while (std::getline(lines, line)) {
        std::vector<std::string> f;
        std::stringstream ls(line);
        for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
        ASSERT_GE(f.size(), 7u) << line;
        const double lead = std::stod(f[1]), tau = std::stod(f[3]);
        const auto it = std::find_if(stored.begin(), stored.end(),
                                     [&](const Row& r) { return r.lead_h == lead && r.variable == f[2]; });
        ASSERT_NE(it, stored.end()) << line;
        EXPECT_NEAR(tau, it->tau_h, 1e-9 * it->tau_h) << line;
        EXPECT_EQ(std::stol(f[6]), it->runs) << line;
        // No bootstrap in this catalog: no interval, an empty cell and "[-]" in the table.
        EXPECT_TRUE(f[4].empty() && f[5].empty()) << line;
        ++n;
    }
    EXPECT_EQ(n, stored.size());
    for (const Row& r : stored) {
        // The table: site, lead, variable, tau to 0.1 h.
        std::array<char, 128> cells{};
        std::snprintf(cells.data(), cells.size(), "%6g %3s %9.1f %19s %6ld", r.lead_h, r.variable.c_str(), r.tau_h,
                      "[-]", r.runs);
        EXPECT_NE(table.out.find(cells.data()), std::string::npos) << cells.data() << "\n" << table.out;
        bool found = false;
        for (const auto& m : j)
            if (m["lead_h"].get<double>() == r.lead_h && m["variable"] == r.variable) {
                found = true;
                EXPECT_NEAR(m["tau_h"].get<double>(), r.tau_h, 1e-12 * r.tau_h);
            }
        EXPECT_TRUE(found) << r.lead_h << " " << r.variable;
    }
}

// Without --float-tau-h the float phase takes tau from the catalog's temporal statistic of the launch's models
// lead (what `bdisp query --temporal` shows), says so per launch, and recovers the archive's truth; --float-tau-h
// overrides it; a catalog without the statistic is an error naming --float-tau-h.
TEST(CliWindow, FloatTauComesFromTheCatalogsTemporalStatistic) {
    const auto dir = temp_dir("cli-window-tau");
    const auto truth = nlohmann::json::parse(slurp(tau_archive() / "archive" / "truth.json"));
    ASSERT_DOUBLE_EQ(truth["time_correlation"]["tau_h"].get<double>(), truth_tau_h);
    const auto w = run_bdisp(tau_window("tau.sqlite", dir / "w", ""));
    ASSERT_EQ(w.exit_code, 0) << w.err;
    const auto rows = nlohmann::json::parse(slurp(dir / "w" / "window.json"))["launches"];
    ASSERT_EQ(rows.size(), 2u);
    const double lead = rows[0]["models_lead_h"];
    EXPECT_DOUBLE_EQ(lead, 6.0);
    const auto q = run_bdisp("query --db '" + (tau_archive() / "tau.sqlite").string() +
                             "' --site arbatax --temporal --format json");
    ASSERT_EQ(q.exit_code, 0) << q.err;
    std::map<std::string, double> stored;
    for (const auto& m : nlohmann::json::parse(q.out))
        if (m["lead_h"].get<double>() == lead) stored[m["variable"].get<std::string>()] = m["tau_h"];
    ASSERT_EQ(stored.count("u") + stored.count("v"), 2u) << q.out;
    for (const auto& r : rows) {
        EXPECT_EQ(r["float_tau_source"], "catalog");
        EXPECT_NEAR(r["float_tau_u_h"].get<double>(), stored["u"], 1e-12 * stored["u"]);
        EXPECT_NEAR(r["float_tau_v_h"].get<double>(), stored["v"], 1e-12 * stored["v"]);
    }
    // 12 runs, lags 6..24 h: within 25% of the truth.
    EXPECT_NEAR(stored["u"], truth_tau_h, 0.25 * truth_tau_h);
    EXPECT_NEAR(stored["v"], truth_tau_h, 0.25 * truth_tau_h);
    std::printf("tau from the catalog at lead %.0f h: u %.2f h, v %.2f h (truth %.0f h)\n", lead, stored["u"],
                stored["v"], truth_tau_h);
    EXPECT_NE(slurp(dir / "w" / "window.csv").find(",catalog\n"), std::string::npos);

    const auto o = run_bdisp(tau_window("tau.sqlite", dir / "o", "--float-tau-h 30"));
    ASSERT_EQ(o.exit_code, 0) << o.err;
    const auto ro = nlohmann::json::parse(slurp(dir / "o" / "window.json"))["launches"][1];
    EXPECT_EQ(ro["float_tau_source"], "--float-tau-h");
    EXPECT_DOUBLE_EQ(ro["float_tau_u_h"].get<double>(), 30.0);
    // The longer tau keeps the wind error longer: a larger sigma after 2 h (tau 30 h > about 12 h).
    EXPECT_GT(ro["sigma_east_m"].get<double>(), rows[1]["sigma_east_m"].get<double>());

    const auto none = run_bdisp(tau_window("one.sqlite", dir / "n", ""));
    EXPECT_EQ(none.exit_code, 1) << none.err;
    EXPECT_NE(none.err.find("temporal models"), std::string::npos) << none.err;
    EXPECT_NE(none.err.find("--float-tau-h"), std::string::npos) << none.err;
}

TEST(CliWindow, BadUsageSaysWhichFlag) {
    const auto a = run_bdisp("window " + common() + " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --out /tmp/x");
    EXPECT_EQ(a.exit_code, 2);
    EXPECT_NE(a.err.find("--drop-altitude-m"), std::string::npos) << a.err;
    const auto b = run_bdisp("window " + common() +
                             " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --every 1x "
                             "--drop-altitude-m 20000 --out /tmp/x");
    EXPECT_EQ(b.exit_code, 2);
    EXPECT_NE(b.err.find("--every"), std::string::npos) << b.err;
    const auto c = run_bdisp("window " + common() +
                             " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --float-hours 2 "
                             "--out /tmp/x");
    EXPECT_EQ(c.exit_code, 2);
    EXPECT_NE(c.err.find("--float-tau-h"), std::string::npos) << c.err;
}

#ifdef BDISP_SLOW_TESTS
namespace {

// A field of a launch of window.json under its name with the _utc suffix of the UTC time rule, or the older name.
std::string utc_field(const nlohmann::json& launch, const std::string& name) {
    return launch.contains(name + "_utc") ? launch[name + "_utc"].get<std::string>() : launch[name].get<std::string>();
}

}  // namespace

// Acceptance (docs/planning.md, "Window against the Monte Carlo"): for the three launches 06, 12 and
// 18 UTC of the test archive, window's P(target) at the 25 km drop agrees with the fraction of 1000
// Monte Carlo ascents (bdisp montecarlo --target on the same run, launch and models' lead) inside the
// target within 3 binomial standard errors. Each target is a square of half-side 1.5 sigma_max, its
// centre 1 sigma_max east of the launch's drop point (P about 0.6: a test of the centre and of the
// spread, not only of the tails). Each launch has its own seed (11, 12, 13): with one seed the three
// samples are the same standard normals (a run's draws depend on the seed and the run index only), and
// their offsets from P move together (correlation 0.75-0.93 over nine seeds, docs/planning.md).
TEST(CliWindowAcceptance, ThreeLaunchesAgreeWithTheMonteCarloWithinThreeBinomialSE) {
    const auto dir = temp_dir("cli-window-accept");
    const auto w = run_bdisp(three_launch_window(dir / "w", "--no-plots"));
    ASSERT_EQ(w.exit_code, 0) << w.err;
    const auto launches = nlohmann::json::parse(slurp(dir / "w" / "window.json"))["launches"];
    ASSERT_EQ(launches.size(), 3u);
    const int runs = 1000;
    for (std::size_t i = 0; i < 3; ++i) {
        const auto& l = launches[i];
        const std::string launch = utc_field(l, "launch"), base = utc_field(l, "base");
        const double lat = l["lat_deg"], lon = l["lon_deg"];
        const double se = l["sigma_east_m"], sn = l["sigma_north_m"];
        const double sigma_max_m = bdisp::test::larger_semi_axis_m(se, sn, l["correlation"]);
        const double m_lat = 111132.0, m_lon = 111320.0 * std::cos(lat * M_PI / 180.0);
        const fs::path target =
            write_target_square(dir, "target" + std::to_string(i) + ".geojson", lat, lon + sigma_max_m / m_lon,
                                1.5 * sigma_max_m / m_lat, 1.5 * sigma_max_m / m_lon);
        const fs::path wout = dir / ("w" + std::to_string(i));
        // The whole window again with this target (a window of the 12 UTC launch alone takes the 12 UTC run,
        // which does not cover it; the 06-18 window takes the 00 UTC run for it, as above).
        const auto wt = run_bdisp(three_launch_window(wout, "--no-plots --target '" + target.string() + "'"));
        ASSERT_EQ(wt.exit_code, 0) << wt.err;
        const auto lw = nlohmann::json::parse(slurp(wout / "window.json"))["launches"][i];
        ASSERT_EQ(utc_field(lw, "launch"), launch);
        const double p = lw["p_target"];
        const fs::path mout = dir / ("mc" + std::to_string(i));
        const auto mc =
            run_bdisp("montecarlo --forecast '" + (archive() / "fc").string() + "' --balloon '" + src +
                      "/samples/balloon-dtft1.json' --models '" + (archive() / "truth.json").string() + "' --base " +
                      base + " --launch " + launch + " --lead-h " + std::to_string(l["models_lead_h"].get<double>()) +
                      " --runs " + std::to_string(runs) + " --seed " + std::to_string(11 + i) +
                      " --threads 2 --altitudes-m 25000 --no-plots --target '" + target.string() + "' --out '" +
                      mout.string() + "'");
        ASSERT_EQ(mc.exit_code, 0) << mc.err;
        const auto row = nlohmann::json::parse(slurp(mout / "coverage.json"))["rows"][0];
        const double frac = row["target_inside_frac"];
        // The same Gaussian on the same ascent: montecarlo's analytic P is window's.
        EXPECT_NEAR(row["target_probability"].get<double>(), p, 1e-6) << launch;
        const double binomial_se = std::sqrt(p * (1.0 - p) / runs);
        EXPECT_NEAR(frac, p, 3.0 * binomial_se) << launch;
        // The default P is the gas-mass mixture's; the single Gaussian's beside it.
        EXPECT_EQ(lw["p_target_method"], "mixture");
        const double pg = lw["p_target_gaussian"];
        EXPECT_NEAR(row["target_probability_gaussian"].get<double>(), pg, 1e-6) << launch;
        const auto& mix = lw["gas_mass_mixture"];
        std::printf(
            "%s (base %s, lead %.0f h): window P(target) mixture %.4f, single Gaussian %.4f; Monte Carlo %d/%d = "
            "%.4f (%+.2f SE of the mixture's, %+.2f of the Gaussian's); sigma max %.0f m; mean offset from the "
            "nominal: Monte Carlo E %+.0f m N %+.0f m, mixture E %+.0f m N %+.0f m; sample/LinCov sigma E %.3f N "
            "%.3f\n",
            launch.c_str(), base.c_str(), l["lead_h"].get<double>(), p, pg, row["target_n_inside"].get<int>(), runs,
            frac, (frac - p) / binomial_se, (frac - pg) / std::sqrt(pg * (1.0 - pg) / runs), sigma_max_m,
            row["sample_mean_east_m"].get<double>(), row["sample_mean_north_m"].get<double>(),
            mix["mean_east_m"].get<double>(), mix["mean_north_m"].get<double>(), row["sigma_ratio_east"].get<double>(),
            row["sigma_ratio_north"].get<double>());
    }
}
#endif  // BDISP_SLOW_TESTS
