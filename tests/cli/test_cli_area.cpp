// The forecast area: without --area-deg, a grid that holds more than the default +-3 degrees (a
// global field) is decoded over the flight's reach (max wind x flight time on the launch site's
// profile, docs/cli.md "Forecast area"); montecarlo says how to widen an area its runs leave; window
// decodes twice the area when a flight leaves it, but not where the forecast files' grid ends first.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

struct Track {
    std::vector<double> time_s, lat_deg, lon_deg, wind_m_s;
};

/// The trajectory CSV predict writes, read by column name.
Track read_track(const std::filesystem::path& csv) {
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    {
        std::stringstream ss(line);
        for (std::string c; std::getline(ss, c, ',');) names.push_back(c);
    }
    const auto col = [&](const std::string& n) {
        return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
    };
    Track t;
    while (std::getline(in, line)) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
        t.time_s.push_back(std::stod(f[col("time_s")]));
        t.lat_deg.push_back(std::stod(f[col("lat_deg")]));
        t.lon_deg.push_back(std::stod(f[col("lon_deg")]));
        t.wind_m_s.push_back(std::hypot(std::stod(f[col("v_east_m_s")]), std::stod(f[col("v_north_m_s")])));
    }
    return t;
}

/// The number after `key` in `text` (up to the next space or ')').
double number_after(const std::string& text, const std::string& key) {
    const auto at = text.find(key);
    if (at == std::string::npos) return NAN;
    return std::stod(text.substr(at + key.size()));
}

}  // namespace

TEST(CliArea, AGlobalForecastIsDecodedOverTheFlightsReach) {
    const auto gfs = bdisp::test::realdata_dir() / "jswhit__pygrib__gfs.grb";
    if (!std::filesystem::exists(gfs)) GTEST_SKIP() << gfs << " is absent";
    const auto dir = temp_dir("cli-area");
    // GFS, 2.5-degree global grid, run 2011-10-08 00 UTC, step 72 h; a launch in the North Atlantic jet.
    const std::string base = "predict --balloon '" + std::string(BDISP_SOURCE_DIR) +
                             "/samples/balloon-dtft1.json' --launch 2011-10-11T00:00Z --launch-lat-deg 45 "
                             "--launch-lon-deg -120 --sensitivity none --forecast " +
                             q(gfs);
    const auto r = run_bdisp(base + " --out " + q(dir / "t.csv"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string said = "the forecast's grid holds more than the default area (+-3 deg) and the flight may reach ";
    ASSERT_NE(r.err.find(said), std::string::npos) << r.err;
    const double wind = number_after(r.err, "(max wind ");
    const double flight_s = number_after(r.err, " m/s x ");
    const double half_width = number_after(r.err, "decoding +-");

    // The truth of the stated wind and time: the same ascent on the site's profile (--profile-only, the
    // profile decoded at the site itself) written by predict, its fastest wind and its duration.
    const auto p = run_bdisp(base + " --profile-only --out " + q(dir / "p.csv"));
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const Track site = read_track(dir / "p.csv");
    EXPECT_NEAR(wind, *std::max_element(site.wind_m_s.begin(), site.wind_m_s.end()), 0.06);
    EXPECT_NEAR(flight_s, site.time_s.back(), 0.5);
    // The rule: reach in degrees of latitude (111.19 km) plus one spacing (0.5), up to a multiple of it.
    const double reach_deg = wind * flight_s / (6371000.0 * std::numbers::pi / 180.0);
    EXPECT_NEAR(half_width, std::ceil((reach_deg + 0.5) / 0.5) * 0.5, 0.51);
    EXPECT_GT(half_width, 3.0);
    // The lattice decoded holds the flight: every point within the half-width (longitude: / cos lat).
    const Track flown = read_track(dir / "t.csv");
    for (std::size_t i = 0; i < flown.time_s.size(); ++i) {
        EXPECT_LT(std::abs(flown.lat_deg[i] - 45.0), half_width);
        EXPECT_LT(std::abs(flown.lon_deg[i] + 120.0), half_width / std::cos(45.0 * std::numbers::pi / 180.0));
    }
    const std::string lattice = std::to_string(static_cast<int>(std::lround(2 * half_width / 0.5)) + 1) + " x ";
    EXPECT_NE(r.err.find("on " + lattice), std::string::npos) << r.err;

    // --area-deg chooses: no second decode, no sentence.
    const auto given = run_bdisp(base + " --area-deg 3 --out " + q(dir / "g.csv"));
    ASSERT_EQ(given.exit_code, 0) << given.err;
    EXPECT_EQ(given.err.find(said), std::string::npos) << given.err;
    EXPECT_NE(given.err.find("on 13 x "), std::string::npos) << given.err;
}

TEST(CliArea, MonteCarloRunsThatLeaveTheAreaSayHowToWidenIt) {
    const auto dir = temp_dir("cli-area-mc");
    ASSERT_EQ(run_bdisp("synth --out " + q(dir / "a") +
                        " --days 2 --steps-h 6,18 --bbox-deg 44/3/36/17 "
                        "--grid-step-deg 0.5")
                  .exit_code,
              0);
    const auto models = dir / "models.json";
    std::ofstream(models) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1500},
       {"lead_h": 18, "variable": "v", "r0": 1.0, "z_m": 1500}, {"lead_h": 18, "variable": "t", "r0": 0.5, "z_m": 1000},
       {"lead_h": 18, "variable": "p", "r0": 100.0, "z_m": 3000}]})";
    // +-0.5 degrees: the nominal ascent leaves the area near 8.7 km and so do some runs.
    const auto r = run_bdisp(
        "montecarlo --models " + q(models) + " --lead-h 18 --balloon '" + std::string(BDISP_SOURCE_DIR) +
        "/samples/balloon-dtft1.json' --launch 2007-01-02T06:00Z --forecast " + q(dir / "a" / "fc") +
        " --area-deg 0.5 --area-spacing-deg 0.25 --runs 20 --altitudes-m 8000 --no-plots --out " + q(dir / "mc"));
    EXPECT_LE(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("leaves the forecast area"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(39.43..40.43N, 9.05..10.35E, --area-deg 0.5 around the site): widen it, e.g. --area-deg 1"),
              std::string::npos)
        << r.err;
}

