#pragma once
// The shape of every bdisp subcommand (osmium-tool's Command): options are declared in the
// constructor with their units and ranges, setup() parses and validates without any I/O (so it is
// unit-testable), run() does the work and returns the exit code.

#include <fmt/core.h>
#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

namespace bdisp::pipeline {
class Peers;
}

namespace bdisp::tools {

class Command {
public:
    Command(std::string name, std::string synopsis);
    virtual ~Command() = default;
    Command(const Command&) = delete;
    Command& operator=(const Command&) = delete;

    const std::string& name() const noexcept { return m_name; }
    const std::string& synopsis() const noexcept { return m_synopsis; }

    /// Parses the arguments after the command name and validates them; no I/O. Throws UsageError.
    /// Returns false when --help was asked for (the caller prints help()).
    bool setup(const std::vector<std::string>& args);

    /// The full --help text, with the exit codes.
    std::string help() const;

    /// Does the work: 0 success, 1 when something was left out or failed. Throws bdisp::Error.
    virtual int run() = 0;

    /// The processes of an MPI run (bdisp started by mpirun: tools/mpi_peers.hpp), set by main
    /// before run(); null for a run of one process.
    void set_peers(pipeline::Peers* peers) noexcept { m_peers = peers; }

    /// The parsed options (for tests that check every command's --help, e.g. that it shows every default).
    const CLI::App& app() const noexcept { return m_app; }

protected:
    /// Checks that need more than one option at a time; throws UsageError.
    virtual void validate() {}

    /// One line on stderr, "bdisp NAME: TEXT": every note, warning and summary a command prints
    /// starts the same way as its errors (tools/main.cpp).
    void say(const std::string& text) const;
    template <typename... Args>
    void say(fmt::format_string<Args...> format, Args&&... args) const {
        say(fmt::format(format, std::forward<Args>(args)...));
    }

    /// See set_peers.
    pipeline::Peers* peers() const noexcept { return m_peers; }

    CLI::App m_app;

private:
    pipeline::Peers* m_peers = nullptr;
    std::string m_name;
    std::string m_synopsis;
};

/// Every command, in the order `bdisp help` lists them.
std::vector<std::unique_ptr<Command>> make_commands();

}  // namespace bdisp::tools
