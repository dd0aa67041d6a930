cmake_minimum_required(VERSION 3.22)
project(metaroom VERSION 0.1.0 LANGUAGES C CXX)  # C: idlc emits .c files

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type (Release when none is given)" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(METAROOM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(METAROOM_BUILD_BENCH "Build the benchmarks" ON)
option(METAROOM_CCACHE "Compile through ccache when it is installed" ON)

# ccache with the source tree as its base directory: paths below it are hashed relative, so
# several checkouts of the repository (git worktrees) share one another's objects.
find_program(METAROOM_CCACHE_PROGRAM ccache)
if(METAROOM_CCACHE AND METAROOM_CCACHE_PROGRAM)
  foreach(lang C CXX)
    set(CMAKE_${lang}_COMPILER_LAUNCHER
        "${CMAKE_COMMAND};-E;env;CCACHE_BASEDIR=${CMAKE_SOURCE_DIR};${METAROOM_CCACHE_PROGRAM}")
  endforeach()
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(MetaroomWarnings)

# Third-party packages: Debian 12 only (scripts/deps installs them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search filters io features
             sample_consensus segmentation registration)
find_package(SQLite3 REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(storage)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(client)

if(METAROOM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(METAROOM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