namespace {

/// The number of times `needle` occurs in `text`.
std::size_t count_of(const std::string& text, const std::string& needle) {
    std::size_t n = 0;
    for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++n;
    return n;
}

/// A window of the one launch 2007-02-21 06 UTC on the synth archive `arch` (synth's truth as its
/// models), floating `hours` after the ascent, written to `out`.
std::string float_window(const std::filesystem::path& arch, int hours, const std::filesystem::path& out,
                         const std::string& extra = "") {
    return "window --forecast " + q(arch / "fc") + " --balloon '" + std::string(BDISP_SOURCE_DIR) +
           "/samples/balloon-dtft1.json' --models " + q(arch / "truth.json") +
           " --from 2007-02-21T06:00Z --to 2007-02-21T06:00Z --float-hours " + std::to_string(hours) +
           " --float-tau-h 36 --gas-mass-nodes 0 --no-plots " + extra + " --out " + q(out);
}

/// A synth archive of 2007-02-20 and 21 (runs 00/12 UTC, steps `steps`) over `bbox` (N/W/S/E) with grid spacing
/// `step_deg`, in `dir`.
void make_archive(const std::filesystem::path& dir, const std::string& bbox, const std::string& steps,
                  double step_deg) {
    const auto r = run_bdisp("synth --out " + q(dir) + " --start 2007-02-20 --days 2 --steps " + steps +
                             " --bbox-deg " + bbox + " --grid-step-deg " + std::to_string(step_deg));
    ASSERT_EQ(r.exit_code, 0) << r.err;
}

/// The float window of float_window on a new 1-degree synth archive over `bbox` in dir/a.
bdisp::test::CliResult float_window_on_new_archive(const std::filesystem::path& dir, const std::string& bbox, int hours,
                                                   const std::filesystem::path& out) {
    make_archive(dir / "a", bbox, "6,12,18,24", 1.0);
    return run_bdisp(float_window(dir / "a", hours, out));
}

/// The box "A..BN, C..DE" that follows `key` in `text` lies within [lat_lo, lat_hi] x [lon_lo, lon_hi] degrees.
void expect_box_within(const std::string& text, const std::string& key, double lat_lo, double lat_hi, double lon_lo,
                       double lon_hi) {
    const auto at = text.find(key);
    ASSERT_NE(at, std::string::npos) << text;
    const std::string box = text.substr(at + key.size());
    EXPECT_GE(std::stod(box), lat_lo) << box;
    EXPECT_LE(number_after(box, ".."), lat_hi) << box;
    EXPECT_GE(number_after(box, "N, "), lon_lo) << box;
    EXPECT_LE(number_after(box.substr(box.find("N, ")), ".."), lon_hi) << box;
}

}  // namespace

