#include "tools/progress.hpp"

#include <fmt/core.h>

#include <unistd.h>

#include <cstdio>

namespace bdisp::tools {

void ProgressFlags::add_options(CLI::App& app) {
    auto* on = app.add_flag("--progress", m_on, "show progress on stderr (default: when stderr is a terminal)");
    auto* off = app.add_flag("--no-progress", m_off, "never show progress");
    on->excludes(off);
}

bool ProgressFlags::enabled() const { return m_on || (!m_off && ::isatty(STDERR_FILENO) == 1); }

std::string ProgressFlags::forwarded() const {
    if (m_on) return "--progress";
    if (m_off) return "--no-progress";
    return {};
}

namespace {

// The progress line say() erases: the latest one alive (lines nest: a command's decode inside it).
std::mutex current_mutex;
ProgressLine* current = nullptr;

}  // namespace

ProgressLine::ProgressLine(std::string command, bool enabled)
    : m_command(std::move(command)),
      m_enabled(enabled),
      m_last_draw(std::chrono::steady_clock::now() - std::chrono::seconds(1)) {
    const std::lock_guard<std::mutex> lock(current_mutex);
    m_previous = current;
    current = this;
}

ProgressLine::~ProgressLine() {
    finish();
    const std::lock_guard<std::mutex> lock(current_mutex);
    if (current == this) current = m_previous;
}

void ProgressLine::print_line(const std::string& text) {
    const std::lock_guard<std::mutex> lock(current_mutex);
    if (current) {
        const std::lock_guard<std::mutex> line_lock(current->m_mutex);
        current->erase_locked();
        fmt::print(stderr, "{}\n", text);
        return;
    }
    fmt::print(stderr, "{}\n", text);
}

void ProgressLine::erase_locked() {
    if (m_drawn) fmt::print(stderr, "\r\x1b[K");
    m_drawn = false;
}

void ProgressLine::update(const std::string& text, bool last) {
    if (!m_enabled) return;
    const std::lock_guard<std::mutex> lock(m_mutex);
    const auto now = std::chrono::steady_clock::now();
    if (!last && now - m_last_draw < std::chrono::milliseconds(200)) return;
    m_last_draw = now;
    fmt::print(stderr, "\r\x1b[Kbdisp {}: {}", m_command, text);
    std::fflush(stderr);
    m_drawn = true;
}

void ProgressLine::count(long done, long total, const std::string& unit) {
    const double pct = total > 0 ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0;
    update(fmt::format("{}/{} {} ({:.0f}%)", done, total, unit, pct), done >= total);
}

void ProgressLine::finish() {
    const std::lock_guard<std::mutex> lock(m_mutex);
    if (m_drawn) fmt::print(stderr, "\n");
    m_drawn = false;
}

void ProgressLine::clear() {
    const std::lock_guard<std::mutex> lock(m_mutex);
    erase_locked();
}

}  // namespace bdisp::tools
