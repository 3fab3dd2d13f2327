add_library(bdisp_ingest
  grib_scan.cpp
  grib_file.cpp
  eccodes_log.cpp
  message_info.cpp
  site_interpolator.cpp
  grib_decoder.cpp
  isolated_decoder.cpp
  hybrid_levels.cpp
  profile_assembler.cpp
  grib_writer.cpp
)
add_library(bdisp::ingest ALIAS bdisp_ingest)
target_link_libraries(bdisp_ingest PUBLIC bdisp::core eccodes fmt::fmt)
