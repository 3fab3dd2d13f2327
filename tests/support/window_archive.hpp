#pragma once
// The synth archive of the window tests (three days of 00/12 UTC runs with steps 6..30 h around Arbatax,
// written once per test binary) and the flags that fly the sample balloon on it with its true error models.

#include "tests/support/cli.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

namespace bdisp::test {

inline const std::filesystem::path& window_archive() {
    static const std::filesystem::path dir = [] {
        const std::filesystem::path d = temp_dir("cli-window-archive");
        const auto r = run_bdisp("synth --out '" + (d / "arch").string() +
                                 "' --start 2007-02-20 --days 3 --steps 6,12,18,24,30 --area 44/3/36/17 --grid-step 1");
        if (r.exit_code != 0) throw std::runtime_error("synth failed: " + r.err);
        return d / "arch";
    }();
    return dir;
}

/// --forecast, --balloon (the sample balloon) and --models (the archive's truth) for window_archive().
inline std::string window_archive_flags() {
    return "--forecast '" + (window_archive() / "fc").string() + "' --balloon '" + std::string(BDISP_SOURCE_DIR) +
           "/samples/balloon-dtft1.json' --models '" + (window_archive() / "truth.json").string() + "'";
}

}  // namespace bdisp::test
