bdisp_add_test(test_synth SOURCES test_synth_archive.cpp test_synth_weather.cpp test_correlated_errors.cpp LIBS bdisp::synth eccodes)
add_dependencies(test_synth bdisp)
