find_package(GTest REQUIRED)
include(GoogleTest)

# Each test executable links the modules it includes (src/CMakeLists.txt; their lower floors come along).

# Tier 1: unit tests (laws, geometry, config; no MPI ranks beyond 1).
add_executable(sandshot_unit_tests
  unit/test_restitution_map.cpp
  unit/test_timestep.cpp
  unit/test_geometry.cpp
  unit/test_stl.cpp
  unit/test_config.cpp
  unit/test_input_files.cpp
  unit/test_lammps_data.cpp
  unit/test_contact_law.cpp
  unit/test_contact_batch.cpp
  unit/test_contact_slots.cpp
  unit/test_diagnose_analysis.cpp
  unit/test_diagnose_stats.cpp
  unit/test_filling_probes.cpp
  unit/test_effects.cpp
  unit/test_json.cpp
)
target_link_libraries(sandshot_unit_tests PRIVATE sandshot_diagnose sandshot_cases sandshot_effects sandshot_engine GTest::gtest GTest::gtest_main)
sandshot_set_warnings(sandshot_unit_tests)
target_compile_definitions(sandshot_unit_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Sources (tests/unit/test_sources.cpp, test_sieve.cpp): the slot inlet and radius distributions; small 1-rank
# simulations (MPI initialised by mpi_gtest_main, run without mpirun).
add_executable(sandshot_source_tests
  support/mpi_gtest_main.cpp
  unit/test_sources.cpp
  unit/test_sieve.cpp
)
target_link_libraries(sandshot_source_tests PRIVATE sandshot_cases sandshot_engine GTest::gtest)
target_include_directories(sandshot_source_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
sandshot_set_warnings(sandshot_source_tests)
target_compile_definitions(sandshot_source_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_source_tests PROPERTIES LABELS unit TIMEOUT 120 DISCOVERY_TIMEOUT 60)
# The same at 2 ranks (the blocked points are reduced over ranks; the counts must not change).
add_test(NAME source_tests_np2
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:sandshot_source_tests>)
set_tests_properties(source_tests_np2 PROPERTIES LABELS mpi TIMEOUT 300
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# Shell-level checks of .ci/*, jobscripts/*.sh and bench/*/*.sh (shellcheck, bash -n); see tests/scripts/.
add_test(NAME shell_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_shell.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(shell_scripts PROPERTIES LABELS unit)

# The module floors (ARCHITECTURE.md): no include of a module on the same or a higher floor, no MPI call
# outside parallel/, io/ and app/, no standard-library random stream outside core/random (tests/scripts/check_layering.py); layering_detects runs the check on a
# fixture that breaks each rule.
add_test(NAME layering COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layering.py ${PROJECT_SOURCE_DIR})
add_test(NAME layering_detects COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layering.py
         ${CMAKE_CURRENT_SOURCE_DIR}/scripts/layering_fixture)
set_tests_properties(layering PROPERTIES LABELS unit)
set_tests_properties(layering_detects PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "upward.cpp:3: core includes engine/.*direct_mpi.cpp:2: MPI_Allreduce in module engine.*own_random.cpp:3: std::mt19937_64: draw from core.*sideways.hpp:2: contact includes geometry/.*same floor.*\n4 files, 4 layering violations")

# The links of the Markdown documents (relative links and backticked repository paths) resolve
# (tests/scripts/check_doc_links.py); doc_links_detects runs it on a fixture with one broken link of each kind.
add_test(NAME doc_links COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_doc_links.py ${PROJECT_SOURCE_DIR})
add_test(NAME doc_links_detects COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_doc_links.py
         ${CMAKE_CURRENT_SOURCE_DIR}/scripts/doc_links_fixture)
set_tests_properties(doc_links PROPERTIES LABELS unit)
set_tests_properties(doc_links_detects PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "docs/README.md:3: link to missing.md: no such file\ndocs/README.md:3: `cases/no_such_tool.py`: no such file in the repository\n3 links checked, 2 broken")

# Tier 3: physics against analytic solutions and published reference numbers (tests/physics).
add_executable(sandshot_physics_tests
  support/mpi_gtest_main.cpp
  physics/test_engine_smoke.cpp
  physics/test_walls.cpp
  physics/test_chung_ooi.cpp
  physics/test_rolling_sliding.cpp
  physics/test_cohesion_energy.cpp
  physics/test_effects.cpp
  physics/test_darcy.cpp
  physics/test_contact_network.cpp
)
target_link_libraries(sandshot_physics_tests PRIVATE sandshot_diagnose sandshot_cases sandshot_effects sandshot_engine GTest::gtest)
target_include_directories(sandshot_physics_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
sandshot_set_warnings(sandshot_physics_tests)
target_compile_definitions(sandshot_physics_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_physics_tests PROPERTIES LABELS physics DISCOVERY_TIMEOUT 60)
# The liquid-bridge pair across two ranks: the bridged partner must reach the other rank as a ghost.
add_test(NAME physics_bridge_np2
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:sandshot_physics_tests>
                 --gtest_filter=LiquidBridge.Pair*:LiquidBridge.Nothing*)
set_tests_properties(physics_bridge_np2 PROPERTIES LABELS physics TIMEOUT 120
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The two-way gas with the grains spread over two ranks: the same field as on one.
add_test(NAME physics_darcy_np2
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:sandshot_physics_tests>
                 --gtest_filter=DarcyGas.TwoDimensional*)
set_tests_properties(physics_darcy_np2 PROPERTIES LABELS physics TIMEOUT 120
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# Tier 2: MPI consistency (tests/mpi): the same cases at 1-4 ranks against a 1-rank reference, invariant
# checkers, neighbour lists against brute force, filling probes across rank boundaries, the fields each
# communication verb carries (the field table's phases). One executable, run under mpirun at each rank count.
add_executable(sandshot_mpi_tests
  support/mpi_gtest_main.cpp
  mpi/test_mpi_consistency.cpp
  mpi/test_mpi_boundaries.cpp
  mpi/test_mpi_conservation.cpp
  mpi/test_neighbor_bruteforce.cpp
  mpi/test_mpi_filling.cpp
  mpi/test_mpi_contact_network.cpp
  mpi/test_field_phases.cpp
)
target_link_libraries(sandshot_mpi_tests PRIVATE sandshot_cases sandshot_engine sandshot_parallel GTest::gtest)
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

# Checkpoints and snapshots (tests/checkpoint): bitwise restart, round trip, refusals and broken files at
# 1 and 2 ranks; restarts across rank counts (2 -> 3, 3 -> 1, deterministic); signals and SIGKILL during
# a checkpoint write under a real mpirun; the XDMF time series against its .h5 files.
add_executable(sandshot_checkpoint_tests
  support/mpi_gtest_main.cpp
  checkpoint/test_checkpoint.cpp
)
target_link_libraries(sandshot_checkpoint_tests PRIVATE sandshot_engine sandshot_io ${HDF5_C_LIBRARIES} GTest::gtest)
# The tests open the files with HDF5 themselves.
target_include_directories(sandshot_checkpoint_tests SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_include_directories(sandshot_checkpoint_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
sandshot_set_warnings(sandshot_checkpoint_tests)
target_compile_definitions(sandshot_checkpoint_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set(_ckpt_env "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
foreach(np 1 2)
  add_test(NAME checkpoint_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe $<TARGET_FILE:sandshot_checkpoint_tests>
                   --gtest_filter=Checkpoint.*)
  set_tests_properties(checkpoint_np${np} PROPERTIES LABELS checkpoint TIMEOUT 120 ENVIRONMENT "${_ckpt_env}")
endforeach()
foreach(pair "2;3" "3;1")
  list(GET pair 0 _from)
  list(GET pair 1 _to)
  set(_dir ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_xrank_${_from}_${_to})
  add_test(NAME checkpoint_xrank_${_from}to${_to}_write
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${_from} --oversubscribe $<TARGET_FILE:sandshot_checkpoint_tests>
                   --gtest_filter=CrossRank.Write)
  add_test(NAME checkpoint_xrank_${_from}to${_to}_read
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${_to} --oversubscribe $<TARGET_FILE:sandshot_checkpoint_tests>
                   --gtest_filter=CrossRank.Read)
  set_tests_properties(checkpoint_xrank_${_from}to${_to}_write PROPERTIES LABELS checkpoint TIMEOUT 120
                       ENVIRONMENT "${_ckpt_env};SANDSHOT_XRANK_DIR=${_dir}" FIXTURES_SETUP ckpt_xrank_${_from}_${_to})
  set_tests_properties(checkpoint_xrank_${_from}to${_to}_read PROPERTIES LABELS checkpoint TIMEOUT 120
                       ENVIRONMENT "${_ckpt_env};SANDSHOT_XRANK_DIR=${_dir}" FIXTURES_REQUIRED ckpt_xrank_${_from}_${_to})
endforeach()
foreach(script test_signals test_sigkill test_xdmf test_paraview)
  add_test(NAME checkpoint_${script}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/${script}.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_${script})
  set_tests_properties(checkpoint_${script} PROPERTIES LABELS checkpoint TIMEOUT 90 ENVIRONMENT "${_ckpt_env}" SKIP_RETURN_CODE 77)
endforeach()
# ParaView's own reader (pvbatch under xvfb-run, ~20 s): also label `paraview`, to run it alone.
set_tests_properties(checkpoint_test_paraview PROPERTIES LABELS "checkpoint;paraview" TIMEOUT 300)

# Same-rank-count restarts in the default mode with a source and METIS rebalancing going on, at 2 and 3
# ranks, bit for bit (tests/checkpoint/test_restart_exact.sh, ~30 s).
add_test(NAME checkpoint_restart_exact
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/test_restart_exact.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_restart_exact)
set_tests_properties(checkpoint_restart_exact PROPERTIES LABELS checkpoint TIMEOUT 300 ENVIRONMENT "${_ckpt_env}")
# Fault injection (tests/checkpoint/fault_injection.py): runs of the small chamber killed at random moments
# and inside checkpoint writes, SIGTERM/SIGUSR1 to mpirun and to single ranks, every restart compared bit for
# bit with an uninterrupted run that wrote no checkpoint. long: 1, 2, 3 ranks x default and deterministic
# (cross-rank restarts in the latter), 5 trials each; quick (CI, ~1 min): 2 ranks, default mode, 3 trials.
add_test(NAME checkpoint_fault_injection
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/fault_injection.py --bin $<TARGET_FILE:sandshot>
                 --work ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_fault_injection --trials 5 --seed 7)
set_tests_properties(checkpoint_fault_injection PROPERTIES LABELS "checkpoint;long" TIMEOUT 7200 ENVIRONMENT "${_ckpt_env}")
add_test(NAME checkpoint_fault_injection_quick
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint/fault_injection.py --bin $<TARGET_FILE:sandshot>
                 --work ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_fault_injection_quick --quick)
set_tests_properties(checkpoint_fault_injection_quick PROPERTIES LABELS checkpoint TIMEOUT 600 ENVIRONMENT "${_ckpt_env}")
# Every error path under mpirun -np 2 ends the job within seconds with the message (unusable and full
# output folders, bad case or checkpoint, an error on rank 0 only, a blow-up); one run per folder; a
# signal during the set-up (tests/cli/test_mpi_errors.sh, ~1 min).
add_test(NAME cli_mpi_errors
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_mpi_errors.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_mpi_errors)
set_tests_properties(cli_mpi_errors PROPERTIES LABELS checkpoint TIMEOUT 600 ENVIRONMENT "${_ckpt_env}")

# Cases (tests/cases): the sand-pile case files, sources, probes and stop criteria; the small 2-D
# pile end to end (each test < 60 s on one core); the filling probes in a running simulation.
add_executable(sandshot_cases_tests
  support/mpi_gtest_main.cpp
  cases/test_sand_pile.cpp
  cases/test_filling.cpp
  cases/test_progress.cpp
)
target_link_libraries(sandshot_cases_tests PRIVATE sandshot_driver sandshot_cases sandshot_engine sandshot_io GTest::gtest)
target_include_directories(sandshot_cases_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
sandshot_set_warnings(sandshot_cases_tests)
target_compile_definitions(sandshot_cases_tests PRIVATE SANDSHOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sandshot_cases_tests PROPERTIES LABELS cases TIMEOUT 120 DISCOVERY_TIMEOUT 60)
add_test(NAME cases_tests_np2
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:sandshot_cases_tests>
                 --gtest_filter=-*SmallPile*)
set_tests_properties(cases_tests_np2 PROPERTIES LABELS cases TIMEOUT 300
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# Job scripts (jobscripts/, tests/scripts/test_jobscripts.sh, test_restart_chain.sh): --help and --dry-run of
# every SLURM/PBS script checked for the sbatch/qsub/mpirun/srun lines (no batch system is used); the local
# restart chain (3 segments, 1 and 2 ranks) bitwise equal to the uninterrupted run.
add_test(NAME jobscripts_dry_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_jobscripts.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR})
set_tests_properties(jobscripts_dry_run PROPERTIES LABELS unit TIMEOUT 60
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
add_test(NAME jobscripts_restart_chain
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_restart_chain.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/jobscripts_restart_chain)
set_tests_properties(jobscripts_restart_chain PROPERTIES LABELS checkpoint TIMEOUT 120
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The SLURM scripts under a real one-node SLURM started by the test (tests/scripts/test_slurm.sh, as root, Debian's
# slurm-wlm and munge): a 4-job restart chain of 2 ranks interrupted twice with SIGUSR1, bitwise equal to an
# uninterrupted 1-rank run, a 2-rank srun job and a scaling job (~40 s). The long variant adds the time limit's
# own --signal (a 2-minute job) and an srun chain (~4 min). Skipped (77) without root or the packages.
add_test(NAME slurm_jobs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_slurm.sh $<TARGET_FILE:sandshot> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/slurm_jobs)
set_tests_properties(slurm_jobs PROPERTIES LABELS "slurm;checkpoint" TIMEOUT 900 SKIP_RETURN_CODE 77 ENVIRONMENT "${_ckpt_env}")
add_test(NAME slurm_jobs_long COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_slurm.sh $<TARGET_FILE:sandshot>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/slurm_jobs_long --long)
set_tests_properties(slurm_jobs_long PROPERTIES LABELS "slurm;long" TIMEOUT 900 SKIP_RETURN_CODE 77 ENVIRONMENT "${_ckpt_env}")

# cases/tools/study.py with a stand-in for sandshot (tests/scripts/test_study.sh): unbound side-by-side
# points, resume, a failed point, partial observables, an empty study.
add_test(NAME study_tool COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_study.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/study_tool)
set_tests_properties(study_tool PROPERTIES LABELS unit TIMEOUT 120
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The generated case files are what their generators write now (cases/tools/make_chamber.py and
# make_pile3d.py with --check: nothing written, status 1 naming each file that differs); the chamber's 3-D
# time steps come from `sandshot check` of this build.
add_test(NAME case_generators
         COMMAND bash -c "/usr/bin/python3 ${PROJECT_SOURCE_DIR}/cases/tools/make_chamber.py --check --bin $<TARGET_FILE:sandshot> && /usr/bin/python3 ${PROJECT_SOURCE_DIR}/cases/tools/make_pile3d.py --check")
set_tests_properties(case_generators PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "${_ckpt_env}")

# The small DISAMATIC chamber (cases/disamatic/chamber_2d_mini.yaml) on 2 ranks: geometry, particle
# accounting, the order of t1..t8, and the filling times against the stored ensemble reference.
add_test(NAME cases_chamber_mini
         COMMAND bash -c "rm -rf chamber_mini && mpirun -np 2 --oversubscribe $<TARGET_FILE:sandshot> run ${PROJECT_SOURCE_DIR}/cases/disamatic/chamber_2d_mini.yaml --out chamber_mini --quiet && /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cases/check_chamber.py ${PROJECT_SOURCE_DIR}/cases/disamatic/chamber_2d_mini.yaml chamber_mini ${PROJECT_SOURCE_DIR}/cases/data/reference_chamber_2d_mini.yaml"
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(cases_chamber_mini PROPERTIES LABELS cases TIMEOUT 300 ENVIRONMENT "${_ckpt_env}")

# observe + diagnose end to end with the smallest settings, one diagnosis over two cases (the study
# chamber and the small pile; well-formed outputs, bad catalogues refused).
add_test(NAME diagnose_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/smoke.sh $<TARGET_FILE:sandshot>
                                     ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/diagnose_smoke)
set_tests_properties(diagnose_smoke PROPERTIES LABELS diagnose TIMEOUT 900 ENVIRONMENT "${_ckpt_env}")
# observe on every shipped case file (cut after a few steps), diagnose on one case of each kind.
add_test(NAME diagnose_every_case COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/every_case.sh $<TARGET_FILE:sandshot>
                                          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/diagnose_every_case)
set_tests_properties(diagnose_every_case PROPERTIES LABELS diagnose TIMEOUT 900 ENVIRONMENT "${_ckpt_env}")

# The generated corpus of malformed inputs (tests/corpus/corpus.py): each must end with a non-zero status
# and an error naming the file, the key or line and the reason; no crash, hang (30 s) or allocation over
# 2 GiB. corpus_full (190 inputs) is meant for the debug (ASan/UBSan) build's tree; corpus_ci, its 46
# flagged inputs, runs in CI on the CI build.
add_test(NAME corpus_ci COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/corpus.py --bin $<TARGET_FILE:sandshot>
                                --work ${CMAKE_CURRENT_BINARY_DIR}/corpus_ci --subset ci)
set_tests_properties(corpus_ci PROPERTIES LABELS "corpus;unit" TIMEOUT 600 ENVIRONMENT "${_ckpt_env}")
add_test(NAME corpus_full COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/corpus.py --bin $<TARGET_FILE:sandshot>
                                  --work ${CMAKE_CURRENT_BINARY_DIR}/corpus_full)
set_tests_properties(corpus_full PROPERTIES LABELS "corpus;long" TIMEOUT 3600 ENVIRONMENT "${_ckpt_env}")

# observe/diagnose inputs: effect names as folder names, type errors naming file and key, --alpha, an
# observation the case never produces, the plot script without a shell, observe on the example cases.
add_test(NAME diagnose_inputs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/test_inputs.sh $<TARGET_FILE:sandshot>
                                      ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/diagnose_inputs)
set_tests_properties(diagnose_inputs PROPERTIES LABELS diagnose TIMEOUT 600 ENVIRONMENT "${_ckpt_env}")

# The withheld check of `sandshot diagnose` (tests/diagnose/withheld.py; method in cases/README.md
# "Diagnosis", results in cases/results/diagnosis.md). CI: tests/diagnose/withheld_ci.yaml, a null on the
# study chamber with two seed bases, the smallest design, 2 ranks (why no withheld effect: the plan's
# header). Deterministic (fixed seeds and rank count).
add_test(NAME diagnose_withheld_ci
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld.py --bin $<TARGET_FILE:sandshot>
                 --plan ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld_ci.yaml --source ${PROJECT_SOURCE_DIR} --work diagnose_withheld_ci --np 2
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(diagnose_withheld_ci PROPERTIES LABELS diagnose TIMEOUT 2400 ENVIRONMENT "${_ckpt_env}")
# long: tests/diagnose/withheld_long.yaml, 23 cases on the study chamber and the small 2-D pile (every
# catalogue effect, six withheld variants, nulls, out-of-catalogue changes, pairs), at least two seed bases
# each, one rank (the bed's base and design runs shared through the run folders).
add_test(NAME diagnose_withheld_long
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld.py --bin $<TARGET_FILE:sandshot>
                 --plan ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld_long.yaml --source ${PROJECT_SOURCE_DIR} --work diagnose_withheld_long
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(diagnose_withheld_long PROPERTIES LABELS "diagnose;long" TIMEOUT 86400 ENVIRONMENT "${_ckpt_env}")
# long: the 3-D test bed (tests/diagnose/withheld_bed_long.yaml: the earlier check's 25 truths, a null, the
# slower inlet).
add_test(NAME diagnose_withheld_bed_long
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld.py --bin $<TARGET_FILE:sandshot>
                 --plan ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/withheld_bed_long.yaml --source ${PROJECT_SOURCE_DIR} --work diagnose_withheld_bed_long --np 2
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(diagnose_withheld_bed_long PROPERTIES LABELS "diagnose;long" TIMEOUT 86400 ENVIRONMENT "${_ckpt_env}")
