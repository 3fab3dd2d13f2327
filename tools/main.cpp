// bdisp: one executable, many subcommands. The only place that catches errors and maps them to
// exit codes: 0 success, 1 runtime/data error, 2 bad usage. Under mpirun (tools/mpi_session.hpp)
// only rank 0 prints; an error on any rank ends every rank with the exit code and its sentence.

#include "core/allocator.hpp"
#include "core/error.hpp"
#include "forecast/forecast_profiles.hpp"
#include "ingest/isolated_decoder.hpp"
#include "tools/command.hpp"
#include "tools/mpi_session.hpp"

#include <fmt/core.h>

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace {

void print_overview(const std::vector<std::unique_ptr<bdisp::tools::Command>>& commands) {
    fmt::print(
        "bdisp {}: forecast-error statistics and ascent dispersion for stratospheric balloons\n\n"
        "Usage: bdisp COMMAND [OPTIONS]\n       bdisp COMMAND --help\n\nCommands:\n",
        BDISP_VERSION);
    for (const auto& c : commands) fmt::print("  {:<12} {}\n", c->name(), c->synopsis());
    fmt::print("\nExit status: 0 success, 1 runtime or data error, 2 bad usage.\n");
}

}  // namespace

int main(int argc, char** argv) {
    // Under `ulimit -f` a write past the limit would kill bdisp by SIGXFSZ with no word; ignored,
    // the write fails with EFBIG and the command reports it, naming the file (SQLite, ofstream).
    std::signal(SIGXFSZ, SIG_IGN);
    bdisp::tune_allocator();
    // Not a user command: the supervised decoding process that ingest and the --forecast commands
    // start (ingest/isolated_decoder.hpp): the site decode, and the forecast lattice decode. Before
    // the commands are made (CLI11 parsers of every command, ~3 ms of CPU: perf), which it never uses.
    if (argc == 2 && std::string(argv[1]) == "decode-worker")
        return bdisp::ingest::run_decode_worker(
            3, {{bdisp::forecast::lattice_decode_request, bdisp::forecast::lattice_decode_handler()}});
    auto commands = bdisp::tools::make_commands();
    if (argc < 2) {
        print_overview(commands);
        return 2;
    }
    const std::string name = argv[1];
    if (name == "help" || name == "--help" || name == "-h") {
        if (argc >= 3) {
            for (const auto& c : commands)
                if (c->name() == argv[2]) {
                    fmt::print("{}", c->help());
                    return 0;
                }
            fmt::print(stderr, "bdisp: '{}' is not a command. Try 'bdisp help'.\n", argv[2]);
            return 2;
        }
        print_overview(commands);
        return 0;
    }
    if (name == "--version") {
        fmt::print("bdisp {}\n", BDISP_VERSION);
        return 0;
    }
    bdisp::tools::Command* command = nullptr;
    for (const auto& c : commands)
        if (c->name() == name) command = c.get();
    if (command == nullptr) {
        fmt::print(stderr, "bdisp: '{}' is not a command. Try 'bdisp help'.\n", name);
        return 2;
    }
    std::optional<bdisp::tools::MpiSession> mpi;
    try {
        mpi.emplace(argc, argv);
    } catch (const bdisp::Error& e) {
        fmt::print(stderr, "bdisp {}: {}\n", name, e.what());
        return 1;
    }
    // Ranks other than 0 say nothing but their fatal error (on a copy of stderr).
    std::FILE* err = stderr;
    if (mpi->rank() != 0) {
        const int saved = ::dup(STDERR_FILENO);
        if (std::FILE* f = saved >= 0 ? ::fdopen(saved, "w") : nullptr) err = f;
        const int null = ::open("/dev/null", O_WRONLY);
        if (null >= 0) {
            ::dup2(null, STDOUT_FILENO);
            ::dup2(null, STDERR_FILENO);
            ::close(null);
        }
    }
    command->set_peers(mpi->peers());
    auto fail = [&](int code, const std::string& text) {
        if (mpi->size() > 1 && mpi->rank() != 0) {
            // The same error on rank 0 (most are: every rank reads the same inputs) is said by it,
            // which ends this rank before it speaks.
            std::this_thread::sleep_for(std::chrono::milliseconds(500));
        }
        fmt::print(err, "{}", text);
        std::fflush(err);
        if (mpi->size() > 1) mpi->abort(code);
        return code;
    };
    try {
        if (!command->setup(std::vector<std::string>(argv + 2, argv + argc))) {
            if (mpi->rank() == 0) fmt::print("{}", command->help());
            return 0;
        }
        return command->run();
    } catch (const bdisp::UsageError& e) {
        return fail(2, fmt::format("bdisp {}: {}\nTry 'bdisp {} --help'.\n", name, e.what(), name));
    } catch (const bdisp::Error& e) {
        return fail(1, fmt::format("bdisp {}: {}\n", name, e.what()));
    } catch (const std::exception& e) {
        return fail(1, fmt::format("bdisp {}: internal error: {}\n", name, e.what()));
    }
}
