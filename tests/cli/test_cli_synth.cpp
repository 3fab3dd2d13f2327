// The bdisp binary as users run it: help, exit codes, messages naming the flag at fault.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

TEST(CliMain, HelpListsCommandsAndExitCodes) {
    const auto r = run_bdisp("help");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("synth"), std::string::npos);
    EXPECT_NE(r.out.find("Exit status"), std::string::npos);
    const auto none = run_bdisp("");
    EXPECT_EQ(none.exit_code, 2);
    const auto bad = run_bdisp("frobnicate");
    EXPECT_EQ(bad.exit_code, 2);
    EXPECT_NE(bad.err.find("'frobnicate' is not a command"), std::string::npos);
}

TEST(CliSynth, HelpExplainsEveryFlagWithUnits) {
    const auto r = run_bdisp("synth --help");
    EXPECT_EQ(r.exit_code, 0);
    for (const char* flag :
         {"--out", "--lat-deg", "--lon-deg", "--days", "--edition", "--height-param", "--levels", "--grid",
          "--grid-step-deg", "--bbox-deg", "--steps-h", "--run-hours", "--layout", "--seed", "--force", "--truth-in"})
        EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
    EXPECT_NE(r.out.find("degrees"), std::string::npos);
    EXPECT_NE(r.out.find("EXIT STATUS"), std::string::npos);
}

TEST(CliSynth, BadOptionValuesAreUsageErrorsNamingTheFlag) {
    const auto dir = temp_dir("cli-synth-bad");
    struct Case {
        const char* args;
        const char* expected;
    };
    for (const Case& c :
         {Case{"--days -3", "--days"}, Case{"--levels era6", "--levels"}, Case{"--lat 95", "--lat"},
          Case{"--edition 3", "--edition"}, Case{"--steps 6,x", "--steps"}, Case{"--start 2007-02-30", "--start"},
          Case{"--area 41/9/42/10", "--bbox-deg"}, Case{"--lat 20 --area 41/9/39/10.5", "outside"},
          Case{"--runs 0", "--run-hours"}, Case{"--dz-m 5", "--dz-m"}}) {
        const auto r = run_bdisp("synth --out '" + (dir / "x").string() + "' " + c.args);
        EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.err;
        EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << ": " << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "x")) << c.args;
    }
}

TEST(CliSynth, ExistingOutputNeedsForce) {
    const auto dir = temp_dir("cli-synth-force");
    const std::string args = "synth --out '" + dir.string() + "' --days 1 --steps 6 --area 41/9/39/10.5";
    ASSERT_EQ(run_bdisp(args).exit_code, 0);
    const auto again = run_bdisp(args);
    EXPECT_EQ(again.exit_code, 1);
    EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
    EXPECT_EQ(run_bdisp(args + " --force").exit_code, 0);
}

TEST(CliSynth, TruthInReplacesTheDefaultStatistics) {
    const auto dir = temp_dir("cli-synth-truth");
    const auto truth = dir / "my-truth.json";
    {
        std::ofstream out(truth);
        out << R"({"models": [{"lead_h": 6, "variable": "u", "r0": 9.0, "z_m": 800},
                              {"lead_h": 6, "variable": "v", "r0": 1.0, "z_m": 800},
                              {"lead_h": 6, "variable": "t", "r0": 0.25, "z_m": 900},
                              {"lead_h": 6, "variable": "p", "r0": 4.0, "z_m": 2000}]})";
    }
    const auto out = dir / "archive";
    const auto r = run_bdisp("synth --out '" + out.string() + "' --days 1 --steps 6 --area 41/9/39/10.5 --truth-in '" +
                             truth.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(out / "truth.json");
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("\"r0\": 9.0"), std::string::npos) << ss.str();
    // A truth without the lead asked for is a clear error naming lead and variable.
    const auto missing = run_bdisp("synth --out '" + (dir / "b").string() +
                                   "' --days 1 --steps 18 --area 41/9/39/10.5 --truth-in '" + truth.string() + "'");
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("lead 18"), std::string::npos) << missing.err;
}
