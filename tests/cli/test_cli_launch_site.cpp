// --launch-lat, --launch-lon, --launch-altitude-m override the balloon file's launch site.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

TEST(CliLaunchSite, CommandLineSiteOverridesTheBalloonFileAndIsSaid) {
    const auto dir = temp_dir("cli-launch-site");
    const std::string samples = std::string(BDISP_SOURCE_DIR) + "/samples";
    const auto out = dir / "t.csv";
    const auto r = run_bdisp("predict --balloon '" + samples +
                             "/balloon-dtft1.json' --launch 2007-02-24T10:00Z "
                             "--standard-atmosphere --to-altitude 2000 --sensitivity none --launch-lat 45.5 "
                             "--launch-lon -20.25 --launch-altitude-m 300 --out '" +
                             out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("--launch-lat-deg 45.5 (the balloon file says 39.93)"), std::string::npos) << r.err;
    std::ifstream in(out);
    std::string header, first;
    std::getline(in, header);
    std::getline(in, first);
    EXPECT_EQ(header.rfind("time_s,altitude_m,lat_deg,lon_deg", 0), 0u) << header;
    std::stringstream ss(first);
    std::string t, z, lat, lon;
    std::getline(ss, t, ','), std::getline(ss, z, ','), std::getline(ss, lat, ','), std::getline(ss, lon, ',');
    EXPECT_DOUBLE_EQ(std::stod(z), 300.0);
    EXPECT_DOUBLE_EQ(std::stod(lat), 45.5);
    EXPECT_DOUBLE_EQ(std::stod(lon), -20.25);
    const auto bad = run_bdisp("predict --balloon '" + samples +
                               "/balloon-dtft1.json' --launch 2007-02-24T10:00Z "
                               "--standard-atmosphere --launch-lat 95 --out '" +
                               (dir / "u.csv").string() + "'");
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    EXPECT_NE(bad.err.find("--launch-lat"), std::string::npos) << bad.err;
}

TEST(CliLaunchSite, PredictWithoutAnAtmosphereSaysItFliesInCalmStandardAir) {
    const auto dir = temp_dir("cli-calm");
    const std::string samples = std::string(BDISP_SOURCE_DIR) + "/samples";
    const auto r = run_bdisp("predict --balloon '" + samples +
                             "/balloon-dtft1.json' --launch 2007-02-24T10:00Z "
                             "--to-altitude 1000 --sensitivity none --out '" +
                             (dir / "t.csv").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("bdisp predict: no --forecast, --profile or --standard-atmosphere: the balloon flies in calm "
                         "standard air"),
              std::string::npos)
        << r.err;
}

// Monte Carlo progress: on stderr with --progress, never when stderr is not a terminal by default.
TEST(CliProgress, MonteCarloShowsRunsDoneOnlyWhenAsked) {
    const auto dir = temp_dir("cli-mc-progress");
    const std::string src = BDISP_SOURCE_DIR;
    const auto models = dir / "models.json";
    std::ofstream(models) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1500},
       {"lead_h": 18, "variable": "v", "r0": 1.0, "z_m": 1500}, {"lead_h": 18, "variable": "t", "r0": 0.5, "z_m": 1000},
       {"lead_h": 18, "variable": "p", "r0": 100.0, "z_m": 3000}]})";
    const std::string base =
        "montecarlo --models '" + models.string() + "' --lead 18 --balloon '" + src +
        "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --standard-atmosphere --runs 20 --seed 3 "
        "--altitudes 5000 --no-plots --force --out '" +
        (dir / "out").string() + "'";
    const auto quiet = run_bdisp(base);
    ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
    EXPECT_EQ(quiet.err.find('\r'), std::string::npos) << quiet.err;
    const auto shown = run_bdisp(base + " --progress");
    ASSERT_EQ(shown.exit_code, 0) << shown.err;
    // Redrawn at most every 0.2 s (tools/progress.hpp); the last count always.
    const auto final_count = shown.err.find("\r\x1b[Kbdisp montecarlo: 20/20 runs (100%)\n");
    EXPECT_NE(final_count, std::string::npos) << shown.err;
    // The analytic dispersion's note (it is computed while the runs fly) comes after the final count,
    // whichever finishes first.
    const auto lincov_note = shown.err.find("bdisp montecarlo: LinCov along the nominal ascent");
    ASSERT_NE(lincov_note, std::string::npos) << shown.err;
    EXPECT_GT(lincov_note, final_count) << shown.err;
}
