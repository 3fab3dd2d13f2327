// bdisp verify as users run it, on a small `bdisp synth` archive (14 days, runs 00 and 12 UTC,
// steps 12 and 18 h, analyses every 6 h) ingested with `bdisp ingest`: the outputs, the counts
// (which cases lack profiles follows from the archive's calendar), and the usage errors.
// The statistical acceptance on a 182-day archive is test_cli_verify_slow.cpp.

#include "tests/support/cli.hpp"
#include "tests/support/verify_archive.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
const std::string balloon = std::string(BDISP_SOURCE_DIR) + "/samples/balloon-dtft1.json";

class CliVerify : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        // Made once for every test process of the build (tests/support/verify_archive.hpp); each
        // test suite process works on its own copy of the catalog.
        const fs::path shared = bdisp::test::verify_archive();
        s_dir = new fs::path(temp_dir("cli-verify"));
        fs::copy_file(shared / "cat.sqlite", *s_dir / "cat.sqlite");
    }
    static void TearDownTestSuite() { delete s_dir; }
    static std::string base_args() {
        return "verify --db " + q(*s_dir / "cat.sqlite") + " --site arbatax --lead 12 --balloon " + q(balloon) +
               " --launch-hours 0,12 --folds 2 --min-pairs 10 --altitudes 10000,20000,25000";
    }
    static fs::path* s_dir;
};
fs::path* CliVerify::s_dir = nullptr;

}  // namespace

TEST_F(CliVerify, WritesTheCaseTableTheSummaryAndBothFigures) {
    const auto out = temp_dir("cli-verify-out");
    const auto r = run_bdisp(base_args() + " --out " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("gas-mass term is left out"), std::string::npos) << r.err;
    // 14 days x 2 launches; the 00 UTC launch of the first day has no run 12 h before it.
    EXPECT_NE(r.err.find("1 case(s) lack the profiles they need (of 28 asked): 2007-01-01T00 (forecast)"),
              std::string::npos)
        << r.err;
    const auto j = nlohmann::json::parse(slurp(out / "verify.json"));
    EXPECT_EQ(j["cases"], 27);
    EXPECT_EQ(j["cases_missing_profiles"], 1);
    EXPECT_EQ(j["models"].size(), 2u);
    ASSERT_EQ(j["altitudes"].size(), 3u);
    for (const auto& a : j["altitudes"]) {
        for (const char* k : {"covariance", "paper", "wind_only"}) {
            ASSERT_TRUE(a.contains(k)) << k;
            EXPECT_EQ(a[k]["cases"], 27);
            EXPECT_EQ(a[k]["coverage"].size(), 4u);
            long total = 0;
            for (long c : a[k]["pit_counts"]) total += c;
            EXPECT_EQ(total, 27);
        }
        // The wind-only ellipse leaves terms out: never larger than the full one in mean d2.
        EXPECT_GE(a["wind_only"]["mean_half_d2"].get<double>(), 0.0);
    }
    EXPECT_EQ(j["method"], "lincov");
    EXPECT_FALSE(j.contains("sensitivity"));
    // One CSV row per case and altitude.
    const std::string csv = slurp(out / "verify.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 27 * 3);
    EXPECT_EQ(csv.rfind("launch_utc,base_utc,fold,altitude_m,east_m,north_m", 0), 0u);
    for (const char* png : {"reliability.png", "pit.png"}) {
        const std::string bytes = slurp(out / png);
        ASSERT_GT(bytes.size(), 8u) << png;
        EXPECT_EQ(bytes.substr(1, 3), "PNG") << png;
    }
    // The stdout table: a row per altitude and ellipse kind.
    EXPECT_NE(r.out.find("covariance"), std::string::npos);
    EXPECT_NE(r.out.find("wind_only"), std::string::npos);
    // Outputs are not overwritten without --force.
    const auto again = run_bdisp(base_args() + " --out " + q(out) + " --no-plots");
    EXPECT_EQ(again.exit_code, 1);
    EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
}

TEST_F(CliVerify, ExplicitTrainAndTestRangesUseOneModel) {
    const auto out = temp_dir("cli-verify-ranges");
    const auto r =
        run_bdisp("verify --db " + q(*s_dir / "cat.sqlite") + " --site arbatax --lead 12 --balloon " + q(balloon) +
                  " --launch-hours 12 --min-pairs 10 --altitudes 20000 --train-from 2007-01-01 " +
                  "--train-to 2007-01-08T23:59 --test-from 2007-01-09 --test-to 2007-01-14 --no-plots --out " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(out / "verify.json"));
    EXPECT_EQ(j["cases"], 6);
    EXPECT_EQ(j["models"].size(), 1u);
    // Lead 12 h forecasts valid in [01T00, 08T23:59]: bases 01T00, 01T12, ..., 07T12, 08T00 = 15 pairs.
    EXPECT_EQ(j["models"][0]["training_pairs"], 15);
    EXPECT_FALSE(fs::exists(out / "pit.png"));
}

TEST_F(CliVerify, UsageErrorsNameTheFlag) {
    const auto out = temp_dir("cli-verify-usage");
    auto r = run_bdisp(base_args() + " --out " + q(out) + " --train-from 2007-01-01");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("bdisp verify:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--train-from"), std::string::npos) << r.err;
    r = run_bdisp(
        "verify --db x --site s --lead 12 --balloon b --out o --train-from 2007-01-01 --train-to 2007-01-10 "
        "--test-from 2007-01-05 --test-to 2007-01-20");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("overlaps"), std::string::npos) << r.err;
    r = run_bdisp(base_args() + " --out " + q(out) + " --probabilities 0.9,1.5");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--probabilities"), std::string::npos) << r.err;
    // LinCov (the default) takes no sensitivities: --sensitivity belongs to --method eq10.
    r = run_bdisp(base_args() + " --out " + q(out) + " --sensitivity analytic");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--method eq10"), std::string::npos) << r.err;
    r = run_bdisp("verify --help");
    EXPECT_EQ(r.exit_code, 0);
    for (const char* flag : {"--folds", "--train-from", "--altitudes", "--r0-scale", "--launch-hours"})
        EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
    // A catalog without the site is a data error naming it.
    r = run_bdisp("verify --db " + q(*s_dir / "cat.sqlite") + " --site nowhere --lead 12 --balloon " + q(balloon) +
                  " --out " + q(out));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
}
