bdisp_add_test(test_synth SOURCES test_synth_archive.cpp test_synth_weather.cpp test_correlated_errors.cpp LIBS bdisp::synth eccodes)
target_include_directories(test_synth PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(test_synth bdisp)
