// bdisp window on a small synth archive: each launch's dispersion equals `bdisp disperse` run by
// hand for that launch, the lead is derived from the run each launch takes, the target
// probability is ~0 far away and ~1 around the whole 5-sigma ellipse, and the float phase grows.

#include "tests/support/cli.hpp"
#include "tests/support/target_square.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
using bdisp::test::write_target_square;
namespace fs = std::filesystem;

namespace {

const std::string src = BDISP_SOURCE_DIR;

// Three days of 00/12 UTC runs with steps 6..30 h around Arbatax, written once for the suite.
const fs::path& archive() {
    static const fs::path dir = [] {
        const fs::path d = temp_dir("cli-window-archive");
        const auto r = run_bdisp("synth --out '" + (d / "arch").string() +
                                 "' --start 2007-02-20 --days 3 --steps 6,12,18,24,30 --area 44/3/36/17 --grid-step 1");
        if (r.exit_code != 0) throw std::runtime_error("synth failed: " + r.err);
        return d / "arch";
    }();
    return dir;
}

std::string common() {
    return "--forecast '" + (archive() / "fc").string() + "' --balloon '" + src +
           "/samples/balloon-dtft1.json' --models '" + (archive() / "truth.json").string() + "'";
}

// The window of the launches 06, 12 and 18 UTC of 2007-02-21 dropping at 25 km, written to `out`.
std::string three_launch_window(const fs::path& out, const std::string& extra) {
    return "window " + common() +
           " --from 2007-02-21T06:00Z --to 2007-02-21T18:00Z --every 6h --drop-altitude-m 25000 " + extra + " --out '" +
           out.string() + "'";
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
    const auto first = run_bdisp("window " + common() +
                                 " --from 2007-02-21T18:00Z --to 2007-02-21T18:00Z "
                                 "--drop-altitude-m 25000 --no-plots --out '" +
                                 (dir / "a").string() + "'");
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
        const auto r = run_bdisp("window " + common() +
                                 " --from 2007-02-21T18:00Z --to 2007-02-21T18:00Z "
                                 "--drop-altitude-m 25000 --no-plots --target '" +
                                 target.string() + "' --out '" + out.string() + "'");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const double p = nlohmann::json::parse(slurp(out / "window.json"))["launches"][0]["p_target"];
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
// spread, not only of the tails).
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
        const auto mc = run_bdisp("montecarlo --forecast '" + (archive() / "fc").string() + "' --balloon '" + src +
                                  "/samples/balloon-dtft1.json' --models '" + (archive() / "truth.json").string() +
                                  "' --base " + base + " --launch " + launch + " --lead-h " +
                                  std::to_string(l["models_lead_h"].get<double>()) + " --runs " + std::to_string(runs) +
                                  " --seed 11 --threads 2 --altitudes-m 25000 --no-plots --target '" + target.string() +
                                  "' --out '" + mout.string() + "'");
        ASSERT_EQ(mc.exit_code, 0) << mc.err;
        const auto row = nlohmann::json::parse(slurp(mout / "coverage.json"))["rows"][0];
        const double frac = row["target_inside_frac"];
        // The same Gaussian on the same ascent: montecarlo's analytic P is window's.
        EXPECT_NEAR(row["target_probability"].get<double>(), p, 1e-6) << launch;
        const double binomial_se = std::sqrt(p * (1.0 - p) / runs);
        EXPECT_NEAR(frac, p, 3.0 * binomial_se) << launch;
        std::printf(
            "%s (base %s, lead %.0f h): window P(target) %.4f, Monte Carlo %d/%d = %.4f (%+.2f SE); sigma "
            "max %.0f m; sample mean E %+.0f m N %+.0f m, sample/LinCov sigma E %.3f N %.3f\n",
            launch.c_str(), base.c_str(), l["lead_h"].get<double>(), p, row["target_n_inside"].get<int>(), runs, frac,
            (frac - p) / binomial_se, sigma_max_m, row["sample_mean_east_m"].get<double>(),
            row["sample_mean_north_m"].get<double>(), row["sigma_ratio_east"].get<double>(),
            row["sigma_ratio_north"].get<double>());
    }
}
#endif  // BDISP_SLOW_TESTS
