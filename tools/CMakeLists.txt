# The commands as a library, so tests can call setup() without the process.
add_library(bdisp_tools
  command.cpp
  commands.cpp
  options.cpp
  progress.cpp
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
  site_list.cpp
  error_model_source.cpp
  cmd_demo.cpp
)
add_library(bdisp::tools ALIAS bdisp_tools)
bdisp_folder_headers(bdisp_tools tools)
target_link_libraries(bdisp_tools PUBLIC bdisp::core bdisp::synth bdisp::report bdisp::model bdisp::forecast CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(bdisp_tools PUBLIC bdisp::db bdisp::pipeline bdisp::ingest)
target_link_libraries(bdisp_tools PUBLIC bdisp::stats)

# MPI (BDISP_MPI) is linked into this small target and the executable only, not into the stages.
add_library(bdisp_cluster STATIC mpi_session.cpp)
target_link_libraries(bdisp_cluster PUBLIC bdisp::tools)
if(BDISP_MPI)
  target_link_libraries(bdisp_cluster PRIVATE MPI::MPI_CXX)
  # The C API only: OpenMPI's and MPICH's C++ bindings are deprecated and warn.
  target_compile_definitions(bdisp_cluster PRIVATE BDISP_WITH_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()

add_executable(bdisp main.cpp)
target_link_libraries(bdisp PRIVATE bdisp::tools bdisp_cluster)
target_compile_definitions(bdisp_tools PRIVATE BDISP_SAMPLES_DIR="${PROJECT_SOURCE_DIR}/samples")
