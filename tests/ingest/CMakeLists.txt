bdisp_add_test(test_ingest
  SOURCES fixtures.cpp test_grib_file.cpp test_grib_scan.cpp test_message_info.cpp test_site_interpolator.cpp
          test_hybrid_levels.cpp test_profile_assembler.cpp test_realdata.cpp test_synth_archive.cpp test_byte_floor.cpp
          test_header_templates.cpp
  LIBS bdisp::ingest)