// A synth archive over 30-50 N, 5 W-35 E: 14 h of float from Arbatax (9.7 E) drift east beyond the default
// +-6 degrees (+-7.8 degrees of longitude at 39.9 N, to 17.5 E). Without --area-deg the window is decoded
// again over +-12 degrees and flown again: the result is that of --area-deg 12 asked for.
TEST(CliArea, AWindowWhoseFlightLeavesTheAreaIsFlownAgainOnTwiceTheArea) {
    const auto dir = temp_dir("cli-area-window-retry");
    const auto r = float_window_on_new_archive(dir, "50/-5/30/35", 14, dir / "retry");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_of(r.err, "leaves the decoded area (+-6 deg around the site): decoding +-12 deg"), 1u) << r.err;
    EXPECT_EQ(count_of(r.err, "decoding +-24 deg"), 0u) << r.err;
    const auto asked = run_bdisp(float_window(dir / "a", 14, dir / "asked", "--area-deg 12"));
    ASSERT_EQ(asked.exit_code, 0) << asked.err;
    EXPECT_EQ(asked.err.find("leaves the decoded area"), std::string::npos) << asked.err;
    const std::string retried = bdisp::test::slurp(dir / "retry" / "window.csv");
    EXPECT_EQ(retried, bdisp::test::slurp(dir / "asked" / "window.csv"));
    EXPECT_EQ(count_of(retried, ",float+"), 14u) << retried;
    // The last hour is east of the +-6 degree area: the retry was needed.
    const auto last = retried.rfind("float+14h");
    ASSERT_NE(last, std::string::npos);
    std::stringstream row(retried.substr(retried.rfind('\n', last) + 1));
    std::vector<std::string> f;
    for (std::string c; std::getline(row, c, ',');) f.push_back(c);
    ASSERT_GT(f.size(), 7u);
    EXPECT_GT(std::stod(f[7]), 9.70 + 6.0 / std::cos(39.93 * std::numbers::pi / 180.0)) << retried;  // lon_deg
}

// The same float over a regional archive that ends at 17 E (36-44 N, 3-17 E): the default +-6 degrees already
// reach past it in longitude, so the drift leaves the files' grid, and a wider decode would hold nothing more.
// The window is not decoded again in vain (before, it was flown at +-12, +-24 and +-30 degrees, and then the
// launch failed whole): the failure names where the grid ends, and the launch keeps the whole hours of float
// before its drift left, those of a window that asks for only that many.
TEST(CliArea, AWindowIsNotDecodedWiderWhereTheForecastFilesGridEndsInsideTheArea) {
    const auto dir = temp_dir("cli-area-window-grid-ends");
    const auto r = float_window_on_new_archive(dir, "44/3/36/17", 10, dir / "w");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_of(r.err, "decoding +-"), 0u) << r.err;
    EXPECT_EQ(count_of(r.err, "which ends inside the decoded area (+-6 deg around the site) on every side"), 1u)
        << r.err;
    EXPECT_NE(r.err.find("the forecast files' grid ends there"), std::string::npos) << r.err;
    // The box of the points with a profile is inside the files' 36-44 N, 3-17 E.
    expect_box_within(r.err, "the forecast's profiles hold ", 36.0, 44.0, 3.0, 17.0);
    const auto at = r.err.find("the float rows end after ");
    ASSERT_NE(at, std::string::npos) << r.err;
    const int hours = std::stoi(r.err.substr(at + std::string("the float rows end after ").size()));
    ASSERT_GE(hours, 1);
    ASSERT_LT(hours, 10);
    EXPECT_NE(r.err.find(" h of the 10 asked: the float drift left"), std::string::npos) << r.err;
    const std::string kept = bdisp::test::slurp(dir / "w" / "window.csv");
    EXPECT_EQ(count_of(kept, ",float+"), static_cast<std::size_t>(hours)) << kept;
    const auto asked = run_bdisp(float_window(dir / "a", hours, dir / "asked"));
    ASSERT_EQ(asked.exit_code, 0) << asked.err;
    EXPECT_EQ(asked.err.find("the float rows end after"), std::string::npos) << asked.err;
    EXPECT_EQ(kept, bdisp::test::slurp(dir / "asked" / "window.csv"));
}

