// Progress lines (tools/progress.hpp): with --progress they appear on stderr even when it is a file,
// without it (stderr not a terminal) none do, for synth, stats, predict's forecast decode and the demo.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <string>

using bdisp::test::run_bdisp;
using bdisp::test::temp_dir;

namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

/// A drawn progress line of `command`: "\r", erase to the end of the line, "bdisp CMD: ".
std::string line_start(const std::string& command) { return "\r\x1b[Kbdisp " + command + ": "; }

}  // namespace

TEST(CliProgress, SynthStatsAndPredictShowProgressOnlyWhenAsked) {
    const auto dir = temp_dir("cli-progress");
    const std::string synth =
        "synth --out " + q(dir / "a") + " --days 3 --steps-h 6 --run-hours 0 --analysis-hours 0,6";
    const auto quiet = run_bdisp(synth);
    ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
    EXPECT_EQ(quiet.err.find('\r'), std::string::npos) << quiet.err;
    const auto shown = run_bdisp(synth + " --force --progress");
    ASSERT_EQ(shown.exit_code, 0) << shown.err;
    // 3 days: 6 analyses and 3 runs, a file each (per-base layout); the last count always drawn.
    EXPECT_NE(shown.err.find(line_start("synth") + "9/9 files (100%)\n"), std::string::npos) << shown.err;

    const std::string db = q(dir / "c.sqlite");
    ASSERT_EQ(
        run_bdisp("ingest --db " + db + " --site arbatax --lat-deg 39.93 --lon-deg 9.70 " + q(dir / "a")).exit_code, 0);
    const std::string stats = "stats --db " + db + " --site arbatax --leads-h 6 --bootstrap 0 --min-pairs 3";
    const auto s_quiet = run_bdisp(stats);
    EXPECT_EQ(s_quiet.err.find('\r'), std::string::npos) << s_quiet.err;
    const auto s_shown = run_bdisp(stats + " --progress");
    EXPECT_NE(s_shown.err.find(line_start("stats") + "3 forecast(s) read; 1 of 1 lead(s) done"), std::string::npos)
        << s_shown.err;

    const std::string predict = "predict --balloon '" + std::string(BDISP_SOURCE_DIR) +
                                "/samples/balloon-dtft1.json' --launch 2007-01-01T06:00Z --forecast " +
                                q(dir / "a" / "fc") + " --to-altitude-m 3000 --sensitivity none --force --out " +
                                q(dir / "t.csv");
    const auto p_quiet = run_bdisp(predict);
    ASSERT_EQ(p_quiet.exit_code, 0) << p_quiet.err;
    EXPECT_EQ(p_quiet.err.find('\r'), std::string::npos) << p_quiet.err;
    const auto p_shown = run_bdisp(predict + " --progress");
    ASSERT_EQ(p_shown.exit_code, 0) << p_shown.err;
    EXPECT_NE(p_shown.err.find(line_start("predict") + "3/3 forecast files decoded (100%)\n"), std::string::npos)
        << p_shown.err;
    EXPECT_NE(run_bdisp(predict + " --progress --no-progress").exit_code, 0) << "the two flags exclude each other";
}

// The demo passes --progress on to each step: the final line of every step that draws one. The
// cheapest demo that runs every step: 30 days (from 2007-01-26 the archive reaches the launch day,
// 2007-02-24, on its 30th), 10 Monte Carlo runs. The counts follow from the archive's calendar:
// runs at 00 and 12 UTC with steps 6 and 18 h, one file per run (60) and per analysis, four a day
// (120): 180 files; 60 runs x 2 steps = 120 forecasts for stats. Without --progress (stderr is a
// file) the demo draws none: CliDemo.MonteCarloOnTheDemoScenarioConfirmsTheAnalyticEllipse.
TEST(CliProgress, TheDemoPassesProgressOnToEveryStep) {
    const auto dir = temp_dir("cli-progress-demo");
    const auto r = run_bdisp("demo --days 30 --runs 10 --progress --out " + q(dir / "demo"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const std::string& line :
         {line_start("synth") + "180/180 files (100%)\n", line_start("ingest") + "files 180/180 ",
          line_start("stats") + "120 forecast(s) read; 2 of 2 lead(s) done",
          line_start("predict") + "60/60 forecast files decoded (100%)\n",
          line_start("disperse") + "60/60 forecast files decoded (100%)\n",
          line_start("montecarlo") + "10/10 runs (100%)\n"})
        EXPECT_NE(r.err.find(line), std::string::npos) << line;
    EXPECT_TRUE(std::filesystem::exists(dir / "demo" / "report.html"));
    const auto few = run_bdisp("demo --days 29 --out " + q(dir / "few"));
    EXPECT_EQ(few.exit_code, 2) << "29 days do not reach the launch day: " << few.err;
    EXPECT_NE(few.err.find("--days"), std::string::npos) << few.err;
}
