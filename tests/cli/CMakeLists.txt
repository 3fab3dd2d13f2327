bdisp_add_test(test_cli SOURCES test_cli_synth.cpp test_cli_disperse.cpp test_cli_montecarlo.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
target_include_directories(test_cli PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(test_cli bdisp)
bdisp_add_test(test_cli_predict SOURCES test_predict.cpp LIBS bdisp::model bdisp::ingest)
add_dependencies(test_cli_predict bdisp)
bdisp_add_test(test_cli_ingest
  SOURCES test_cli_ingest.cpp archive.cpp ${PROJECT_SOURCE_DIR}/tests/ingest/fixtures.cpp
  LIBS bdisp::db bdisp::ingest nlohmann_json::nlohmann_json)
add_dependencies(test_cli_ingest bdisp)
bdisp_add_test(test_cli_stats SOURCES test_cli_stats.cpp LIBS bdisp::db nlohmann_json::nlohmann_json)
target_include_directories(test_cli_stats PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(test_cli_stats bdisp)
# The 180-day end-to-end test alone, labelled slow.
bdisp_add_test(test_cli_stats_slow SOURCES test_cli_stats.cpp LIBS bdisp::db nlohmann_json::nlohmann_json
  LABELS slow FILTER "CliStatsEndToEnd.*")
target_include_directories(test_cli_stats_slow PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_cli_stats_slow PRIVATE BDISP_SLOW_TESTS=1)
add_dependencies(test_cli_stats_slow bdisp)
bdisp_add_test(test_cli_demo SOURCES test_cli_demo.cpp LIBS bdisp::core nlohmann_json::nlohmann_json LABELS slow)
target_include_directories(test_cli_demo PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(test_cli_demo bdisp example_dispersion)
# The HTML report in headless Chromium; the screenshot is read with libpng.
find_package(PNG REQUIRED)
bdisp_add_test(test_cli_report SOURCES test_cli_report.cpp test_cli_launch_site.cpp test_cli_sources.cpp LIBS nlohmann_json::nlohmann_json PNG::PNG)
target_include_directories(test_cli_report PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(test_cli_report bdisp)
