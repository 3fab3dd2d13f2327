bdisp_add_test(test_cli SOURCES test_cli_synth.cpp test_cli_disperse.cpp test_cli_montecarlo.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli bdisp)
# The KML that predict writes is read back with libxml2.
find_package(LibXml2 REQUIRED)
bdisp_add_test(test_cli_predict SOURCES test_predict.cpp LIBS bdisp::report bdisp::ingest LibXml2::LibXml2)
add_dependencies(test_cli_predict bdisp)
bdisp_add_test(test_cli_ingest
  SOURCES test_cli_ingest.cpp test_cli_sites.cpp archive.cpp ${PROJECT_SOURCE_DIR}/tests/ingest/fixtures.cpp
  LIBS bdisp::db bdisp::ingest nlohmann_json::nlohmann_json)
add_dependencies(test_cli_ingest bdisp)
bdisp_add_test(test_cli_json SOURCES test_cli_json_summaries.cpp LIBS bdisp::db nlohmann_json::nlohmann_json)
add_dependencies(test_cli_json bdisp)
bdisp_add_test(test_cli_stats SOURCES test_cli_stats.cpp LIBS bdisp::db nlohmann_json::nlohmann_json)
add_dependencies(test_cli_stats bdisp)
# The 180-day end-to-end test alone, labelled slow.
bdisp_add_test(test_cli_stats_slow SOURCES test_cli_stats.cpp LIBS bdisp::db nlohmann_json::nlohmann_json
  LABELS slow FILTER "CliStatsEndToEnd.*")
target_compile_definitions(test_cli_stats_slow PRIVATE BDISP_SLOW_TESTS=1)
add_dependencies(test_cli_stats_slow bdisp)
bdisp_add_test(test_cli_demo SOURCES test_cli_demo.cpp LIBS bdisp::core nlohmann_json::nlohmann_json LABELS slow)
add_dependencies(test_cli_demo bdisp example_dispersion)
bdisp_add_test(test_cli_hostile SOURCES test_cli_hostile.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli_hostile bdisp)
bdisp_add_test(test_cli_verify SOURCES test_cli_verify.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli_verify bdisp)
# The hindcast acceptance (docs/verification.md) on a 182-day archive, built once by the fixture verify182 (slow).
add_executable(test_cli_verify_slow test_cli_verify_slow.cpp)
target_link_libraries(test_cli_verify_slow PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main bdisp_options
  bdisp_test_support)
target_compile_definitions(test_cli_verify_slow PRIVATE
  BDISP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BDISP_REALDATA_DIR="${PROJECT_SOURCE_DIR}/../shared/realdata"
  BDISP_BINARY="$<TARGET_FILE:bdisp>"
  BDISP_VERIFY_DATA_DIR="${CMAKE_CURRENT_BINARY_DIR}/verify182")
add_dependencies(test_cli_verify_slow bdisp)
add_test(NAME verify182.archive COMMAND test_cli_verify_slow --gtest_filter=VerifyArchive.*)
set_tests_properties(verify182.archive PROPERTIES FIXTURES_SETUP verify182 LABELS slow TIMEOUT 1800)
add_test(NAME verify182.temporal COMMAND test_cli_verify_slow --gtest_filter=VerifyTemporal.*)
set_tests_properties(verify182.temporal PROPERTIES FIXTURES_REQUIRED verify182 LABELS slow TIMEOUT 600)
add_test(NAME verify182.coverage COMMAND test_cli_verify_slow --gtest_filter=VerifyAcceptance.*)
set_tests_properties(verify182.coverage PROPERTIES FIXTURES_REQUIRED verify182 LABELS slow TIMEOUT 1800)
# The HTML report in headless Chromium; the screenshot is read with libpng.
find_package(PNG REQUIRED)
bdisp_add_test(test_cli_report SOURCES test_cli_report.cpp test_cli_launch_site.cpp test_cli_sources.cpp test_cli_progress.cpp test_cli_area.cpp test_cli_fill_top.cpp LIBS nlohmann_json::nlohmann_json PNG::PNG)
add_dependencies(test_cli_report bdisp)
bdisp_add_test(test_cli_window SOURCES test_cli_window.cpp test_cli_window_maps.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli_window bdisp)
# Window's P(target) against montecarlo --target, 3 launches of 1000 runs (docs/planning.md), labelled slow.
bdisp_add_test(test_cli_window_slow SOURCES test_cli_window.cpp LIBS bdisp::core nlohmann_json::nlohmann_json
  LABELS slow FILTER "CliWindowAcceptance.*")
target_compile_definitions(test_cli_window_slow PRIVATE BDISP_SLOW_TESTS=1)
add_dependencies(test_cli_window_slow bdisp)
# Window's float rows against the Monte Carlo through float: one launch of 400 runs in the default suite; three
# launches of 6000 runs labelled slow (docs/planning.md, "Window against the Monte Carlo").
bdisp_add_test(test_cli_window_float_mc SOURCES test_cli_window_float_mc.cpp LIBS bdisp::core nlohmann_json::nlohmann_json)
add_dependencies(test_cli_window_float_mc bdisp)
bdisp_add_test(test_cli_window_float_mc_slow SOURCES test_cli_window_float_mc.cpp
  LIBS bdisp::core nlohmann_json::nlohmann_json LABELS slow)
target_compile_definitions(test_cli_window_float_mc_slow PRIVATE BDISP_SLOW_TESTS=1)
add_dependencies(test_cli_window_float_mc_slow bdisp)
# bdisp under mpirun (label mpi): skipped where mpirun is absent; ./run installs openmpi-bin.
bdisp_add_test(test_cli_mpi SOURCES test_cli_mpi.cpp archive.cpp ${PROJECT_SOURCE_DIR}/tests/ingest/fixtures.cpp
  LIBS bdisp::db bdisp::ingest LABELS mpi)
target_compile_definitions(test_cli_mpi PRIVATE BDISP_MPI_BUILT=$<BOOL:${BDISP_MPI}>)
add_dependencies(test_cli_mpi bdisp)
