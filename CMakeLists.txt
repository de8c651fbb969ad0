cmake_minimum_required(VERSION 3.25)
project(sandshot VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(SANDSHOT_WERROR "Treat warnings as errors (CI)" OFF)
option(SANDSHOT_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(SANDSHOT_BUILD_TESTS "Build the tests" ON)
option(SANDSHOT_BUILD_BENCH "Build the benchmarks" ON)

find_package(MPI REQUIRED COMPONENTS C CXX)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "Sandshot needs parallel HDF5 (Debian: libhdf5-openmpi-dev); found a serial HDF5 at ${HDF5_INCLUDE_DIRS}")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(METIS REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # Debian nlohmann-json3-dev: the JSON writer (io/json.hpp)
find_package(Boost 1.74 REQUIRED)  # Debian libboost-math-dev (header-only): the distributions of diagnose/stats.cpp
find_package(hwy REQUIRED)  # Google Highway (Debian libhwy-dev): the SIMD contact kernel, dispatched at run time

include(SandshotWarnings)

# One library per module, on the floors of ARCHITECTURE.md, and the executable (src/CMakeLists.txt).
add_subdirectory(src)

if(SANDSHOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SANDSHOT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
