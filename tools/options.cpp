#include "tools/options.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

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

CLI::Option* add_gas_mass_nodes_option(CLI::App& app, int& nodes) {
    return app
        .add_option("--gas-mass-nodes", nodes,
                    "with --method lincov: Gauss-Hermite nodes of the gas-mass mixture, whose ellipse holds P with the "
                    "gas-mass error taken exactly (0: none)")
        ->check(number_range(0, 64))
        ->capture_default_str();
}

}  // namespace bdisp::tools
