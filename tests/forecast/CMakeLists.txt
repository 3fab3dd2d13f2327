bdisp_add_test(test_forecast SOURCES test_area_field.cpp LIBS bdisp::forecast)
