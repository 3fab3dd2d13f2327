bdisp_add_test(test_forecast
  SOURCES test_area_field.cpp test_forecast_lattice_set.cpp ${PROJECT_SOURCE_DIR}/tests/cli/archive.cpp
          ${PROJECT_SOURCE_DIR}/tests/ingest/fixtures.cpp
  LIBS bdisp::forecast)
