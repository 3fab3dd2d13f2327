#pragma once
// Parsing helpers shared by the commands' option validation.

#include "core/datetime.hpp"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace bdisp::tools {

/// Parses a comma-separated list of numbers in [lo, hi]; throws UsageError naming the flag, the
/// item and the range. `what` describes one item ("a whole number of hours").
std::vector<double> parse_number_list(const std::string& text, const std::string& flag, double lo, double hi,
                                      const std::string& what, bool whole_numbers = false);

/// The same, as whole numbers.
std::vector<long> parse_integer_list(const std::string& text, const std::string& flag, long lo, long hi,
                                     const std::string& what);

/// The check of a numeric flag in [lo, hi] (in place of CLI::Range, which calls "abc" out of
/// range): "'abc' is not a number", "95 is outside [-90, 90]"; NaN is outside every range.
CLI::Validator number_range(double lo, double hi);

/// --gas-mass-nodes (disperse, montecarlo): the Gauss-Hermite nodes of the gas-mass mixture, 0 to 64.
CLI::Option* add_gas_mass_nodes_option(CLI::App& app, int& nodes);

/// A time flag (ISO 8601 UTC, core/datetime.hpp): the instant, or UsageError naming `flag` and the
/// text. The one place where a bad date on the command line becomes a usage error (exit 2).
UtcSeconds parse_time_flag(const std::string& text, const std::string& flag);

}  // namespace bdisp::tools
