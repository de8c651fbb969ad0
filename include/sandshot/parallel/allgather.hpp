#pragma once
// The one all-ranks gather of the code: every rank's records, concatenated in rank order, on every
// rank. Records travel as bytes, so they must be plain values without pointers (numbers, ids, Eigen
// fixed-size vectors, structs of these); no MPI datatype is needed.
#include <mpi.h>

#include <cstddef>
#include <vector>

namespace sandshot::parallel {

template <class T>
std::vector<T> all_gathered(const std::vector<T>& mine, MPI_Comm comm) {
  int nranks = 1;
  MPI_Comm_size(comm, &nranks);
  const auto n = static_cast<std::size_t>(nranks);
  const int bytes = static_cast<int>(mine.size() * sizeof(T));
  std::vector<int> counts(n), displs(n + 1, 0);
  MPI_Allgather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  for (std::size_t r = 0; r < n; ++r) displs[r + 1] = displs[r] + counts[r];
  std::vector<T> all(static_cast<std::size_t>(displs[n]) / sizeof(T));
  MPI_Allgatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, comm);
  return all;
}

}  // namespace sandshot::parallel
