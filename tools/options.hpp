#pragma once
// Parsing helpers shared by the commands' option validation.

#include "core/datetime.hpp"
#include "core/error.hpp"
#include "stats/stats_options.hpp"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace bdisp::tools {

/// The range of every lead-time flag (--lead-h, --leads-h), hours: 0 to beyond the longest forecast
/// a catalog may hold (ECMWF's extended range reaches 46 days).
inline constexpr double max_lead_h = 10000.0;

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

/// The same for an open interval (lo, hi): a probability in (0, 1).
CLI::Validator open_number_range(double lo, double hi);

/// The statistics options as stats and verify take them: UsageError naming the flag of the first
/// option out of range (stats::StatsOptions::problem()).
void check_stats_flags(const stats::StatsOptions& options);

/// --gas-mass-nodes (disperse, montecarlo, window): the balloons re-flown for the gas-mass mixture, 0 to 64,
/// and --gas-mass-covariance-nodes: how many of them propagate LinCov (model::GasMassMixtureOptions).
void add_gas_mass_nodes_option(CLI::App& app, int& nodes, int& covariance_nodes);

/// UsageError naming both flags when --gas-mass-covariance-nodes does not fit --gas-mass-nodes
/// (model::gas_mass_covariance_count: a negative count).
void check_gas_mass_nodes(int nodes, int covariance_nodes);

/// --format table|json of a command whose summary scripts read (ingest, stats, disperse, montecarlo):
/// the table or lines it prints (the default), or one JSON object on stdout with the keys of what it
/// writes (`file`: "summary.json", "coverage.json", "the run summary stored in the catalog").
CLI::Option* add_summary_format_option(CLI::App& app, std::string& format, const std::string& file);

/// A time flag (ISO 8601 UTC, core/datetime.hpp): the instant, or UsageError naming `flag` and the
/// text. The one place where a bad date on the command line becomes a usage error (exit 2).
UtcSeconds parse_time_flag(const std::string& text, const std::string& flag);

}  // namespace bdisp::tools
