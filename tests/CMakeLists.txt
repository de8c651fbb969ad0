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

# Shell-level checks of .ci/* and jobscripts/*.sh (shellcheck and bash -n); see tests/scripts/.
add_test(NAME shell_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_shell.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(shell_scripts PROPERTIES LABELS unit)
