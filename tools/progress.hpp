#pragma once
// The one progress line of every long command (ingest, synth, stats, predict's decode, montecarlo,
// window, demo): shown on stderr when it is a terminal, or always with --progress, never with
// --no-progress; redrawn in place ("\r", erase to the end of the line) at most every 0.2 s, and
// ended with a newline, so that what a command says afterwards starts on a line of its own.

#include <CLI/CLI.hpp>

#include <chrono>
#include <mutex>
#include <string>

namespace bdisp::tools {

/// The --progress / --no-progress flags of a command.
class ProgressFlags {
public:
    /// Declares both flags (they exclude each other).
    void add_options(CLI::App& app);
    /// --progress, or a terminal on stderr without --no-progress.
    bool enabled() const;
    /// The flag that passes this choice on to a command run by another (demo): "--progress",
    /// "--no-progress", or "" for the default.
    std::string forwarded() const;

private:
    bool m_on = false;
    bool m_off = false;
};

/// A line "bdisp CMD: TEXT" on stderr, redrawn in place. Thread-safe: callbacks from worker threads
/// may update it. While one exists, Command::say erases it before its line (print_line), so that
/// notes never land at the end of a progress line; the next update draws it again below them.
class ProgressLine {
public:
    ProgressLine(std::string command, bool enabled);
    ~ProgressLine();
    ProgressLine(const ProgressLine&) = delete;
    ProgressLine& operator=(const ProgressLine&) = delete;

    bool enabled() const noexcept { return m_enabled; }
    /// Draws `text` unless the line was drawn less than 0.2 s ago; `last` (the final count) is
    /// always drawn.
    void update(const std::string& text, bool last = false);
    /// "done of total UNIT" with the percentage; the last when done == total.
    void count(long done, long total, const std::string& unit);
    /// Ends a drawn line with a newline (the final state stays visible); the next update starts a new line.
    void finish();
    /// Erases a drawn line (before a note on stderr); the next update draws it again.
    void clear();
    /// Writes `text` and a newline on stderr, first erasing the progress line of the process if one
    /// is drawn (the latest ProgressLine alive; none: just writes).
    static void print_line(const std::string& text);

private:
    void erase_locked();
    ProgressLine* m_previous = nullptr;  ///< the line that was current before this one
    std::string m_command;
    bool m_enabled;
    bool m_drawn = false;
    std::chrono::steady_clock::time_point m_last_draw;
    std::mutex m_mutex;
};

}  // namespace bdisp::tools
