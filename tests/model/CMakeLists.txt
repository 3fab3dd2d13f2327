bdisp_add_test(test_model_numerics SOURCES test_standard_atmosphere.cpp test_exponential_process.cpp test_error_propagation.cpp test_trajectory_csv.cpp test_error_draw.cpp test_verification.cpp LIBS bdisp::model)
target_include_directories(test_model_numerics PRIVATE ${PROJECT_SOURCE_DIR})
bdisp_add_test(test_model_ascent
  SOURCES test_balloon.cpp test_hostile_inputs.cpp test_atmosphere_field.cpp test_sensitivity.cpp test_ascent.cpp test_sensitivity_along_ascent.cpp test_monte_carlo.cpp
  LIBS bdisp::model nlohmann_json::nlohmann_json)
bdisp_add_test(test_model_forecast
  SOURCES test_area_field.cpp test_forecast_lattice_set.cpp ${PROJECT_SOURCE_DIR}/tests/cli/archive.cpp
          ${PROJECT_SOURCE_DIR}/tests/ingest/fixtures.cpp
  LIBS bdisp::model_forecast)
target_include_directories(test_model_forecast PRIVATE ${PROJECT_SOURCE_DIR})
bdisp_add_test(test_model_lincov SOURCES test_lincov.cpp LIBS bdisp::model)
bdisp_add_test(test_model_planning SOURCES test_planning.cpp LIBS bdisp::model)
