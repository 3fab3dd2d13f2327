#pragma once
// Runs the real bdisp binary (BDISP_BINARY) through the shell and captures exit code, stdout and
// stderr, for CLI tests.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace bdisp::test {

struct CliResult {
    int exit_code = -1;
    std::string out;
    std::string err;
};

/// Removes the test's temporary directories when the test program ends (keeps them when
/// BDISP_KEEP_TEST_OUTPUT is set, for looking at what a test wrote).
struct TempDirRegistry {
    std::vector<std::filesystem::path> dirs;
    ~TempDirRegistry() {
        if (std::getenv("BDISP_KEEP_TEST_OUTPUT")) return;
        std::error_code ec;
        for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
};

/// A fresh empty directory under the system temp dir, unique per test; removed at exit.
inline std::filesystem::path temp_dir(const std::string& name) {
    static TempDirRegistry registry;
    // mkdtemp: unique across processes and runs, whatever ctest runs in parallel.
    std::string pattern = (std::filesystem::temp_directory_path() / ("bdisp-test-" + name + "-XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed for " + pattern);
    std::filesystem::path p(pattern);
    registry.dirs.push_back(p);
    return p;
}

/// Runs shell text `cmd` (another tool: sqlite3, grib_get) with stdin closed: its stdout and exit status.
inline CliResult run_shell(const std::string& cmd) {
    CliResult r;
    FILE* pipe = ::popen((cmd + " </dev/null").c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
    const int status = ::pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

/// Runs `bdisp ARGS` (ARGS is shell text) with stdin closed. `prefix` is shell text put before
/// the command ("ulimit -f 64; ", "setpriv --reuid=65534 ").
inline CliResult run_bdisp(const std::string& args, const std::string& prefix = {}) {
    const auto err_path = temp_dir("stderr") / "err.txt";
    CliResult r = run_shell("{ " + prefix + "'" + BDISP_BINARY + "' " + args + "; } 2>'" + err_path.string() + "'");
    std::ifstream in(err_path);
    std::stringstream ss;
    ss << in.rdbuf();
    r.err = ss.str();
    std::filesystem::remove_all(err_path.parent_path());
    return r;
}

/// The whole content of a file (empty when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// The realdata folder (../shared/realdata beside the repository), or BDISP_REALDATA if set.
inline std::filesystem::path realdata_dir() {
    if (const char* env = std::getenv("BDISP_REALDATA")) return env;
    return BDISP_REALDATA_DIR;
}

}  // namespace bdisp::test
