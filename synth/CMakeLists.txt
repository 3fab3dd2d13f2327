add_library(bdisp_synth
  synthetic_weather.cpp
  error_truth.cpp
  correlated_errors.cpp
  archive_writer.cpp
)
add_library(bdisp::synth ALIAS bdisp_synth)
bdisp_folder_headers(bdisp_synth synth)
target_link_libraries(bdisp_synth PUBLIC bdisp::core bdisp::model bdisp::ingest nlohmann_json::nlohmann_json Threads::Threads)
