cmake_minimum_required(VERSION 3.25)
project(bdisp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(BDISP_WERROR "Treat warnings as errors" OFF)
option(BDISP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BDISP_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(BDISP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(BDISP_BUILD_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; ./run fuzz)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# One interface target carries the warning and sanitizer flags to every bdisp target.
add_library(bdisp_options INTERFACE)
target_compile_options(bdisp_options INTERFACE -Wall -Wextra -Wpedantic)
if(BDISP_WERROR)
  target_compile_options(bdisp_options INTERFACE -Werror)
  # GCC 12 at -O3 (the Release build of `./run bench`) reports -Wrestrict and -Wstringop-overflow
  # inside libstdc++'s inlined std::string and std::vector copies (ingest/grib_scan.cpp building a
  # byte vector, db/catalog_check.cpp concatenating strings) on paths that cannot run, e.g. GCC bug
  # 105329 (bogus -Wrestrict in std::string since GCC 12). They stay warnings in that build (printed,
  # not fatal), errors in every other.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(bdisp_options INTERFACE
      $<$<CONFIG:Release>:-Wno-error=restrict> $<$<CONFIG:Release>:-Wno-error=stringop-overflow>)
  endif()
endif()
if(BDISP_SANITIZE)
  target_compile_options(bdisp_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(bdisp_options INTERFACE -fsanitize=address,undefined)
  # GCC's manual: sanitizers raise the rate of false -Wmaybe-uninitialized warnings (seen in
  # libstdc++'s <regex> under -Werror); the warning stays on in every other build.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(bdisp_options INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
if(BDISP_BUILD_FUZZ)
  # Every library the fuzz targets link is instrumented for coverage and sanitized.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
target_compile_definitions(bdisp_options INTERFACE BDISP_VERSION="${PROJECT_VERSION}")

# Each folder's headers are reachable only through its own include directory,
# <build>/include/<folder>, which holds one symbolic link <folder> -> the source folder; the
# repository root is on no target's include path. A target therefore sees the headers of itself and
# of the targets it links (PUBLIC usage requirements, transitively), and an include of a stage that
# its CMakeLists.txt does not declare fails to compile ("fatal error: ingest/grib_file.hpp: No such
# file or directory"). Quoted includes are also searched beside the including file, but every
# include names its folder ("model/x.hpp"), so that finds nothing either.
function(bdisp_folder_headers target folder)
  set(dir ${PROJECT_BINARY_DIR}/include/${folder})
  if(NOT EXISTS ${dir}/${folder})
    file(MAKE_DIRECTORY ${dir})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${dir}/${folder} SYMBOLIC)
  endif()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${dir})
  else()
    target_include_directories(${target} PUBLIC ${dir})
  endif()
endfunction()

find_package(eccodes REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
# MPI for `mpirun -np N bdisp ingest|stats` (docs/cluster.md): on when found (Debian: libopenmpi-dev);
# OFF builds the serial bdisp, which works as it always did.
find_package(MPI QUIET COMPONENTS CXX)
option(BDISP_MPI "Build bdisp with MPI (mpirun -np N bdisp ingest/stats)" ${MPI_CXX_FOUND})
if(BDISP_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "BDISP_MPI=ON but no MPI was found (Debian: apt-get install libopenmpi-dev openmpi-bin)")
endif()
message(STATUS "bdisp: MPI ${BDISP_MPI}")

add_subdirectory(core)
add_subdirectory(model)
add_subdirectory(ingest)
add_subdirectory(forecast)
add_subdirectory(db)
add_subdirectory(pipeline)
add_subdirectory(stats)
add_subdirectory(synth)
add_subdirectory(report)
add_subdirectory(tools)
add_subdirectory(samples)

# The shared test helpers (tests/support, tests/db/temp_dir.hpp, ...): "tests/..." includes, and
# nothing else of the repository. Defined here, not in tests/, because the benchmarks use them too
# (bench/: bdisp_bench_support) and `./run bench` may build them with -DBDISP_BUILD_TESTS=OFF.
add_library(bdisp_test_support INTERFACE)
bdisp_folder_headers(bdisp_test_support tests)

if(BDISP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(BDISP_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(BDISP_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
