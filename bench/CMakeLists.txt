find_package(benchmark REQUIRED)

# bench/ headers (grib_floor.hpp) and the test helpers some benchmarks share.
add_library(bdisp_bench_support INTERFACE)
bdisp_folder_headers(bdisp_bench_support bench)
target_link_libraries(bdisp_bench_support INTERFACE bdisp_test_support)

# bdisp_add_bench(NAME source... LIBS lib...)
function(bdisp_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark bdisp_options bdisp_bench_support)
endfunction()

bdisp_add_bench(bench_dispersion SOURCES bench_dispersion.cpp LIBS bdisp::model)

bdisp_add_bench(bench_decode SOURCES bench_decode.cpp LIBS bdisp::ingest)
bdisp_add_bench(bench_ascent SOURCES bench_ascent.cpp LIBS bdisp::forecast)
target_compile_definitions(bench_ascent PRIVATE BDISP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BDISP_REALDATA_DIR="${PROJECT_SOURCE_DIR}/../shared/realdata")

# Stats over 10 years of generated pairs: a plain executable (seconds and peak memory), not a
# Google Benchmark loop, since one run is the measurement.
add_executable(bench_stats bench_stats.cpp)
target_link_libraries(bench_stats PRIVATE bdisp::stats bdisp::model bdisp_options bdisp_bench_support)

bdisp_add_bench(bench_ingest SOURCES bench_ingest.cpp LIBS bdisp::ingest)
target_compile_definitions(bench_ingest PRIVATE BDISP_BINARY="$<TARGET_FILE:bdisp>")
add_dependencies(bench_ingest bdisp)

bdisp_add_bench(bench_montecarlo SOURCES bench_montecarlo.cpp LIBS bdisp::model)
target_compile_definitions(bench_montecarlo PRIVATE BDISP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

bdisp_add_bench(bench_lincov SOURCES bench_lincov.cpp LIBS bdisp::model)
target_compile_definitions(bench_lincov PRIVATE BDISP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
