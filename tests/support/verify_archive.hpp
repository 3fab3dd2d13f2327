#pragma once
// The small archive of the bdisp verify CLI tests: a `bdisp synth` archive (14 days, runs 00 and
// 12 UTC, steps 12 and 18 h, analyses every 6 h) ingested for Arbatax, made once per build
// (shared_folder.hpp). Used by test_cli_verify.cpp and by the report's verification test.

#include "tests/support/cli.hpp"
#include "tests/support/shared_folder.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace bdisp::test {

/// The shared folder holding archive/ and cat.sqlite (read only: copy cat.sqlite before use).
inline std::filesystem::path verify_archive() {
    namespace fs = std::filesystem;
    auto q = [](const fs::path& p) { return "'" + p.string() + "'"; };
    const std::string synth =
        " --days 14 --start 2007-01-01 --run-hours 0,12 --steps-h 12,18 --bbox-deg 40.5/9.2/39.5/10.2 "
        "--grid-step-deg 0.5";
    const std::string ingest = " --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress ";
    return shared_folder("cli-verify", synth + ingest, [&](const fs::path& dir) {
        const auto r = run_bdisp("synth --out " + q(dir / "archive") + synth);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        const auto i = run_bdisp("ingest --db " + q(dir / "cat.sqlite") + ingest + q(dir / "archive"));
        EXPECT_EQ(i.exit_code, 0) << i.err;
        return r.exit_code == 0 && i.exit_code == 0;
    });
}

}  // namespace bdisp::test
