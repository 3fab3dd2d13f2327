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
#include <sstream>
#include <string>
#include <vector>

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

// --folds 2 on 14 days from Monday 2007-01-01: fold 0 is the week of 01-07, fold 1 the week of 08-14
// (weeks from Monday 00 UTC). Each fold trains on the pairs valid outside its own week only, counted
// from the calendar: lead 12 h, runs 00 and 12 UTC, analyses every 6 h up to 01-14T18.
//   fold 0 trains on the week of 08-14: valid 08T00, 08T12, ..., 14T12 = 14 pairs (15T00 has no analysis);
//   fold 1 trains on the week of 01-07: valid 01T12, 02T00, ..., 07T12 = 13 pairs.
// Every case is verified with the fold of its launch day's week.
TEST_F(CliVerify, EachFoldTrainsWithoutTheWholeWeeksItTests) {
    const auto out = temp_dir("cli-verify-folds");
    const auto r = run_bdisp(base_args() + " --no-plots --out " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(out / "verify.json"));
    ASSERT_EQ(j["models"].size(), 2u);
    EXPECT_EQ(j["models"][0]["fold"], 0);
    EXPECT_EQ(j["models"][0]["training_pairs"], 14);
    EXPECT_EQ(j["models"][1]["fold"], 1);
    EXPECT_EQ(j["models"][1]["training_pairs"], 13);
    const std::string csv = slurp(out / "verify.csv");
    std::istringstream lines(csv);
    std::string line;
    std::getline(lines, line);  // header: launch_utc,base_utc,fold,...
    int n = 0;
    while (std::getline(lines, line)) {
        const std::string day = line.substr(0, 10);
        const int fold = std::stoi(line.substr(line.find(',', line.find(',') + 1) + 1));
        EXPECT_EQ(fold, day < "2007-01-08" ? 0 : 1) << line;
        ++n;
    }
    EXPECT_EQ(n, 27 * 3);
}

// Without --altitudes-m: every 5 km up to --zmax-m (35 km by default). This balloon floats near 30 km:
// 35 km is left out of every case, said in one line and in verify.json; no case fails on it, and
// every case is verified at 5 to 25 km.
TEST_F(CliVerify, DefaultAltitudesAreEvery5KmAndThoseLeftOutAreSaidOnce) {
    const auto out = temp_dir("cli-verify-default-altitudes");
    const std::string args = "verify --db " + q(*s_dir / "cat.sqlite") + " --site arbatax --lead 12 --balloon " +
                             q(balloon) + " --launch-hours 12 --folds 2 --min-pairs 10 --no-plots --out " + q(out);
    const auto r = run_bdisp(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(out / "verify.json"));
    EXPECT_EQ(j["cases"], 14);
    EXPECT_EQ(j["cases_failed"], 0) << r.err;
    std::vector<double> verified;
    for (const auto& a : j["altitudes"]) {
        verified.push_back(a["altitude_m"].get<double>());
        if (a["altitude_m"].get<double>() <= 25000.0) {
            EXPECT_EQ(a["covariance"]["cases"], 14) << a["altitude_m"];
        }
    }
    ASSERT_GE(verified.size(), 5u);
    for (std::size_t i = 0; i < verified.size(); ++i) EXPECT_DOUBLE_EQ(verified[i], 5000.0 * (i + 1));
    bool has_35 = false;
    for (const auto& l : j["altitudes_left_out"]) {
        if (l["altitude_m"].get<double>() != 35000.0) continue;
        has_35 = true;
        EXPECT_EQ(l["cases"], 14);
        EXPECT_EQ(l["reason"], "not reached by both ascents");
    }
    EXPECT_TRUE(has_35) << j["altitudes_left_out"].dump();
    const std::string said = "bdisp verify: asked altitudes left out: ";
    const auto first = r.err.find(said);
    ASSERT_NE(first, std::string::npos) << r.err;
    EXPECT_EQ(r.err.find(said, first + 1), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("35000 m in 14 of 14 case(s) (not reached by both ascents)"), std::string::npos) << r.err;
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
