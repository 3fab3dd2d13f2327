include(GoogleTest)

# The shared test helpers (bdisp_test_support: "tests/..." includes) are defined in the top-level
# CMakeLists.txt, since the benchmarks use them without the tests.

# bdisp_add_test(NAME SOURCES source... LIBS lib... [LABELS label...]); label `slow`: left out of the
# sanitizer pass (./run sanitize runs ctest -LE slow).: one GoogleTest executable, its tests discovered by ctest.
# Tests run from the build directory; BDISP_SOURCE_DIR and BDISP_REALDATA_DIR say where inputs are.
function(bdisp_add_test name)
  cmake_parse_arguments(T "" "FILTER" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main bdisp_options bdisp_test_support)
  target_compile_definitions(${name} PRIVATE
    BDISP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BDISP_REALDATA_DIR="${PROJECT_SOURCE_DIR}/../shared/realdata"
    BDISP_BINARY="$<TARGET_FILE:bdisp>")
  if(T_FILTER)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${T_FILTER}" PROPERTIES TIMEOUT 900 LABELS "${T_LABELS}")
  elseif(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS "${T_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

add_subdirectory(core)
add_subdirectory(model)
add_subdirectory(ingest)
add_subdirectory(forecast)
add_subdirectory(db)
add_subdirectory(pipeline)
add_subdirectory(stats)
add_subdirectory(synth)
add_subdirectory(cli)
add_subdirectory(report)
add_subdirectory(tools)
