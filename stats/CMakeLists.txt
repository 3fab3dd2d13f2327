add_library(bdisp_stats
  stats_options.cpp
  error_profile.cpp
  lag_products.cpp
  block_bootstrap.cpp
  error_accumulator.cpp
  exponential_fit.cpp
  lead_statistics.cpp
  temporal_correlation.cpp
)
add_library(bdisp::stats ALIAS bdisp_stats)
bdisp_folder_headers(bdisp_stats stats)
target_link_libraries(bdisp_stats PUBLIC bdisp::core Eigen3::Eigen PkgConfig::FFTW3)
