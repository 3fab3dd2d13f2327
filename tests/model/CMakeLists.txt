bdisp_add_test(test_model_numerics SOURCES test_standard_atmosphere.cpp test_error_propagation.cpp test_trajectory_csv.cpp test_error_draw.cpp test_verification.cpp LIBS bdisp::model)
bdisp_add_test(test_model_ascent
  SOURCES test_balloon.cpp test_hostile_inputs.cpp test_atmosphere_field.cpp test_sensitivity.cpp test_ascent.cpp test_sensitivity_along_ascent.cpp test_monte_carlo.cpp
  LIBS bdisp::model nlohmann_json::nlohmann_json)
bdisp_add_test(test_model_lincov SOURCES test_lincov.cpp test_gas_mass_mixture.cpp test_hindcast.cpp LIBS bdisp::model)
bdisp_add_test(test_model_planning SOURCES test_planning.cpp test_float_dispersion.cpp LIBS bdisp::model)
