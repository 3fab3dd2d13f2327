# What every stage may use: errors, time, constants, geodesy, random numbers, the profile and
# field-value vocabulary (SiteProfile, ProfileKey, FieldValue) and the Gauss-Markov sampler.
add_library(bdisp_core
  datetime.cpp
  antimeridian.cpp
  exponential_process.cpp
  xxh64.cpp
)
add_library(bdisp::core ALIAS bdisp_core)
bdisp_folder_headers(bdisp_core core)
target_link_libraries(bdisp_core PUBLIC bdisp_options fmt::fmt)