// A synth grid of +-0.7 degrees around Arbatax inside predict's default +-3 degree lattice: the ascent leaves the
// grid near 13 km, well inside the decoded area. Before, the stop named only the decoded area (which holds the
// stop point) and gave no advice; now it names the box with profiles and says a wider --area-deg holds no more.
TEST(CliArea, AFlightThatLeavesTheForecastFilesGridInsideTheAreaIsToldAWiderAreaHoldsNoMore) {
    const auto dir = temp_dir("cli-area-grid-ends");
    make_archive(dir / "a", "40.6/9.2/39.2/10.6", "6,18", 0.2);
    const auto r = run_bdisp("predict --balloon '" + std::string(BDISP_SOURCE_DIR) +
                             "/samples/balloon-dtft1.json' --launch 2007-02-21T06:00Z --forecast " +
                             q(dir / "a" / "fc") + " --out " + q(dir / "p.csv"));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the forecast files' grid ends there"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("the flight reached the edge of the forecast files' grid ("), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("a wider --area-deg holds no more of it there"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("widen it, e.g."), std::string::npos) << r.err;
    // The box holds profiles only within the synth grid's 39.2-40.6 N, 9.2-10.6 E.
    expect_box_within(r.err, "the flight reached the edge of the forecast files' grid (", 39.2, 40.6, 9.2, 10.6);
}

// montecarlo --float-hours: the reach a grid wider than the default area is decoded over includes the float's
// hours (before, only the ascent's: +-3 degrees, and 18 of 2000 runs of 3 h of float left the area). The stated
// time is the ascent on the launch site's profile (predict --profile-only) plus the 3 h.
TEST(CliArea, MonteCarloThroughFloatDecodesOverTheReachOfTheFloatToo) {
    const auto dir = temp_dir("cli-area-mc-float");
    make_archive(dir / "a", "44/3/36/17", "6,12,18,24", 1.0);
    const std::string balloon = "--balloon '" + std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json'";
    const std::string launch = " --base 2007-02-21T00:00Z --launch 2007-02-21T12:00Z --forecast " + q(dir / "a" / "fc");
    const auto r = run_bdisp("montecarlo " + balloon + launch + " --models " + q(dir / "a" / "truth.json") +
                             " --lead-h 12 --runs 20 --float-hours 3 --float-tau-h 36 --altitudes-m 20000 "
                             "--no-plots --out " +
                             q(dir / "mc"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_NE(r.err.find(" s of flight on the launch site's profile, 10800 s of them at float): decoding +-"),
              std::string::npos)
        << r.err;
    const double wind = number_after(r.err, "(max wind ");
    const double flight_s = number_after(r.err, " m/s x ");
    const double half_width = number_after(r.err, "decoding +-");
    const auto p =
        run_bdisp("predict " + balloon + launch + " --sensitivity none --profile-only --out " + q(dir / "p.csv"));
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const Track site = read_track(dir / "p.csv");
    EXPECT_NEAR(wind, *std::max_element(site.wind_m_s.begin(), site.wind_m_s.end()), 0.06);
    EXPECT_NEAR(flight_s, site.time_s.back() + 10800.0, 0.5);
    const double reach_deg = wind * flight_s / (6371000.0 * std::numbers::pi / 180.0);
    EXPECT_NEAR(half_width, std::ceil((reach_deg + 0.5) / 0.5) * 0.5, 0.51);
    EXPECT_GT(half_width, 3.0);
}

// predict on an archive of one file per run (synth: runs 00 and 12 UTC of two days, 4 files) decodes only the
// file of the run before the launch past its headers, and says so with the number of files; with --base, that
// run's file. The number of files is the test's own count of the archive's folder.
TEST(CliArea, PredictReadsOnlyTheFileOfTheRunItUsesPastItsHeaders) {
    const auto dir = temp_dir("cli-area-files-read");
    make_archive(dir / "a", "44/3/36/17", "6,12,18,24", 1.0);
    std::size_t n_files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir / "a" / "fc")) n_files += e.is_regular_file() ? 1 : 0;
    ASSERT_GE(n_files, 3u);
    const std::string predict = "predict --balloon '" + std::string(BDISP_SOURCE_DIR) +
                                "/samples/balloon-dtft1.json' --sensitivity none --forecast " + q(dir / "a" / "fc");
    const std::string said =
        " file(s) decoded, from 1 of the files: the others hold only other runs and were read to their headers only";
    for (const std::string& when : {std::string(" --launch 2007-02-21T15:00Z"),
                                    std::string(" --launch 2007-02-21T15:00Z --base 2007-02-20T12:00Z")}) {
        const auto r = run_bdisp(predict + when + " --out " + q(dir / "t.csv") + " --force");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_NE(r.err.find("in " + std::to_string(n_files) + said), std::string::npos) << r.err;
    }
}
