add_library(bdisp_core
  datetime.cpp
  antimeridian.cpp
)
add_library(bdisp::core ALIAS bdisp_core)
target_include_directories(bdisp_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(bdisp_core PUBLIC bdisp_options fmt::fmt)
