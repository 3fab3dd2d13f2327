#include "tools/options.hpp"

#include "core/error.hpp"
#include "model/gas_mass_mixture.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace bdisp::tools {

CLI::Validator number_range(double lo, double hi) {
    return CLI::Validator(
        [lo, hi](std::string& text) -> std::string {
            double v = 0.0;
            std::size_t used = 0;
            try {
                v = std::stod(text, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (used == 0 || used != text.size()) return fmt::format("'{}' is not a number", text);
            if (!(v >= lo && v <= hi)) return fmt::format("{} is outside [{}, {}]", text, lo, hi);
            return {};
        },
        fmt::format("in [{} - {}]", lo, hi), "number_range");
}

CLI::Validator open_number_range(double lo, double hi) {
    return CLI::Validator(
        [lo, hi](std::string& text) -> std::string {
            std::string closed = number_range(lo, hi)(text);
            if (!closed.empty())
                return closed.find("is outside") != std::string::npos
                           ? fmt::format("{} is outside ({}, {})", text, lo, hi)
                           : closed;
            const double v = std::stod(text);
            if (!(v > lo && v < hi)) return fmt::format("{} is outside ({}, {})", text, lo, hi);
            return {};
        },
        fmt::format("in ({} - {})", lo, hi), "open_number_range");
}

void check_stats_flags(const stats::StatsOptions& options) {
    const auto p = options.problem();
    if (!p) return;
    // The member each flag sets (tools/cmd_stats.cpp, tools/cmd_verify.cpp).
    static const std::pair<const char*, const char*> flags[] = {{"dz_m", "--dz-m"},
                                                                {"zmin_m", "--zmin-m"},
                                                                {"zmax_m", "--zmax-m"},
                                                                {"max_lag_m", "--max-lag-m"},
                                                                {"coverage_tolerance_m", "--coverage-tolerance-m"},
                                                                {"block_days", "--block-days"},
                                                                {"n_bootstrap", "--bootstrap"},
                                                                {"levels_estimator", "--estimator"},
                                                                {"min_pairs", "--min-pairs"}};
    for (const auto& [member, flag] : flags)
        if (p->member == member) throw UsageError(flag + std::string(p->what.front() == ':' ? "" : " ") + p->what);
    throw UsageError(fmt::format("the statistics option {} {}", p->member, p->what));
}

UtcSeconds parse_time_flag(const std::string& text, const std::string& flag) {
    try {
        return parse_iso8601(text, flag);
    } catch (const DataError& e) {
        throw UsageError(e.what());
    }
}

std::vector<double> parse_number_list(const std::string& text, const std::string& flag, double lo, double hi,
                                      const std::string& what, bool whole_numbers) {
    std::vector<double> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        try {
            std::size_t used = 0;
            const double v = std::stod(item, &used);
            if (used != item.size() || !(v >= lo && v <= hi) || (whole_numbers && v != std::floor(v)))
                throw std::invalid_argument(item);
            out.push_back(v);
        } catch (const std::exception&) {
            throw UsageError(fmt::format("{}: '{}' is not {} in {}..{}", flag, item, what, lo, hi));
        }
    }
    if (out.empty()) throw UsageError(fmt::format("{} needs at least one value", flag));
    return out;
}

std::vector<long> parse_integer_list(const std::string& text, const std::string& flag, long lo, long hi,
                                     const std::string& what) {
    std::vector<long> out;
    for (double v : parse_number_list(text, flag, static_cast<double>(lo), static_cast<double>(hi), what, true))
        out.push_back(static_cast<long>(v));
    return out;
}

void add_gas_mass_nodes_option(CLI::App& app, int& nodes, int& covariance_nodes) {
    app.add_option("--gas-mass-nodes", nodes,
                   "with --method lincov: balloons re-flown for the gas-mass mixture, whose ellipse holds P with the "
                   "gas-mass error taken exactly (interpolated between them; at least 3 are flown; 0: none)")
        ->check(number_range(0, 64))
        ->capture_default_str();
    app.add_option("--gas-mass-covariance-nodes", covariance_nodes,
                   "of the --gas-mass-nodes, those that propagate LinCov of the atmospheric errors (nested among them, "
                   "e.g. 3, 5 or 9 of 9 or 17, else the largest count below that is; the others fly the plain ascent "
                   "and take the covariance interpolated between these); 0: every node")
        ->check(number_range(0, 64))
        ->capture_default_str();
}

void check_gas_mass_nodes(int nodes, int covariance_nodes) {
    if (nodes == 0) return;  // no mixture
    try {
        (void)model::gas_mass_covariance_count(std::max(nodes, 3), covariance_nodes);
    } catch (const DataError& e) {
        throw UsageError(fmt::format("--gas-mass-covariance-nodes {} with --gas-mass-nodes {}: {}", covariance_nodes,
                                     nodes, e.what()));
    }
}

CLI::Option* add_summary_format_option(CLI::App& app, std::string& format, const std::string& file) {
    return app
        .add_option("--format", format, "summary on stdout: table, or json (one object with the keys of " + file + ")")
        ->check(CLI::IsMember({"table", "json"}))
        ->capture_default_str();
}

}  // namespace bdisp::tools
