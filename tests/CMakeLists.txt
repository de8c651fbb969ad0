find_package(GTest REQUIRED)
include(GoogleTest)

# Tier 1: unit tests (laws, geometry, config; no MPI ranks beyond 1).
add_executable(sandshot_unit_tests
  unit/test_restitution_map.cpp
  unit/test_geometry.cpp
  unit/test_stl.cpp
  unit/test_config.cpp
  unit/test_lammps_data.cpp
  unit/test_contact_law.cpp
)
target_link_libraries(sandshot_unit_tests PRIVATE sandshot_lib GTest::gtest GTest::gtest_main)
sandshot_set_warnings(sandshot_unit_tests)
target_compile_definitions(sandshot_unit_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Shell-level checks of .ci/*, jobscripts/*.sh and bench/*/*.sh (shellcheck, bash -n); see tests/scripts/.
add_test(NAME shell_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_shell.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(shell_scripts PROPERTIES LABELS unit)

# Tier 3: physics against analytic solutions and published reference numbers (tests/physics).
add_executable(sandshot_physics_tests
  support/mpi_gtest_main.cpp
  physics/test_engine_smoke.cpp
  physics/test_chung_ooi.cpp
  physics/test_rolling_sliding.cpp
  physics/test_cohesion_energy.cpp
)
target_link_libraries(sandshot_physics_tests PRIVATE sandshot_lib GTest::gtest)
target_include_directories(sandshot_physics_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
sandshot_set_warnings(sandshot_physics_tests)
target_compile_definitions(sandshot_physics_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_physics_tests PROPERTIES LABELS physics DISCOVERY_TIMEOUT 60)

# Tier 2: MPI consistency (tests/mpi): the same cases at 1-4 ranks against a 1-rank reference, invariant
# checkers, neighbour lists against brute force. One executable, run under mpirun at each rank count.
add_executable(sandshot_mpi_tests
  support/mpi_gtest_main.cpp
  mpi/test_mpi_consistency.cpp
  mpi/test_mpi_boundaries.cpp
  mpi/test_mpi_conservation.cpp
  mpi/test_neighbor_bruteforce.cpp
)
target_link_libraries(sandshot_mpi_tests PRIVATE sandshot_lib GTest::gtest)
target_include_directories(sandshot_mpi_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support ${CMAKE_CURRENT_SOURCE_DIR}/mpi)
sandshot_set_warnings(sandshot_mpi_tests)
foreach(np 1 2 3 4)
  add_test(NAME mpi_tests_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe $<TARGET_FILE:sandshot_mpi_tests>)
  set_tests_properties(mpi_tests_np${np} PROPERTIES LABELS mpi TIMEOUT 300
                       ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endforeach()

# The command-line contract and bad-input messages (tests/cli/test_cli.sh).
add_test(NAME cli_contract COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_contract PROPERTIES LABELS unit ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
