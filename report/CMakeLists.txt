# Output formats shared by the commands: figures (gnuplot), GeoJSON and KML, the HTML report.

# Leaflet from the npm registry at build time, inlined into the HTML report (which must open offline).
set(BDISP_LEAFLET_VERSION 1.9.4)
set(BDISP_WEB_DIR ${CMAKE_BINARY_DIR}/web)
set(LEAFLET_DIST ${BDISP_WEB_DIR}/node_modules/leaflet/dist)
set(LEAFLET_FILES leaflet.js leaflet.css images/layers.png images/layers-2x.png images/marker-icon.png
    images/marker-icon-2x.png images/marker-shadow.png)
find_program(BDISP_NPM npm)
if(NOT BDISP_NPM)
  message(FATAL_ERROR "npm is needed at build time to fetch Leaflet ${BDISP_LEAFLET_VERSION} for bdisp report "
                      "(Debian: apt-get install npm; ./run installs it)")
endif()
add_custom_command(OUTPUT ${LEAFLET_DIST}/leaflet.js ${LEAFLET_DIST}/leaflet.css
  COMMAND ${BDISP_NPM} install --no-audit --no-fund --no-save --loglevel=error --prefix ${BDISP_WEB_DIR}
          leaflet@${BDISP_LEAFLET_VERSION}
  COMMENT "npm: leaflet ${BDISP_LEAFLET_VERSION} for the HTML report"
  VERBATIM)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DDIST=${LEAFLET_DIST} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
          "-DFILES=${LEAFLET_FILES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/web/embed_assets.cmake
  DEPENDS ${LEAFLET_DIST}/leaflet.js ${LEAFLET_DIST}/leaflet.css ${CMAKE_CURRENT_SOURCE_DIR}/web/embed_assets.cmake
  COMMENT "embedding Leaflet into the report"
  VERBATIM)

# The offline coastlines: GSHHG (Debian's gmt-gshhg-low), netCDF-4 files read with libnetcdf, which
# coastline.cpp loads (dlopen by its soname) when it first reads one instead of linking it: linked,
# libnetcdf and the 37 libraries it pulls in cost every bdisp process ~20 ms of CPU at start (docs/ingest.md).
pkg_check_modules(NETCDF REQUIRED netcdf)
find_library(BDISP_NETCDF_LIBRARY NAMES netcdf HINTS ${NETCDF_LIBRARY_DIRS} REQUIRED)
get_filename_component(_bdisp_netcdf_real ${BDISP_NETCDF_LIBRARY} REALPATH)
get_filename_component(_bdisp_netcdf_name ${_bdisp_netcdf_real} NAME)
string(REGEX REPLACE "^(.*\\.so\\.[0-9]+).*$" "\\1" BDISP_NETCDF_SONAME ${_bdisp_netcdf_name})
set(BDISP_GSHHG_DIR /usr/share/gmt-gshhg CACHE PATH "folder of GSHHG's binned_GSHHS_?.nc (Debian: gmt-gshhg-low)")

add_library(bdisp_report
  gnuplot.cpp
  geo_output.cpp
  trajectory_writer.cpp
  dispersion_output.cpp
  coastline.cpp
  html_report.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
)
add_library(bdisp::report ALIAS bdisp_report)
bdisp_folder_headers(bdisp_report report)
target_link_libraries(bdisp_report PUBLIC bdisp::core bdisp::model nlohmann_json::nlohmann_json PRIVATE ${CMAKE_DL_LIBS})
target_include_directories(bdisp_report PRIVATE ${NETCDF_INCLUDE_DIRS})
target_compile_definitions(bdisp_report PRIVATE BDISP_GSHHG_DIR="${BDISP_GSHHG_DIR}" BDISP_LEAFLET_VERSION="${BDISP_LEAFLET_VERSION}"
  BDISP_NETCDF_SONAME="${BDISP_NETCDF_SONAME}")
