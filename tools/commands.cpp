// The list of subcommands. Each cmd_<name>.hpp declares one factory.

#include "tools/cmd_check.hpp"
#include "tools/cmd_demo.hpp"
#include "tools/cmd_disperse.hpp"
#include "tools/cmd_ingest.hpp"
#include "tools/cmd_montecarlo.hpp"
#include "tools/cmd_plot.hpp"
#include "tools/cmd_predict.hpp"
#include "tools/cmd_profiles.hpp"
#include "tools/cmd_query.hpp"
#include "tools/cmd_report.hpp"
#include "tools/cmd_sources.hpp"
#include "tools/cmd_stats.hpp"
#include "tools/cmd_synth.hpp"
#include "tools/cmd_verify.hpp"
#include "tools/cmd_window.hpp"
#include "tools/command.hpp"

namespace bdisp::tools {

std::vector<std::unique_ptr<Command>> make_commands() {
    std::vector<std::unique_ptr<Command>> c;
    c.push_back(make_synth_command());
    c.push_back(make_ingest_command());
    c.push_back(make_profiles_command());
    c.push_back(make_check_command());
    c.push_back(make_sources_command());
    c.push_back(make_stats_command());
    c.push_back(make_query_command());
    c.push_back(make_plot_command());
    c.push_back(make_predict_command());
    c.push_back(make_disperse_command());
    c.push_back(make_montecarlo_command());
    c.push_back(make_verify_command());
    c.push_back(make_report_command());
    c.push_back(make_window_command());
    c.push_back(make_demo_command());

    return c;
}

}  // namespace bdisp::tools
