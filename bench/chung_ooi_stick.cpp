// Report of the Chung & Ooi (2011) CO-6 stick regime (chi = 4.2 / w0 > 1): beta_t of this contact law
// against the digitized C&O values (shared data: Kratos paper_data/benchmark6_graph1.dat; tolerance there
// +-0.05), for the default law and the variants limit_force hertz and no tangential dashpot. A report, not a
// test: the law's tangential spring does not follow the digitized curve at large chi (tests/physics/
// test_chung_ooi.cpp gates the gross-sliding regime, chi <= 1, against its closed forms).
//
// Usage: chung_ooi_stick    (one line per law, material and chi; exit status 0)
#include "chung_ooi_impacts.hpp"

#include <mpi.h>

#include <cmath>
#include <cstdio>

using namespace sandshot::testing::chung_ooi;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const double chis[] = {1.19, 1.45, 2.09, 2.99, 4.52, 7.82, 24.0};
  const double al[] = {0.097, 0.119, 0.058, -0.050, -0.140, -0.208, -0.342};
  const double ny[] = {0.093, 0.119, 0.095, 0.007, -0.120, -0.118, -0.116};
  std::printf("| limit_force | tangential_damping | chi | Al alloy beta_t | ref | nylon beta_t | ref |\n|---|---|---|---|---|---|---|\n");
  for (const char* lf : {"repulsive", "hertz"})
    for (bool td : {true, false}) {
      Options opt;
      opt.limit_force = lf;
      int outside = 0;
      for (int k = 0; k < 7; ++k) {
        const double w0 = 4.2 / chis[k];
        const Co6 a = co6_run(kAlAlloy, w0, opt, td), n = co6_run(kNylon, w0, opt, td);
        const bool ok_a = a.separated && std::abs(a.beta_t - al[k]) <= 0.05, ok_n = n.separated && std::abs(n.beta_t - ny[k]) <= 0.05;
        outside += !ok_a + !ok_n;
        std::printf("| %s | %s | %.2f | %.4f%s | %.3f | %.4f%s | %.3f |\n", lf, td ? "true" : "false", chis[k], a.beta_t, ok_a ? "" : " (out)",
                    al[k], n.beta_t, ok_n ? "" : " (out)", ny[k]);
      }
      std::printf("| %s | %s | %d of 14 outside +-0.05 | | | | |\n", lf, td ? "true" : "false", outside);
    }
  MPI_Finalize();
  return 0;
}
