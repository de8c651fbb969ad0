// GoogleTest main for tests that build a Simulation (which needs MPI), run with or without mpirun.
// Only rank 0 prints results; every rank runs every test (collectives must match).
#include <gtest/gtest.h>
#include <mpi.h>

// Under AddressSanitizer (the debug preset) Open MPI's own allocations in MPI_Init/MPI_Finalize are
// reported as leaks by LeakSanitizer; they are not ours, so leak detection is off for MPI programs.
extern "C" const char* __asan_default_options();
extern "C" const char* __asan_default_options() { return "detect_leaks=0"; }

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int failed = RUN_ALL_TESTS();
  int any = failed;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any;
}
