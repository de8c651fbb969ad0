find_package(benchmark REQUIRED)

# Contact-kernel micro-benchmark: ns per sandshot::contact::evaluate call on 4096 pre-generated contacts.
add_executable(bench_contact bench_contact.cpp)
target_link_libraries(bench_contact PRIVATE sandshot_contact benchmark::benchmark)
sandshot_set_warnings(bench_contact)

# STREAM-like triad on one core (memory bandwidth for the roofline in bench/README.md).
add_executable(bench_stream bench_stream.cpp)
target_link_libraries(bench_stream PRIVATE benchmark::benchmark)
sandshot_set_warnings(bench_stream)

# Per-rank message counts and bytes per verb, and an MPI ping-pong (the alpha-beta model of bench/README.md).
add_executable(bench_comm bench_comm.cpp)
target_link_libraries(bench_comm PRIVATE sandshot_engine)
sandshot_set_warnings(bench_comm)

# Each benchmark also runs as a tiny smoke test (label bench); ignored when the tests are not built.
add_test(NAME bench_contact_smoke COMMAND bench_contact --benchmark_min_time=0.01)
set_tests_properties(bench_contact_smoke PROPERTIES LABELS bench TIMEOUT 120)

# The CO-6 stick regime of Chung & Ooi (2011) against the digitized values: a report (bench/README.md), built
# from the impacts of tests/physics/test_chung_ooi.cpp.
add_executable(chung_ooi_stick chung_ooi_stick.cpp)
target_link_libraries(chung_ooi_stick PRIVATE sandshot_engine)
target_include_directories(chung_ooi_stick PRIVATE ${PROJECT_SOURCE_DIR}/tests/physics ${PROJECT_SOURCE_DIR}/tests/support)
sandshot_set_warnings(chung_ooi_stick)
