#include "tools/command.hpp"
#include "tools/progress.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>

namespace bdisp::tools {
namespace {

/// Throws UsageError for a number flag given NaN or an infinity and for an empty value.
void reject_non_finite_and_empty(const CLI::App& app) {
    // CLI::Range lets NaN through (every comparison with it is false), so `--lat nan` would reach
    // the command as a value; and an empty string is never a name, a path or a list.
    for (const CLI::Option* opt : app.get_options()) {
        if (opt->count() == 0) continue;
        const std::string type = opt->get_type_name();
        const bool numeric = type.rfind("FLOAT", 0) == 0;
        const std::string flag = opt->get_name();
        for (const std::string& value : opt->results()) {
            if (value.empty() && opt->get_expected_max() > 0)
                throw UsageError(fmt::format("{} needs a value, not an empty string", flag));
            if (numeric) {
                char* end = nullptr;
                const double x = std::strtod(value.c_str(), &end);
                if (end != value.c_str() && *end == '\0' && !std::isfinite(x))
                    throw UsageError(fmt::format("{} must be a finite number, not '{}'", flag, value));
            }
        }
    }
}

/// --help shows one long name per option: the current one. A flag renamed to carry its unit keeps
/// its old name as a second, unlisted name (`add_option("--dz-m,--dz", ...)`), so that scripts
/// written for the old name go on working.
class CurrentNameFormatter : public CLI::Formatter {
public:
    std::string make_option_name(const CLI::Option* opt, bool is_positional) const override {
        if (is_positional) return CLI::Formatter::make_option_name(opt, is_positional);
        std::string shorts;
        for (const std::string& s : opt->get_snames()) shorts += "-" + s + ",";
        return shorts + opt->get_name();
    }
};

}  // namespace

Command::Command(std::string name, std::string synopsis)
    : m_app(synopsis, "bdisp " + name), m_name(std::move(name)), m_synopsis(std::move(synopsis)) {
    m_app.footer(
        "EXIT STATUS\n  0  success\n  1  runtime or data error (a file that cannot be read, nothing to "
        "compute, something left out)\n  2  bad usage (unknown flag, value out of range)\n");
    auto formatter = std::make_shared<CurrentNameFormatter>();
    formatter->column_width(34);
    m_app.formatter(formatter);
}

bool Command::setup(const std::vector<std::string>& args) {
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    try {
        m_app.parse(reversed);
    } catch (const CLI::CallForHelp&) {
        return false;
    } catch (const CLI::CallForAllHelp&) {
        return false;
    } catch (const CLI::ParseError& e) {
        std::string msg = e.what();
        throw UsageError(msg);
    }
    reject_non_finite_and_empty(m_app);
    validate();
    return true;
}

std::string Command::help() const { return m_app.help(); }

void Command::say(const std::string& text) const {
    ProgressLine::print_line(fmt::format("bdisp {}: {}", m_name, text));
}

}  // namespace bdisp::tools
