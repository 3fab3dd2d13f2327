# libFuzzer targets (clang only; BDISP_BUILD_FUZZ=ON compiles everything with
# -fsanitize=fuzzer-no-link,address,undefined). ./run fuzz builds them in build-fuzz/ and runs them.
add_executable(fuzz_grib fuzz_grib.cpp)
target_link_libraries(fuzz_grib PRIVATE bdisp::ingest bdisp_options)
target_link_options(fuzz_grib PRIVATE -fsanitize=fuzzer)
add_executable(fuzz_inputs fuzz_inputs.cpp)
target_link_libraries(fuzz_inputs PRIVATE bdisp::model bdisp_options)
target_link_options(fuzz_inputs PRIVATE -fsanitize=fuzzer)
# The byte-level reading alone (ingest/grib_scan, no ecCodes call): millions of executions.
add_executable(fuzz_scan fuzz_scan.cpp)
target_link_libraries(fuzz_scan PRIVATE bdisp::ingest bdisp_options)
target_link_options(fuzz_scan PRIVATE -fsanitize=fuzzer)
