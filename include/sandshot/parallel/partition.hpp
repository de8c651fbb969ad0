#pragma once
// Load balance: partition the graph of blocks with METIS (vertex weight = measured block cost,
// edge weight = ghost traffic between neighbouring blocks), then relabel the parts so that as many
// particles as possible stay on their old rank.
#include <sandshot/parallel/decomposition.hpp>

#include <vector>

namespace sandshot::parallel {

// Collective: rank 0 partitions, everyone receives the owner map. cost and particles are global
// per-block sums (same on every rank).
std::vector<int> metis_partition(const Decomposition& dec, const std::vector<double>& cost,
                                 const std::vector<double>& particles);

// Rename parts of `fresh` to maximise the particles that keep their owner under `old`.
std::vector<int> relabel_to_keep(const std::vector<int>& fresh, const std::vector<int>& old,
                                 const std::vector<double>& particles, int nparts);

// max / mean of per-rank loads.
double imbalance_of(const std::vector<double>& per_rank);

}  // namespace sandshot::parallel
