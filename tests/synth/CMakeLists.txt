bdisp_add_test(test_synth SOURCES test_synth_archive.cpp test_synth_weather.cpp LIBS bdisp::synth eccodes)
add_dependencies(test_synth bdisp)
