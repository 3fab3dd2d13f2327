// The forecast area: without --area-deg, a grid that holds more than the default +-3 degrees (a
// global field) is decoded over the flight's reach (max wind x flight time on the launch site's
// profile, docs/cli.md "Forecast area"); montecarlo says how to widen an area its runs leave.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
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
    const double reach_deg = wind * flight_s / (6371000.0 * M_PI / 180.0);
    EXPECT_NEAR(half_width, std::ceil((reach_deg + 0.5) / 0.5) * 0.5, 0.51);
    EXPECT_GT(half_width, 3.0);
    // The lattice decoded holds the flight: every point within the half-width (longitude: / cos lat).
    const Track flown = read_track(dir / "t.csv");
    for (std::size_t i = 0; i < flown.time_s.size(); ++i) {
        EXPECT_LT(std::abs(flown.lat_deg[i] - 45.0), half_width);
        EXPECT_LT(std::abs(flown.lon_deg[i] + 120.0), half_width / std::cos(45.0 * M_PI / 180.0));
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
