# The physics and the dispersion: knows no GRIB and no catalog (only bdisp::core).
add_library(bdisp_model
  standard_atmosphere.cpp
  error_propagation.cpp
  ellipse.cpp
  trajectory_csv.cpp
  error_draw.cpp
  dispersion.cpp
  monte_carlo.cpp
  lincov.cpp
  gas_mass_mixture.cpp
  atmosphere_field.cpp
  balloon.cpp
  sun.cpp
  ascent_simulator.cpp
  sensitivity.cpp
  profile_csv.cpp
  verification.cpp
  hindcast.cpp
  profile_extension.cpp
  gaussian_polygon.cpp
  target_area.cpp
  float_phase.cpp
  float_drift.cpp
  float_monte_carlo.cpp
  float_dispersion.cpp
)
add_library(bdisp::model ALIAS bdisp_model)
bdisp_folder_headers(bdisp_model model)
find_package(Boost 1.74 REQUIRED)
target_link_libraries(bdisp_model PUBLIC bdisp::core Eigen3::Eigen PRIVATE Boost::headers nlohmann_json::nlohmann_json)
