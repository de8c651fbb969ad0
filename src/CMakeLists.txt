# One static library per module (ARCHITECTURE.md, "The module floors"). A module links only the modules on
# lower floors: PUBLIC where its headers include theirs, PRIVATE where only its sources do. So the
# link graph has the floors' order, and an upward call fails to link even where the include check
# (tests/scripts/check_layering.py) cannot see it. Sources are listed, not globbed.
function(sandshot_module name)
  add_library(sandshot_${name} STATIC ${ARGN})
  sandshot_set_warnings(sandshot_${name})
endfunction()

# Floor 0.
sandshot_module(core
  core/particles.cpp
  core/random.cpp
)
# Every module's headers lie under the one include/ root; core carries it and the project-wide
# settings to everything that links a module.
target_include_directories(sandshot_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(sandshot_core PUBLIC Eigen3::Eigen)
target_compile_definitions(sandshot_core PUBLIC SANDSHOT_VERSION="${PROJECT_VERSION}" ${HDF5_DEFINITIONS})
# sqrt and friends need not set errno: the compiler then emits the bare instruction, same result.
# No contraction of a * b + c into a fused multiply-add (GCC contracts by default wherever the target
# has FMA, intrinsics included): the scalar law and the SIMD kernel (src/contact/contact_batch.cpp, whose
# AVX2/AVX-512 targets have FMA) then round the same operations the same way and agree bitwise, and a
# build with -march=native gives the results of the portable one.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(sandshot_core PUBLIC -fno-math-errno -ffp-contract=off)
endif()

# Floor 1.
sandshot_module(contact
  contact/hertz_mindlin.cpp
  contact/contact_batch.cpp
  contact/restitution_map.cpp
)
target_link_libraries(sandshot_contact PUBLIC sandshot_core)
# Highway's foreach_target re-includes the kernel's own source by this path. Highway is used header-only
# (the kernel dispatches itself: see src/contact/contact_batch.cpp), so nothing links libhwy.so.
# Its headers are on the compiler's default path (Debian: /usr/include/hwy).
set_source_files_properties(contact/contact_batch.cpp PROPERTIES INCLUDE_DIRECTORIES ${PROJECT_SOURCE_DIR}/src)

sandshot_module(geometry
  geometry/walls.cpp
  geometry/stl.cpp
)
target_link_libraries(sandshot_geometry PUBLIC sandshot_core)

# Floor 2.
sandshot_module(neighbor
  neighbor/neighbor_list.cpp
)
target_link_libraries(sandshot_neighbor PUBLIC sandshot_contact sandshot_geometry sandshot_core)

# Floor 3: the MPI of the code.
sandshot_module(parallel
  parallel/decomposition.cpp
  parallel/comm.cpp
  parallel/partition.cpp
  parallel/errors.cpp
)
target_link_libraries(sandshot_parallel PUBLIC sandshot_neighbor sandshot_core MPI::MPI_CXX PRIVATE METIS::METIS)

# Floor 4.
sandshot_module(io
  io/checked_yaml.cpp
  io/config.cpp
  io/config_cases.cpp
  io/config_effects.cpp
  io/config_geometry.cpp
  io/config_particles.cpp
  io/json.cpp
  io/lammps_data.cpp
  io/thermo.cpp
  io/particle_io.cpp
  io/checkpoint.cpp
  io/snapshot.cpp
  io/run_folder.cpp
)
target_link_libraries(sandshot_io
  PUBLIC sandshot_neighbor sandshot_contact sandshot_geometry sandshot_core MPI::MPI_CXX nlohmann_json::nlohmann_json
  PRIVATE sandshot_parallel yaml-cpp ${HDF5_C_LIBRARIES})
target_include_directories(sandshot_io SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})

# Floor 5.
sandshot_module(effects
  effects/air_drag.cpp
  effects/darcy.cpp
)
target_link_libraries(sandshot_effects PUBLIC sandshot_io sandshot_core MPI::MPI_CXX PRIVATE sandshot_parallel)

# Floor 6.
sandshot_module(engine
  engine/simulation.cpp
  engine/timestep.cpp
  engine/generators.cpp
  engine/radius.cpp
  engine/invariants.cpp
)
target_link_libraries(sandshot_engine
  PUBLIC sandshot_parallel sandshot_io sandshot_neighbor sandshot_contact sandshot_geometry sandshot_core
  PRIVATE sandshot_effects)

# Floor 7.
sandshot_module(cases
  cases/case_hooks.cpp
  cases/sources.cpp
  cases/probes.cpp
  cases/filling.cpp
)
target_link_libraries(sandshot_cases PUBLIC sandshot_engine sandshot_io sandshot_core
                                     PRIVATE sandshot_effects sandshot_parallel)

# Floor 8: the driver, whose files are in engine/ for now (ARCHITECTURE.md).
sandshot_module(driver
  engine/run.cpp
)
target_link_libraries(sandshot_driver PUBLIC sandshot_engine PRIVATE sandshot_cases sandshot_io sandshot_parallel)

# Floor 9.
sandshot_module(diagnose
  diagnose/observations.cpp
  diagnose/stats.cpp
  diagnose/noise.cpp
  diagnose/surrogate.cpp
  diagnose/analysis.cpp
  diagnose/plan.cpp
  diagnose/study.cpp
  diagnose/report.cpp
  diagnose/diagnose.cpp
)
target_link_libraries(sandshot_diagnose PUBLIC sandshot_core MPI::MPI_CXX
                      PRIVATE sandshot_driver sandshot_cases sandshot_io sandshot_parallel yaml-cpp Boost::headers)
# diagnose renders its plots with cases/tools/plot_diagnosis.py from the source tree.
set_source_files_properties(diagnose/diagnose.cpp PROPERTIES COMPILE_DEFINITIONS SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Floor 10: the executable.
add_executable(sandshot app/main.cpp)
target_link_libraries(sandshot PRIVATE sandshot_diagnose sandshot_driver sandshot_io sandshot_parallel
                                       CLI11::CLI11 ${HDF5_C_LIBRARIES})
target_include_directories(sandshot SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
sandshot_set_warnings(sandshot)
# build/<preset>/sandshot, where README.md, the tests and the job scripts find it.
set_target_properties(sandshot PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
