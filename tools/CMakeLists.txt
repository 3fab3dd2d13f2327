# The commands as a library, so tests can call setup() without the process.
add_library(bdisp_tools
  command.cpp
  commands.cpp
  options.cpp
  cmd_synth.cpp
  cmd_ingest.cpp
  cmd_profiles.cpp
  cmd_check.cpp
  cmd_stats.cpp
  cmd_query.cpp
  cmd_plot.cpp
  cmd_disperse.cpp
  cmd_predict.cpp
  cmd_montecarlo.cpp
  cmd_verify.cpp
  cmd_report.cpp
  cmd_window.cpp
  cmd_sources.cpp
  atmosphere_source.cpp
  launch_site.cpp
  error_model_source.cpp
  cmd_demo.cpp
)
add_library(bdisp::tools ALIAS bdisp_tools)
target_link_libraries(bdisp_tools PUBLIC bdisp::core bdisp::synth bdisp::report bdisp::model bdisp::model_forecast CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(bdisp_tools PUBLIC bdisp::db bdisp::ingest)
target_link_libraries(bdisp_tools PUBLIC bdisp::stats)

add_executable(bdisp main.cpp)
target_link_libraries(bdisp PRIVATE bdisp::tools)
target_compile_definitions(bdisp_tools PRIVATE BDISP_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
