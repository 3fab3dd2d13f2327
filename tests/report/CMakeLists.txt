bdisp_add_test(test_report SOURCES test_gnuplot.cpp test_geo_output.cpp LIBS bdisp::report)
