#include <sandshot/parallel/partition.hpp>

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <tuple>

namespace sandshot::parallel {

double imbalance_of(const std::vector<double>& per_rank) {
  if (per_rank.empty()) return 1.0;
  const double mx = *std::max_element(per_rank.begin(), per_rank.end());
  const double mean = std::accumulate(per_rank.begin(), per_rank.end(), 0.0) / static_cast<double>(per_rank.size());
  return mean > 0 ? mx / mean : 1.0;
}

std::vector<int> relabel_to_keep(const std::vector<int>& fresh, const std::vector<int>& old,
                                 const std::vector<double>& particles, int nparts) {
  const auto n = static_cast<std::size_t>(nparts);
  std::vector<double> overlap(n * n, 0.0);  // [new][old]
  for (std::size_t b = 0; b < fresh.size(); ++b)
    overlap[static_cast<std::size_t>(fresh[b]) * n + static_cast<std::size_t>(old[b])] += particles[b] + 1e-9;
  std::vector<std::tuple<double, int, int>> pairs;
  for (int p = 0; p < nparts; ++p)
    for (int q = 0; q < nparts; ++q) pairs.emplace_back(-overlap[static_cast<std::size_t>(p) * n + static_cast<std::size_t>(q)], p, q);
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> label(n, -1), taken(n, 0);
  for (const auto& [neg, p, q] : pairs) {
    if (label[static_cast<std::size_t>(p)] >= 0 || taken[static_cast<std::size_t>(q)]) continue;
    label[static_cast<std::size_t>(p)] = q;
    taken[static_cast<std::size_t>(q)] = 1;
  }
  std::vector<int> out(fresh.size());
  for (std::size_t b = 0; b < fresh.size(); ++b) out[b] = label[static_cast<std::size_t>(fresh[b])];
  return out;
}

std::vector<int> metis_partition(const Decomposition& dec, const std::vector<double>& cost,
                                 const std::vector<double>& particles) {
  const int nparts = dec.size();
  const std::size_t nb = dec.block_count();
  std::vector<int> owners(nb, 0);
  if (nparts > 1 && dec.rank() == 0) {
    // CSR graph of blocks; integer weights scaled so the largest block cost is ~1e4.
    const double cmax = std::max(1e-300, *std::max_element(cost.begin(), cost.end()));
    std::vector<idx_t> xadj(nb + 1, 0), adjncy, adjwgt, vwgt(nb);
    std::vector<std::pair<int, Vec3>> nbrs;
    for (std::size_t b = 0; b < nb; ++b) {
      vwgt[b] = static_cast<idx_t>(std::lround(1e4 * cost[b] / cmax)) + 1;
      dec.neighbours(static_cast<int>(b), nbrs);
      std::vector<int> seen;
      for (const auto& [c, shift] : nbrs) {
        if (static_cast<std::size_t>(c) == b || std::find(seen.begin(), seen.end(), c) != seen.end()) continue;
        seen.push_back(c);
        adjncy.push_back(c);
        adjwgt.push_back(static_cast<idx_t>(std::lround(particles[b] + particles[static_cast<std::size_t>(c)])) + 1);
      }
      xadj[b + 1] = static_cast<idx_t>(adjncy.size());
    }
    idx_t nvtxs = static_cast<idx_t>(nb), ncon = 1, np = nparts, objval = 0;
    std::vector<idx_t> part(nb, 0);
    idx_t options[METIS_NOPTIONS];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED] = 7;  // reproducible partitions
    options[METIS_OPTION_UFACTOR] = 20;  // allow 2 % imbalance
    const int status = METIS_PartGraphKway(&nvtxs, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr,
                                           adjwgt.data(), &np, nullptr, nullptr, options, &objval, part.data());
    if (status != METIS_OK) throw std::runtime_error("METIS_PartGraphKway failed with status " + std::to_string(status));
    for (std::size_t b = 0; b < nb; ++b) owners[b] = static_cast<int>(part[b]);
    owners = relabel_to_keep(owners, dec.owners(), particles, nparts);
  }
  MPI_Bcast(owners.data(), static_cast<int>(nb), MPI_INT, 0, dec.comm());
  return owners;
}

}  // namespace sandshot::parallel
