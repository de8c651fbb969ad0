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

# One library that the executable, the tests and the benchmarks link. Sources are listed, not globbed.
add_library(sandshot_lib
  src/core/particles.cpp
  src/core/random.cpp
  src/contact/hertz_mindlin.cpp
  src/contact/contact_batch.cpp
  src/contact/restitution_map.cpp
  src/geometry/walls.cpp
  src/geometry/stl.cpp
  src/neighbor/neighbor_list.cpp
  src/parallel/decomposition.cpp
  src/parallel/comm.cpp
  src/parallel/partition.cpp
  src/parallel/errors.cpp
  src/io/config.cpp
  src/io/lammps_data.cpp
  src/io/thermo.cpp
  src/io/particle_io.cpp
  src/io/checkpoint.cpp
  src/io/snapshot.cpp
  src/io/run_folder.cpp
  src/io/json.cpp
  src/engine/run.cpp
  src/engine/simulation.cpp
  src/engine/timestep.cpp
  src/engine/generators.cpp
  src/engine/radius.cpp
  src/engine/invariants.cpp
  src/cases/case_hooks.cpp
  src/cases/sources.cpp
  src/cases/probes.cpp
  src/diagnose/observations.cpp
  src/diagnose/stats.cpp
  src/diagnose/noise.cpp
  src/diagnose/surrogate.cpp
  src/diagnose/analysis.cpp
  src/diagnose/plan.cpp
  src/diagnose/study.cpp
  src/diagnose/report.cpp
  src/diagnose/diagnose.cpp
  src/cases/filling.cpp
  src/effects/air_drag.cpp
  src/effects/darcy.cpp
)
target_include_directories(sandshot_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(sandshot_lib SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(sandshot_lib PUBLIC MPI::MPI_CXX Eigen3::Eigen yaml-cpp METIS::METIS fmt::fmt nlohmann_json::nlohmann_json Boost::headers ${HDF5_C_LIBRARIES})
target_compile_definitions(sandshot_lib PUBLIC SANDSHOT_VERSION="${PROJECT_VERSION}" ${HDF5_DEFINITIONS})
# diagnose renders its plots with cases/tools/plot_diagnosis.py from the source tree.
set_source_files_properties(src/diagnose/diagnose.cpp PROPERTIES COMPILE_DEFINITIONS SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
sandshot_set_warnings(sandshot_lib)
# sqrt and friends need not set errno: the compiler then emits the bare instruction, same result.
# No contraction of a * b + c into a fused multiply-add (GCC contracts by default wherever the target
# has FMA, intrinsics included): the scalar law and the SIMD kernel (src/contact/contact_batch.cpp, whose
# AVX2/AVX-512 targets have FMA) then round the same operations the same way and agree bitwise, and a
# build with -march=native gives the results of the portable one.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(sandshot_lib PUBLIC -fno-math-errno -ffp-contract=off)
endif()
# Highway's foreach_target re-includes the kernel's own source by this path. Highway is used header-only
# (the kernel dispatches itself: see src/contact/contact_batch.cpp), so nothing links libhwy.so.
# Its headers are on the compiler's default path (Debian: /usr/include/hwy).
set_source_files_properties(src/contact/contact_batch.cpp PROPERTIES INCLUDE_DIRECTORIES ${CMAKE_CURRENT_SOURCE_DIR}/src)

add_executable(sandshot src/app/main.cpp)
target_link_libraries(sandshot PRIVATE sandshot_lib CLI11::CLI11)
sandshot_set_warnings(sandshot)

if(SANDSHOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SANDSHOT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
