#include <sandshot/effects/air_drag.hpp>
#include <sandshot/effects/darcy.hpp>
#include <sandshot/engine/simulation.hpp>
#include <sandshot/parallel/allgather.hpp>
#include <sandshot/parallel/collectives.hpp>
#include <sandshot/parallel/errors.hpp>
#include <sandshot/parallel/partition.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace sandshot::engine {
namespace {

double wall_clock() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct ScopedTimer {
  double& slot;
  double start = wall_clock();
  explicit ScopedTimer(double& s) : slot(s) {}
  ~ScopedTimer() { slot += wall_clock() - start; }
};

}  // namespace

Simulation::Simulation(io::CaseConfig config, MPI_Comm comm) : config_(std::move(config)), comm_(comm) {
  {
    std::vector<ParticleSeed> seeds = generate_particles(config_);
    setup_common(seeds);
    add_particles(std::move(seeds));  // moved, not copied: the seeds are not held twice during setup
  }
  rebuild();
  compute_forces();
}

Simulation::Simulation(io::CaseConfig config, MPI_Comm comm, SimulationState state)
    : config_(std::move(config)), comm_(comm) {
  ContinuationState& cont = state.continuation;
  // Size the cutoff and time step as the saved run did (its set-up sizing), else from the saved particles.
  std::vector<ParticleSeed> sizes;
  if (cont.present && cont.min_radius.size() == config_.materials.size()) {
    for (std::size_t m = 0; m < cont.min_radius.size(); ++m)
      if (std::isfinite(cont.min_radius[m]) && cont.min_radius[m] > 0) {
        ParticleSeed s;
        s.radius = cont.min_radius[m];
        s.material = static_cast<int>(m);
        sizes.push_back(s);
      }
    if (cont.max_radius > 0 && !sizes.empty()) {
      ParticleSeed s = sizes.front();
      s.radius = cont.max_radius;
      sizes.push_back(s);
    }
  } else {
    double rmin = std::numeric_limits<double>::infinity(), rmax = 0;
    std::vector<double> per(config_.materials.size(), std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < state.particles.n_local; ++i) {
      rmin = std::min(rmin, state.particles.radius[i]);
      rmax = std::max(rmax, state.particles.radius[i]);
      auto& m = per[static_cast<std::size_t>(state.particles.material[i])];
      m = std::min(m, state.particles.radius[i]);
    }
    parallel::all_reduce(per, parallel::Op::min, comm_);
    parallel::all_reduce(&rmax, 1, parallel::Op::max, comm_);
    for (std::size_t m = 0; m < per.size(); ++m)
      if (std::isfinite(per[m])) {
        ParticleSeed s;
        s.radius = per[m];
        s.material = static_cast<int>(m);
        sizes.push_back(s);
      }
    if (rmax > 0) {
      ParticleSeed s;
      s.radius = rmax;
      s.material = sizes.empty() ? 0 : sizes.front().material;
      sizes.push_back(s);
    }
  }
  setup_common(sizes);
  time_ = state.time;
  step_ = state.step;
  next_id_ = state.next_id;
  lost_total_ = state.lost;
  removed_total_ = state.removed;
  extra_ = std::move(state.extra);
  p_ = std::move(state.particles);
  p_.n_ghost = 0;
  p_.resize(p_.n_local);
  // The lists are rebuilt from the positions of the last rebuild (the pairs and their order of the
  // interrupted run); the current positions go back afterwards.
  const bool from_rebuild = cont.present && cont.x_at_rebuild.size() == p_.n_local;
  int all_from_rebuild = from_rebuild ? 1 : 0;
  parallel::all_reduce(&all_from_rebuild, 1, parallel::Op::min, comm_);
  struct Position {
    GlobalId id;
    Vec3 x;
  };
  const auto by_id = [](const Position& a, const Position& b) { return a.id < b.id; };
  std::vector<Position> now;  // current positions by id
  if (all_from_rebuild) {
    now.reserve(p_.n_local);
    for (std::size_t i = 0; i < p_.n_local; ++i) {
      now.push_back({p_.gid[i], p_.x[i]});
      p_.x[i] = cont.x_at_rebuild[i];
    }
    std::sort(now.begin(), now.end(), by_id);
    std::vector<Vec3>().swap(cont.x_at_rebuild);
  }
  // Same rank count and block grid: the saved owner map, so every particle is where it was. Else the
  // saved particles are balanced over this run's ranks.
  decomposition_restored_ = cont.present && cont.ranks == nranks_ && cont.blocks == dec_->blocks() &&
                            cont.owners.size() == dec_->block_count();
  if (decomposition_restored_) {
    for (int r : cont.owners)
      if (r < 0 || r >= nranks_) throw std::runtime_error("checkpoint: owner map names rank " + std::to_string(r));
    dec_->set_owners(cont.owners);
    rebalances_ = cont.rebalances;
    last_imbalance_ = cont.last_imbalance;
  } else {
    std::vector<double> weight(dec_->block_count(), 0.0);
    for (std::size_t i = 0; i < p_.n_local; ++i) weight[static_cast<std::size_t>(dec_->block_of(p_.x[i]))] += 1.0;
    parallel::all_reduce(weight, parallel::Op::sum, comm_);
    for (auto& w : weight) w += 1e-3;
    dec_->set_owners(dec_->slab_partition(weight));
    rebalances_ = cont.present ? cont.rebalances : 0;
  }
  if (all_from_rebuild) time_ = cont.time_at_rebuild;
  rebuild(&state.records);
  rebuilds_ = state.rebuilds;  // the restored rebuild repeats the saved run's last one: not counted again
  if (all_from_rebuild) {
    // Particles the rebuild moved to another rank (another rank count) take their positions along.
    std::vector<GlobalId> here(p_.gid.begin(), p_.gid.begin() + static_cast<std::ptrdiff_t>(p_.n_local));
    std::sort(here.begin(), here.end());
    std::vector<Position> moved;
    for (const auto& e : now)
      if (!std::binary_search(here.begin(), here.end(), e.id)) moved.push_back(e);
    const auto arrived = parallel::all_gathered(moved, comm_);
    now.insert(now.end(), arrived.begin(), arrived.end());
    std::sort(now.begin(), now.end(), by_id);
    for (std::size_t i = 0; i < p_.n_local; ++i) {
      const auto it = std::lower_bound(now.begin(), now.end(), Position{p_.gid[i], Vec3::Zero()}, by_id);
      if (it == now.end() || it->id != p_.gid[i])
        throw std::logic_error("restart: particle " + std::to_string(p_.gid[i]) + " lost its position");
      p_.x[i] = it->x;
    }
    time_ = state.time;
    last_rebuild_step_ = cont.last_rebuild_step;
    comm_layer_->update_ghosts(p_);
  }
}

SimulationState Simulation::export_state() const {
  SimulationState s;
  s.time = time_;
  s.step = step_;
  s.next_id = next_id_;
  s.lost = lost_total_;
  s.removed = removed_total_;
  s.rebuilds = rebuilds_;
  s.extra = extra_;
  s.particles = p_;
  s.particles.n_ghost = 0;
  s.particles.resize(p_.n_local);
  s.records = neighbor::export_history(p_, pairs_, wall_list_);
  ContinuationState& c = s.continuation;
  c.present = true;
  c.ranks = nranks_;
  c.blocks = dec_->blocks();
  c.owners = dec_->owners();
  c.rebalances = rebalances_;
  c.last_imbalance = last_imbalance_;
  c.x_at_rebuild = x_at_rebuild_;
  c.time_at_rebuild = time_at_rebuild_;
  c.last_rebuild_step = last_rebuild_step_;
  c.min_radius = sizing_min_radius_;
  c.max_radius = r_max_;
  return s;
}

void Simulation::setup_common(const std::vector<ParticleSeed>& seeds) {
  rank_ = parallel::rank_of(comm_);
  nranks_ = parallel::size_of(comm_);
  dimension_ = config_.dimension;
  if (config_.output.contacts) contacts_every_ = config_.output.snapshot_every;
  setup_laws();
  std::vector<geometry::Wall> walls;
  for (const auto& w : config_.walls) walls.push_back(w.wall);
  walls_ = geometry::WallSet(std::move(walls));

  std::vector<double> smallest(static_cast<std::size_t>(nmat_), std::numeric_limits<double>::infinity());
  double r_min = std::numeric_limits<double>::infinity();
  auto consider = [&](int material, double radius) {
    if (material < 0 || !(radius > 0)) return;
    auto& m = smallest[static_cast<std::size_t>(material)];
    m = std::min(m, radius);
    r_min = std::min(r_min, radius);
    r_max_ = std::max(r_max_, radius);
  };
  for (const auto& s : seeds) consider(s.material, s.radius);
  // Particles that sources will inject, and (for a restart that holds none) the case's own blocks,
  // size the time step and the neighbour cutoff too (a radius distribution by its min and max).
  for (const auto& src : config_.sources) {
    consider(config_.material_index(src.material), src.min_radius());
    consider(config_.material_index(src.material), src.max_radius());
  }
  if (seeds.empty())
    for (const auto& blk : config_.particles) {
      consider(config_.material_index(blk.material), blk.radius);
      if (blk.radius_distribution.kind != "none") consider(config_.material_index(blk.material), blk.radius_distribution.min);
      for (double r : blk.radii) consider(config_.material_index(blk.material), r);
    }
  if (config_.neighbor.max_radius > r_max_) r_max_ = config_.neighbor.max_radius;
  if (config_.neighbor.min_radius > 0) {
    r_min = std::min(r_min, config_.neighbor.min_radius);
    for (auto& m : smallest) m = std::min(m, config_.neighbor.min_radius);
  }
  std::vector<std::pair<int, double>> per_material;
  for (int m = 0; m < nmat_; ++m)
    if (std::isfinite(smallest[static_cast<std::size_t>(m)])) per_material.emplace_back(m, smallest[static_cast<std::size_t>(m)]);
  if (per_material.empty()) throw io::ConfigError(config_.file + ": no particles and no neighbor.min_radius/max_radius to size the time step");
  sizing_min_radius_ = smallest;
  limits_ = timestep_limits(config_, per_material);
  overlap_limit_ = config_.stop.max_overlap;
  // The step counter is a long and time = step x dt is exact only below 2^53 steps.
  if (!config_.time.steps && !(config_.time.end / limits_.chosen < 0x1p53)) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  ": key 'time.end': %g s is %.3g steps of dt = %g s, more than a run can count (2^53); "
                  "lower time.end",
                  config_.time.end, config_.time.end / limits_.chosen, limits_.chosen);
    throw io::ConfigError(config_.file + buf);
  }
  skin_ = config_.neighbor.skin > 0 ? config_.neighbor.skin : 0.2 * r_min;
  // Reach beyond contact: the largest of the laws' reaches (a liquid bridge's rupture gap), taken at
  // R_eq = R_max (a wall's; a pair's is at most R_max / 2, so conservatively R_max for both). Widens the
  // neighbour cutoff and, through the decomposition's cutoff, the ghost layer.
  range_ = 0.0;
  for (const auto& l : laws_) range_ = std::max(range_, l.reach(r_max_));
  const auto features = contact::Features::of(laws_);
  rolling_ = features.rolling;
  bridging_ = features.bridge;
  if (config_.effects.air_drag.enabled && config_.effects.air_drag.field.kind == "darcy") {
    try {
      darcy_gas_ = std::make_shared<effects::DarcyGas>(config_.effects.air_drag, config_.domain, dimension_, comm_);
      body_forces_.push_back([gas = darcy_gas_](ParticleStore& p, std::size_t n, double t) { gas->apply(p, n, t); });
    } catch (const std::invalid_argument& e) {
      throw io::ConfigError(config_.file + ": effects.air_drag.field: " + e.what());
    }
  } else if (config_.effects.air_drag.enabled) {
    effects::AirDrag drag(config_.effects.air_drag, dimension_);
    body_forces_.push_back([drag](ParticleStore& p, std::size_t n, double t) { drag(p, n, t); });
  }

  const double cutoff = 2 * r_max_ + range_ + skin_;
  Vec3 lo = config_.domain.lo, hi = config_.domain.hi;
  if (dimension_ == 2) {
    lo[2] = 0;
    hi[2] = 0;
  }
  dec_ = std::make_unique<parallel::Decomposition>(comm_, lo, hi, config_.domain.periodic, dimension_, cutoff);
  comm_layer_ = std::make_unique<parallel::Comm>(*dec_);
  // Initial ownership: slabs balanced by particle count (plus a little per block for empty space).
  std::vector<double> weight(dec_->block_count(), 1e-3);
  for (const auto& s : seeds) weight[static_cast<std::size_t>(dec_->block_of(s.x))] += 1.0;
  dec_->set_owners(dec_->slab_partition(weight));
}

void Simulation::setup_laws() {
  nmat_ = static_cast<int>(config_.materials.size());
  laws_.assign(static_cast<std::size_t>(nmat_ * nmat_), contact::PairLaw{});
  for (const auto& inter : config_.interactions) {
    const int a = config_.material_index(inter.a), b = config_.material_index(inter.b);
    if (a < 0 || b < 0) throw io::ConfigError(config_.file + ": interaction names an unknown material");
    const auto law = contact::PairLaw::make(config_.materials[static_cast<std::size_t>(a)].material,
                                            config_.materials[static_cast<std::size_t>(b)].material, inter.input,
                                            config_.model);
    laws_[static_cast<std::size_t>(a * nmat_ + b)] = law;
    laws_[static_cast<std::size_t>(b * nmat_ + a)] = law;
  }
  law_table_.assign(laws_);
  if (!batch_) batch_ = std::make_unique<contact::ContactBatch>();
}

long Simulation::total_steps() const {
  if (config_.time.steps) return *config_.time.steps;
  return static_cast<long>(std::ceil(config_.time.end / limits_.chosen - 1e-9));
}

void Simulation::check_seeds(const std::vector<ParticleSeed>& seeds) const {
  for (const auto& s : seeds) {
    if (s.radius > r_max_ * (1 + 1e-12))
      throw std::runtime_error("particle of radius " + std::to_string(s.radius) +
                               " m exceeds the radius the neighbour cutoff was sized for (" + std::to_string(r_max_) +
                               " m); set neighbor.max_radius");
    if (!(s.radius > 0)) throw std::runtime_error("particle radius must be > 0");
  }
}

GlobalId Simulation::add_particles(const std::vector<ParticleSeed>& seeds) {
  check_seeds(seeds);
  const GlobalId first = next_id_ + static_cast<GlobalId>(pending_add_.size());  // ids are handed out in pending order at the rebuild
  pending_add_.insert(pending_add_.end(), seeds.begin(), seeds.end());
  rebuild_requested_ = true;
  return first;
}

GlobalId Simulation::add_particles(std::vector<ParticleSeed>&& seeds) {
  if (!pending_add_.empty()) return add_particles(std::as_const(seeds));
  check_seeds(seeds);
  pending_add_ = std::move(seeds);
  rebuild_requested_ = true;
  return next_id_;
}

std::size_t Simulation::remove_particles(const std::function<bool(std::size_t)>& remove) {
  if (pending_remove_.size() != p_.n_local) pending_remove_.assign(p_.n_local, 0);
  std::size_t n = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i)
    if (!pending_remove_[i] && remove(i)) {
      pending_remove_[i] = 1;
      ++n;
    }
  if (n) rebuild_requested_ = true;
  return n;
}

// Work per particle in units of its own integration, from instruction counts per particle-step
// (callgrind, bed32k and pour50k, bench/README.md "Profiles"): a list entry the distance test rejects costs
// about a quarter of a particle's integration, an entry the law evaluates (it holds a history slot: touching
// or bridged) about two. Counting entries alike, as before, gave a pour's pile (mostly touching entries) a
// third of its time's share against the dilute stream (mostly rejected ones).
constexpr double kWorkListEntry = 0.25;
constexpr double kWorkEvaluatedPair = 2.0;

void Simulation::maybe_rebalance() {
  const auto& bal = config_.balance;
  // Checked every check_every rebuilds and at the first rebuild after set-up: the initial split balances
  // particle counts, the first lists show the contact work (a pour's pile against its dilute stream).
  if (nranks_ == 1 || bal.method == "none" || rebuilds_ == 0 || (rebuilds_ != 1 && rebuilds_ % bal.check_every != 0)) return;
  ScopedTimer t(times_.comm);
  // Work per particle: itself plus its pair and wall entries (the contact work, weighted as above), from
  // the current lists. Counts, not timers, decide, so that a run repeats bitwise on the same rank count; the
  // thermo line reports the measured (time) imbalance beside it.
  const std::size_t nb = dec_->block_count();
  std::vector<double> cost(nb, 0.0), count(nb, 0.0);
  double mine = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i) {
    const auto b = static_cast<std::size_t>(dec_->block_of(p_.x[i]));
    double work = 1.0;
    if (pairs_.offset.size() == p_.n_local + 1)
      for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k)
        work += pairs_.slot[static_cast<std::size_t>(k)] >= 0 ? kWorkEvaluatedPair : kWorkListEntry;
    if (wall_list_.offset.size() == p_.n_local + 1) work += wall_list_.offset[i + 1] - wall_list_.offset[i];
    cost[b] += work;
    count[b] += 1.0;
    mine += work;
  }
  const std::vector<double> per_rank = parallel::all_gathered_one(mine, comm_);
  comm_layer_->count_collective(sizeof(double));
  last_imbalance_ = parallel::imbalance_of(per_rank);
  if (last_imbalance_ <= bal.threshold) return;
  parallel::all_reduce(cost.data(), nb, parallel::Op::sum, comm_);
  parallel::all_reduce(count.data(), nb, parallel::Op::sum, comm_);
  comm_layer_->count_collective(static_cast<long>(nb * sizeof(double)));
  comm_layer_->count_collective(static_cast<long>(nb * sizeof(double)));
  for (auto& c : cost) c += 1e-3;  // empty space still gets spread
  std::vector<int> owners = bal.method == "metis" ? parallel::metis_partition(*dec_, cost, count)
                                                  : parallel::relabel_to_keep(dec_->slab_partition(cost), dec_->owners(), count, nranks_);
  dec_->set_owners(std::move(owners));
  ++rebalances_;
}

void Simulation::rebuild(const neighbor::HistoryRecords* restored) {
  if (!restored) maybe_rebalance();
  neighbor::HistoryRecords records;
  {
    ScopedTimer t(times_.neighbor);
    records = restored ? *restored : neighbor::export_history(p_, pairs_, wall_list_);
    // The lists are rebuilt from the records: release them now, so that the old lists, the records and
    // the new lists are never all held at once (the peak of a rebuild).
    pairs_ = neighbor::PairList{};
    wall_list_ = neighbor::WallList{};
    p_.clear_ghosts();
    std::size_t removed_here = 0;
    if (pending_remove_.size() == p_.n_local && !pending_remove_.empty()) {
      std::vector<char> keep(p_.n_local, 1);
      std::vector<Index> order;
      for (std::size_t i = 0; i < p_.n_local; ++i) {
        if (pending_remove_[i]) {
          keep[i] = 0;
          ++removed_here;
        } else {
          order.push_back(static_cast<Index>(i));
        }
      }
      records.permute(order);
      p_.compact_locals(keep);
    }
    pending_remove_.clear();
    unsigned long removed_global = removed_here;
    if (nranks_ > 1) {
      parallel::all_reduce(&removed_global, 1, parallel::Op::sum, comm_);
      comm_layer_->count_collective(sizeof removed_global);
    }
    removed_total_ += removed_global;
    // New particles: every rank saw the same list; keep those in my blocks. Reserve first, so that the
    // fields do not grow by doubling (which holds old and new buffers at once, and leaves slack).
    if (!pending_add_.empty()) {
      std::size_t mine = 0;
      for (const auto& s : pending_add_) mine += dec_->owner(dec_->block_of(s.x)) == rank_ ? 1 : 0;
      p_.reserve(p_.n_local + mine);
      records.offset.reserve(p_.n_local + mine + 1);
    }
    for (const auto& s : pending_add_) {
      const GlobalId id = next_id_++;
      if (dec_->owner(dec_->block_of(s.x)) != rank_) continue;
      const double r = s.radius;
      const double rho = config_.materials[static_cast<std::size_t>(s.material)].material.density;
      const double mass = body_mass(dimension_, config_.two_d_body, rho, r);
      const double inertia = body_inertia(dimension_, config_.two_d_body, mass, r);
      p_.add_local(s.x, s.v, s.omega, r, mass, inertia, id, s.material);
      records.offset.push_back(records.offset.back());
    }
    std::vector<ParticleSeed>().swap(pending_add_);  // release the memory, not just the contents
  }
  {
    ScopedTimer t(times_.comm);
    const auto st = comm_layer_->migrate(p_, records);
    unsigned long lost = st.lost;
    if (nranks_ > 1) {
      parallel::all_reduce(&lost, 1, parallel::Op::sum, comm_);
      comm_layer_->count_collective(sizeof lost);
    }
    lost_total_ += lost;
  }
  {
    ScopedTimer t(times_.neighbor);
    // Sort locals by cell so that neighbours are close in memory; ties by id keep it deterministic.
    const double cutoff = 2 * r_max_ + range_ + skin_;
    const Vec3 lo = dec_->lo();
    const std::size_t n = p_.n_local;
    std::vector<std::int64_t> key(n);
    // Unsigned arithmetic: a huge domain wraps the key (any total order will do) instead of overflowing.
    const auto cells = [&](double v) { return static_cast<std::uint64_t>(std::clamp(v, 0.0, 0x1p62)); };
    const std::uint64_t nx = cells(std::ceil(dec_->length()[0] / cutoff)) + 2;
    const std::uint64_t ny = cells(std::ceil(dec_->length()[1] / cutoff)) + 2;
    std::int64_t kmin = std::numeric_limits<std::int64_t>::max(), kmax = std::numeric_limits<std::int64_t>::min();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 c = ((p_.x[i] - lo) / cutoff).array().floor();
      key[i] = static_cast<std::int64_t>((cells(c[2]) * ny + cells(c[1])) * nx + cells(c[0]));
      kmin = std::min(kmin, key[i]);
      kmax = std::max(kmax, key[i]);
    }
    std::vector<Index> order(n);
    const auto by_id = [&](Index a, Index b) { return p_.gid[a] < p_.gid[b]; };
    if (n > 0 && kmax - kmin < 4 * static_cast<std::int64_t>(n) + 1024) {
      // Counting sort by cell (the cells this rank's particles span), then by id within each cell: the
      // order of a comparison sort by (cell, id) in linear time.
      std::vector<Index> start(static_cast<std::size_t>(kmax - kmin) + 2, 0);
      for (std::size_t i = 0; i < n; ++i) ++start[static_cast<std::size_t>(key[i] - kmin) + 1];
      for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
      std::vector<Index> fill(start.begin(), start.end() - 1);
      for (std::size_t i = 0; i < n; ++i) order[static_cast<std::size_t>(fill[static_cast<std::size_t>(key[i] - kmin)]++)] = static_cast<Index>(i);
      for (std::size_t c = 0; c + 1 < start.size(); ++c)
        if (start[c + 1] - start[c] > 1) std::sort(order.begin() + start[c], order.begin() + start[c + 1], by_id);
    } else {
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](Index a, Index b) { return key[a] != key[b] ? key[a] < key[b] : by_id(a, b); });
    }
    // Nothing to reorder when no particle changed cell (a bed at rest): the permutations would only copy.
    bool moved = false;
    for (std::size_t k = 0; k < n && !moved; ++k) moved = order[k] != static_cast<Index>(k);
    if (moved) {
      p_.permute_locals(order);
      records.permute(order);
    }
  }
  {
    ScopedTimer t(times_.comm);
    comm_layer_->build_ghosts(p_);
  }
  {
    ScopedTimer t(times_.neighbor);
    {
      neighbor::CellGrid grid;  // only for the build: not held between rebuilds (8 bytes per particle)
      neighbor::build_lists(p_, dimension_, skin_, range_, walls_, time_, records, grid, pairs_, wall_list_);
    }
    // Each entry's owner, for the batched pair loop (which walks the entries, not the particles).
    pair_owner_.resize(pairs_.size());
    for (std::size_t i = 0; i < p_.n_local; ++i)
      std::fill(pair_owner_.begin() + pairs_.offset[i], pair_owner_.begin() + pairs_.offset[i + 1], static_cast<Index>(i));
    // Per-particle inverses for the pair kernel (masses change only at rebuilds).
    inv_mass_.resize(p_.size());
    inv_contact_inertia_.resize(p_.size());
    for (std::size_t i = 0; i < p_.size(); ++i) {
      inv_mass_[i] = 1.0 / p_.mass[i];
      inv_contact_inertia_[i] = 1.0 / (p_.inertia[i] + p_.mass[i] * p_.radius[i] * p_.radius[i]);
    }
    set_kick_factors();
    x_at_rebuild_.assign(p_.x.begin(), p_.x.begin() + static_cast<std::ptrdiff_t>(p_.n_local));
    time_at_rebuild_ = time_;
    if (config_.deterministic) {
      // Per local particle, its pair entries ordered by the partner's id, each coded as
      // 2 k + (1 if the particle is the pair's larger id, i.e. receives -F and torque_j).
      // Counted, then filled into one array (not a vector per particle), then each particle's run sorted.
      const std::size_t n = p_.n_local;
      gather_offset_.assign(n + 1, 0);
      for (std::size_t i = 0; i < n; ++i)
        for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k) {
          ++gather_offset_[i + 1];
          const auto j = static_cast<std::size_t>(pairs_.partner[k]);
          if (j < n) ++gather_offset_[j + 1];
        }
      for (std::size_t i = 0; i < n; ++i) gather_offset_[i + 1] += gather_offset_[i];
      std::vector<std::pair<GlobalId, std::int64_t>> per(static_cast<std::size_t>(gather_offset_[n]));
      std::vector<Index> fill(gather_offset_.begin(), gather_offset_.end() - 1);
      for (std::size_t i = 0; i < n; ++i)
        for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k) {
          const auto j = static_cast<std::size_t>(pairs_.partner[k]);
          const bool i_first = p_.gid[i] < p_.gid[j];
          per[static_cast<std::size_t>(fill[i]++)] = {p_.gid[j], 2 * static_cast<std::int64_t>(k) + (i_first ? 0 : 1)};
          if (j < n) per[static_cast<std::size_t>(fill[j]++)] = {p_.gid[i], 2 * static_cast<std::int64_t>(k) + (i_first ? 1 : 0)};
        }
      gather_entry_.resize(per.size());
      for (std::size_t i = 0; i < n; ++i) {
        std::sort(per.begin() + gather_offset_[i], per.begin() + gather_offset_[i + 1]);
        for (Index e = gather_offset_[i]; e < gather_offset_[i + 1]; ++e)
          gather_entry_[static_cast<std::size_t>(e)] = per[static_cast<std::size_t>(e)].second;
      }
    }
  }
  ++rebuilds_;
  last_rebuild_step_ = step_;
  rebuild_requested_ = false;
}

bool Simulation::rebuild_due() {
  // One reduction decides the rebuild and checks the state: the largest displacement since the last
  // rebuild (taken during the drift), whether a position is not finite (a NaN displacement would never
  // trigger a rebuild), and the worst overlap beyond stop.max_overlap of the last force evaluation.
  double global[3] = {rebuild_requested_ ? std::numeric_limits<double>::max() : max_moved2_,
                      drift_non_finite_ ? 1.0 : 0.0, worst_overlap_};
  if (nranks_ > 1) {
    parallel::all_reduce(global, 3, parallel::Op::max, comm_);
    comm_layer_->count_collective(3 * sizeof(double));
  }
  if (global[1] > 0) fail_non_finite();
  if (global[2] > 0) fail_overlap();
  const double walls = walls_.max_displacement(time_at_rebuild_, time_);
  return std::sqrt(global[0]) + walls > 0.5 * skin_;
}

void Simulation::note_overlap(GlobalId a, GlobalId b, double ratio) const {
  if (!(ratio > worst_overlap_)) return;
  worst_overlap_ = ratio;
  worst_a_ = a;
  worst_b_ = b;
  worst_step_ = step_;
}

void Simulation::watch_overlap(std::size_t a, std::size_t b, double r2) const {
  const double r_small = std::min(p_.radius[a], p_.radius[b]);
  const double reach = p_.radius[a] + p_.radius[b] - overlap_limit_ * r_small;  // the distance at the limit
  if (reach > 0 && r2 < reach * reach) {
    const double overlap = p_.radius[a] + p_.radius[b] - std::sqrt(r2);
    note_overlap(p_.gid[a], p_.gid[b], overlap / r_small);
  }
}

void Simulation::record_contact(std::size_t a, std::size_t b, const Vec3& d, double r2, const Vec3& force_i) {
  const double dist = std::sqrt(r2);
  const double overlap = p_.radius[a] + p_.radius[b] - dist;
  if (!(overlap > 0)) return;  // a liquid bridge's pull is not a contact
  io::ContactPair c;
  c.id_i = p_.gid[a];
  c.id_j = p_.gid[b];
  c.x_i = p_.x[a];
  c.x_j = p_.x[a] - d;
  c.normal = d * (1.0 / dist);
  // The middle of the overlap, where the law puts the lever arms.
  c.point = p_.x[a] - (p_.radius[a] - 0.5 * overlap) * c.normal;
  c.force_normal = force_i.dot(c.normal);
  c.force_tangential = force_i - c.force_normal * c.normal;
  c.overlap = overlap;
  contact_pairs_.push_back(c);
}

void Simulation::check_state() const {
  double local[2] = {0.0, worst_overlap_};
  for (std::size_t i = 0; i < p_.n_local && local[0] == 0; ++i)
    if (!p_.x[i].allFinite() || !p_.v[i].allFinite() || !p_.omega[i].allFinite()) local[0] = 1.0;
  double global[2] = {0, 0};
  parallel::all_reduce(local, global, 2, parallel::Op::max, comm_);
  if (global[0] > 0) fail_non_finite();
  if (global[1] > 0) fail_overlap();
}

void Simulation::fail_non_finite() const {
  // The particle with the smallest id among those not finite, with its values from its owner.
  GlobalId mine = std::numeric_limits<GlobalId>::max(), first = mine;
  std::size_t at = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i)
    if ((!p_.x[i].allFinite() || !p_.v[i].allFinite() || !p_.omega[i].allFinite()) && p_.gid[i] < mine) {
      mine = p_.gid[i];
      at = i;
    }
  parallel::all_reduce(&mine, &first, 1, parallel::Op::min, comm_);
  double values[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  if (first == mine && mine != std::numeric_limits<GlobalId>::max())
    for (int d = 0; d < 3; ++d) {
      values[d] = p_.x[at][d];
      values[3 + d] = p_.v[at][d];
      values[6 + d] = p_.omega[at][d];
    }
  parallel::all_reduce(values, 9, parallel::Op::sum, comm_);
  char buf[768];
  std::snprintf(
      buf, sizeof buf,
      "%s: step %ld (t = %.9g s): particle %lld has a non-finite state (x = [%g, %g, %g] m, v = [%g, %g, %g] m/s, "
      "omega = [%g, %g, %g] rad/s): the run blew up; the time step dt = %g s (stability limit %g s) may be too "
      "large, or particles started on top of each other",
      config_.file.c_str(), step_, time_, static_cast<long long>(first), values[0], values[1], values[2], values[3],
      values[4], values[5], values[6], values[7], values[8], limits_.chosen, limits_.limit);
  throw parallel::CollectiveError(buf);
}

void Simulation::fail_overlap() const {
  const parallel::ValueRank worst = parallel::max_with_rank(worst_overlap_, rank_, comm_);
  std::int64_t ids[3] = {worst_a_, worst_b_, worst_step_};
  parallel::broadcast(ids, 3, worst.rank, comm_);
  const long at_step = static_cast<long>(ids[2]);
  std::string other = "particle " + std::to_string(ids[1]);
  if (ids[1] < 0) {
    const auto w = static_cast<std::size_t>(-1 - ids[1]);
    other = "wall " + std::to_string(w) +
            (w < config_.walls.size() && !config_.walls[w].wall.name.empty() ? " ('" + config_.walls[w].wall.name + "')"
                                                                             : std::string());
  }
  char buf[768];
  std::snprintf(
      buf, sizeof buf,
      "%s: step %ld (t = %.9g s): particle %lld and %s overlap by %.3g x the smaller radius, more than "
      "stop.max_overlap = %g: the state is broken (the time step dt = %g s, stability limit %g s, is too large "
      "for the contacts, or particles were placed on top of each other)",
      config_.file.c_str(), at_step, static_cast<double>(at_step) * limits_.chosen, static_cast<long long>(ids[0]),
      other.c_str(), worst.value, overlap_limit_, limits_.chosen, limits_.limit);
  throw parallel::CollectiveError(buf);
}

void Simulation::set_kick_factors() {
  const double half_dt = 0.5 * limits_.chosen;
  half_dt_inv_mass_.resize(p_.n_local);
  half_dt_inv_inertia_.resize(p_.n_local);
  for (std::size_t i = 0; i < p_.n_local; ++i) {
    half_dt_inv_mass_[i] = half_dt / p_.mass[i];
    half_dt_inv_inertia_[i] = half_dt / p_.inertia[i];
  }
}

void Simulation::predict_and_drift(double dt) {
  double moved2 = 0.0;
  bool non_finite = false;
  const std::size_t n = p_.n_local;
  if (half_dt_inv_mass_.size() != n) set_kick_factors();  // the locals changed outside a rebuild
  const bool since_rebuild = x_at_rebuild_.size() == n;
  half_kick_v_.resize(n);
  half_kick_omega_.resize(n);
  // The fields' data pointers held in locals: a store through one cannot change them, so they are not
  // reloaded from the vectors at every particle.
  Vec3* const x = p_.x.data();
  Vec3* const v = p_.v.data();
  Vec3* const omega = p_.omega.data();
  const Vec3* const force = p_.force.data();
  const Vec3* const torque = p_.torque.data();
  const Vec3* const x0 = x_at_rebuild_.data();
  const double* const hm = half_dt_inv_mass_.data();
  const double* const hi = half_dt_inv_inertia_.data();
  Vec3* const kick_v = half_kick_v_.data();
  Vec3* const kick_omega = half_kick_omega_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 dv = hm[i] * force[i];
    const Vec3 v_half = v[i] + dv;
    x[i] += dt * v_half;
    v[i] = v_half + dv;
    const double dt_inv_inertia = 2.0 * hi[i];  // dt / I, exactly
    omega[i] += dt_inv_inertia * torque[i];
    // The prediction dt/2 a(n) that correct() removes; recomputed in step() when a rebuild reorders the locals.
    kick_v[i] = dv;
    kick_omega[i] = hi[i] * torque[i];
    const double d2 = since_rebuild ? (x[i] - x0[i]).squaredNorm() : x[i].squaredNorm();
    if (d2 <= std::numeric_limits<double>::max())
      moved2 = std::max(moved2, d2);
    else
      non_finite = true;
  }
  max_moved2_ = since_rebuild ? moved2 : std::numeric_limits<double>::max();
  drift_non_finite_ = non_finite;
}

void Simulation::correct() {
  const std::size_t n = p_.n_local;
  Vec3* const v = p_.v.data();
  Vec3* const omega = p_.omega.data();
  const Vec3* const force = p_.force.data();
  const Vec3* const torque = p_.torque.data();
  const double* const hm = half_dt_inv_mass_.data();
  const double* const hi = half_dt_inv_inertia_.data();
  const Vec3* const kick_v = half_kick_v_.data();
  const Vec3* const kick_omega = half_kick_omega_.data();
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = (v[i] - kick_v[i]) + hm[i] * force[i];
    omega[i] = (omega[i] - kick_omega[i]) + hi[i] * torque[i];
  }
}

void Simulation::step() {
  const double dt = limits_.chosen;
  {
    ScopedTimer t(times_.integrate);
    predict_and_drift(dt);
  }
  time_ = static_cast<double>(step_ + 1) * dt;  // not accumulated: restarts and long runs keep exact times
  ++step_;
  bool due;
  {
    ScopedTimer t(times_.comm);
    due = rebuild_due();
  }
  if (due) {
    rebuild();
  } else {
    ScopedTimer t(times_.comm);
    comm_layer_->update_ghosts(p_);
  }
  if (due) {
    // The prediction dt/2 a(n) again, per local as it stands after migration and insertions (force and
    // torque travel with their particle; an inserted one has none). Without a rebuild the drift's stands.
    ScopedTimer t(times_.integrate);
    half_kick_v_.resize(p_.n_local);
    half_kick_omega_.resize(p_.n_local);
    for (std::size_t i = 0; i < p_.n_local; ++i) {
      half_kick_v_[i] = half_dt_inv_mass_[i] * p_.force[i];
      half_kick_omega_[i] = half_dt_inv_inertia_[i] * p_.torque[i];
    }
  }
  compute_forces();
  {
    ScopedTimer t(times_.integrate);
    correct();
  }
  has_stepped_ = true;
  {
    ScopedTimer t(times_.other);
    for (auto& h : hooks_) h(*this);
  }
}

void Simulation::run_steps(long n) {
  for (long k = 0; k < n; ++k) step();
}

void Simulation::add_body_force(BodyForce force) {
  force(p_, p_.n_local, time_);
  if (dimension_ == 2)
    for (std::size_t i = 0; i < p_.n_local; ++i) p_.force[i][2] = 0;
  body_forces_.push_back(std::move(force));
}

void Simulation::compute_forces() {
  worst_overlap_ = 0;
  recording_contacts_ = contacts_every_ > 0 && step_ % contacts_every_ == 0;
  if (recording_contacts_) {
    contact_pairs_.clear();
    contacts_step_ = step_;
  }
  {
    ScopedTimer t(times_.integrate);
    const std::size_t n = p_.size(), n_local = p_.n_local;
    const Vec3 g = config_.gravity;
    Vec3* const force = p_.force.data();
    Vec3* const torque = p_.torque.data();
    const double* const mass = p_.mass.data();
    for (std::size_t i = 0; i < n_local; ++i) {
      force[i] = mass[i] * g;
      torque[i] = Vec3::Zero();
    }
    for (std::size_t i = n_local; i < n; ++i) force[i] = torque[i] = Vec3::Zero();
    for (const auto& f : body_forces_) f(p_, p_.n_local, time_);
    if (dimension_ == 2)
      for (std::size_t i = 0; i < p_.n_local; ++i) p_.force[i][2] = 0;
  }
  // The contact kernels are compiled per feature set, so that a case without rolling resistance or
  // liquid bridges runs a loop without their branches (bitwise the same forces either way).
  if (rolling_ && bridging_)
    forces_with<contact::Features{true, true}>();
  else if (rolling_)
    forces_with<contact::Features{true, false}>();
  else if (bridging_)
    forces_with<contact::Features{false, true}>();
  else
    forces_with<contact::Features{false, false}>();
}

template <contact::Features F>
void Simulation::forces_with() {
  {
    ScopedTimer t(times_.pairs);
    const bool simd = config_.pair_kernel == io::CaseConfig::PairKernel::simd;
    if (config_.deterministic)
      simd ? pair_forces_batched<true, F>() : pair_forces<true, F>();
    else
      simd ? pair_forces_batched<false, F>() : pair_forces<false, F>();
  }
  {
    ScopedTimer t(times_.walls);
    wall_forces<F>();
  }
}

void Simulation::sum_pair_contributions() {
  for (std::size_t i = 0; i < p_.n_local; ++i) {
    for (Index e = gather_offset_[i]; e < gather_offset_[i + 1]; ++e) {
      const std::int64_t code = gather_entry_[static_cast<std::size_t>(e)];
      const auto k = static_cast<std::size_t>(code >> 1);
      if ((code & 1) == 0) {
        p_.force[i] += pair_force_[k];
        p_.torque[i] += pair_torque_i_[k];
      } else {
        p_.force[i] -= pair_force_[k];
        p_.torque[i] += pair_torque_j_[k];
      }
    }
  }
}

template <contact::Features F>
SANDSHOT_ALWAYS_INLINE contact::ContactForce Simulation::pair_contact(std::size_t a, std::size_t b, const Vec3& d, double r2,
                                               contact::ContactHistory& hist) const {
  const contact::PairLaw& l = law(p_.material[a], p_.material[b]);
  const auto g = l.pair_geometry(d, r2, p_.radius[a], p_.radius[b], inv_mass_[a], inv_mass_[b], inv_contact_inertia_[a],
                                 inv_contact_inertia_[b], p_.v[a] - p_.v[b], p_.omega[a], p_.omega[b]);
  return contact::evaluate_with<F>(l, g, hist, limits_.chosen);
}

template <bool Deterministic, contact::Features F>
void Simulation::pair_forces() {
  const std::size_t n_local = p_.n_local;
  if constexpr (Deterministic) {
    pair_force_.resize(pairs_.size());
    pair_torque_i_.resize(pairs_.size());
    pair_torque_j_.resize(pairs_.size());
  }
  for (std::size_t i = 0; i < n_local; ++i) {
    for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k) {
      // The pair is always evaluated with the smaller id as "i", so both ranks of a pair that
      // straddles ranks compute bit-identical values and keep identical histories.
      std::size_t a = i, b = static_cast<std::size_t>(pairs_.partner[k]);
      if (p_.gid[b] < p_.gid[a]) std::swap(a, b);
      const Vec3 d = (p_.x[a] - p_.x[b]) + (p_.image_shift[a] - p_.image_shift[b]);
      const double rsum = p_.radius[a] + p_.radius[b];
      const double r2 = d.squaredNorm();
      const double ra = p_.radius[a], rb = p_.radius[b];
      if (r2 >= rsum * rsum) {
        pairs_.release(static_cast<std::size_t>(k));
        // Apart: only a law that reaches beyond contact (a liquid bridge) acts; evaluate() gives its pull.
        bool bridged = false;
        if (F.bridge) {
          const double reach = rsum + law(p_.material[a], p_.material[b]).reach(ra * rb / rsum);
          bridged = r2 < reach * reach;
        }
        if (!bridged) {
          if constexpr (Deterministic) {
            const auto ku = static_cast<std::size_t>(k);
            pair_force_[ku] = pair_torque_i_[ku] = pair_torque_j_[ku] = Vec3::Zero();
          }
          continue;
        }
      }
      watch_overlap(a, b, r2);
      const auto res = pair_contact<F>(a, b, d, r2, pairs_.acquire(static_cast<std::size_t>(k)));
      if (recording_contacts_ && a < n_local) record_contact(a, b, d, r2, res.force_i);
      if constexpr (Deterministic) {
        pair_force_[static_cast<std::size_t>(k)] = res.force_i;
        pair_torque_i_[static_cast<std::size_t>(k)] = res.torque_i;
        pair_torque_j_[static_cast<std::size_t>(k)] = res.torque_j;
      } else {
        p_.force[a] += res.force_i;
        p_.force[b] -= res.force_i;
        p_.torque[a] += res.torque_i;
        p_.torque[b] += res.torque_j;
      }
    }
  }
  if constexpr (Deterministic) sum_pair_contributions();
}

// The pair loop of pair_forces with the law evaluated in SIMD batches (contact_batch.hpp): the same pairs
// in the same order, each contact's result bitwise the scalar law's, and the results summed in list
// order, so the forces are bitwise those of pair_forces.
// Aligned to a cache line: the step's hottest loop is in here, and where the linker happens to place it moved
// its speed by 2-3 % with the machine code unchanged.
template <bool Deterministic, contact::Features F>
[[gnu::aligned(64)]] void Simulation::pair_forces_batched() {
  const std::size_t n_local = p_.n_local;
  if constexpr (Deterministic) {
    pair_force_.resize(pairs_.size());
    pair_torque_i_.resize(pairs_.size());
    pair_torque_j_.resize(pairs_.size());
  }
  const auto opt = contact::BatchOptions::from(config_.model, limits_.chosen, F.rolling);
  contact::ContactBatch& batch = *batch_;
  batch.count = 0;
  // The fields in locals: after a store of a double GCC reloads the data pointer of every vector it reads.
  const Vec3* const x = p_.x.data();
  const Vec3* const shift = p_.image_shift.data();
  const double* const radius = p_.radius.data();
  const GlobalId* const gid = p_.gid.data();
  const std::int32_t* const material = p_.material.data();
  const double* const inv_mass = inv_mass_.data();
  const double* const inv_inertia = inv_contact_inertia_.data();
  const Vec3* const v = p_.v.data();
  const Vec3* const omega = p_.omega.data();
  const Index* const partner = pairs_.partner.data();
  const std::int32_t* const slot = pairs_.slot.data();
  const int nmat = nmat_;
  const auto flush = [&]() {
    contact::evaluate_pair_batch(law_table_, opt, batch);
    // Locals, not captures: a pointer in the closure is reloaded after every store (Eigen stores through SSE
    // vector types, which may alias anything).
    const Vec3* const pos = p_.x.data();
    const Vec3* const image = p_.image_shift.data();
    Vec3* const force_sum = p_.force.data();
    Vec3* const torque_sum = p_.torque.data();
    const std::int32_t* const slots = pairs_.slot.data();
    contact::ContactHistory* const pool = pairs_.pool.data();
    const std::size_t count = batch.count;
    const bool recording = recording_contacts_;
    for (std::size_t l = 0; l < count; ++l) {
      const auto a = static_cast<std::size_t>(batch_lanes_[l].a), b = static_cast<std::size_t>(batch_lanes_[l].b);
      const auto k = static_cast<std::size_t>(batch_lanes_[l].k);
      auto& hist = pool[static_cast<std::size_t>(slots[k])];  // acquired when staged
      Vec3 f, torque_i, torque_j;
      if (batch.apart[l] != 0.0) {
        // No overlap (a liquid bridge's reach, or a touch that rounds to zero): the scalar law decides.
        const Vec3 d = (pos[a] - pos[b]) + (image[a] - image[b]);
        const auto res = pair_contact<F>(a, b, d, d.squaredNorm(), hist);
        f = res.force_i, torque_i = res.torque_i, torque_j = res.torque_j;
      } else {
        hist = batch.history(l);
        f = batch.force(l), torque_i = batch.torque_i(l), torque_j = batch.torque_j(l);
        if (recording && a < n_local) {
          const Vec3 d = (pos[a] - pos[b]) + (image[a] - image[b]);
          record_contact(a, b, d, d.squaredNorm(), f);
        }
      }
      if constexpr (Deterministic) {
        pair_force_[k] = f;
        pair_torque_i_[k] = torque_i;
        pair_torque_j_[k] = torque_j;
      } else {
        force_sum[a] += f;
        force_sum[b] -= f;
        torque_sum[a] += torque_i;
        torque_sum[b] += torque_j;
      }
    }
    batch.count = 0;
  };
  // The entries are tested in chunks of 64, across particles (each entry's owner from pair_owner_: a loop per
  // particle mispredicts its exit, its trip count varying from particle to particle), and those in reach kept
  // without a branch per entry: in a bed about half the entries touch, in no pattern a predictor can learn.
  constexpr std::size_t chunk = 64;
  std::array<Index, chunk> hit_k, opened_k;
  std::array<Vec3, chunk> hit_d;
  std::array<double, chunk> hit_r2;
  static constexpr double sign_of_swap[2] = {1.0, -1.0};
  const Index* const owner = pair_owner_.data();
  const std::size_t entries = pairs_.size();
  for (std::size_t k0 = 0; k0 < entries; k0 += chunk) {
    const std::size_t k1 = std::min(k0 + chunk, entries);
    std::size_t hits = 0, opened = 0;
    for (std::size_t k = k0; k < k1; ++k) {
      const auto i = static_cast<std::size_t>(owner[k]);
      const auto j = static_cast<std::size_t>(partner[k]);
      const Vec3 d = (x[i] - x[j]) + (shift[i] - shift[j]);
      const double ri = radius[i], rj = radius[j];
      const double rsum = ri + rj;
      const double r2 = d.squaredNorm();
      bool in_reach = !(r2 >= rsum * rsum);
      if constexpr (F.bridge) {
        if (!in_reach) {
          const double reach = rsum + law(material[i], material[j]).reach(ri * rj / rsum);
          in_reach = r2 < reach * reach;
        }
      }
      hit_k[hits] = static_cast<Index>(k);
      hit_d[hits] = d;
      hit_r2[hits] = r2;
      hits += in_reach ? 1 : 0;
      if constexpr (Deterministic) pair_force_[k] = pair_torque_i_[k] = pair_torque_j_[k] = Vec3::Zero();  // the flush overwrites those in reach
      // A contact that opened (out of reach, with a history) gives its history back. Collected the same
      // way: any branch here, however rare its call, GCC turns into a branch on in_reach.
      opened_k[opened] = static_cast<Index>(k);
      opened += static_cast<std::size_t>(slot[k] >= 0) & static_cast<std::size_t>(!in_reach);
    }
    for (std::size_t o = 0; o < opened; ++o) pairs_.release(static_cast<std::size_t>(opened_k[o]));
    for (std::size_t h = 0; h < hits; ++h) {
      const Index k = hit_k[h];
      const auto i = static_cast<std::size_t>(owner[k]);
      const auto j = static_cast<std::size_t>(partner[k]);
      // The pair is evaluated with the smaller id as "a" (both ranks of a pair that straddles ranks then
      // compute the same bits), chosen without a branch: which of i and j it is is a coin toss too.
      // Seen from i, (x_i - x_j) + (s_i - s_j) is exactly minus the vector seen from j (IEEE subtraction
      // and addition are antisymmetric), so d is bitwise (x_a - x_b) + (s_a - s_b).
      // (A mask, not `swap ? j : i`, which GCC compiles to a branch.)
      const bool swap = gid[j] < gid[i];
      const std::size_t a = i ^ ((i ^ j) & (std::size_t{0} - swap)), b = i ^ j ^ a;
      const Vec3 d = hit_d[h] * sign_of_swap[swap];
      watch_overlap(a, b, hit_r2[h]);
      batch_lanes_[batch.count] = {k, static_cast<Index>(a), static_cast<Index>(b)};
      batch.push(d, radius[a], radius[b], inv_mass[a], inv_mass[b], inv_inertia[a], inv_inertia[b], v[a] - v[b],
                 omega[a], omega[b], material[a] * nmat + material[b], pairs_.acquire(static_cast<std::size_t>(k)));
      if (batch.full()) flush();
    }
  }
  flush();
  if constexpr (Deterministic) sum_pair_contributions();
}

template <contact::Features F>
void Simulation::wall_forces() {
  const double dt = limits_.chosen;
  const auto& walls = walls_.walls();
  Vec3 seen_point[16];
  int seen_wall[16];
  for (std::size_t i = 0; i < p_.n_local; ++i) {
    int seen = 0;
    for (Index k = wall_list_.offset[i]; k < wall_list_.offset[i + 1]; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      auto& hist = wall_list_.history[ku];
      const auto& wall = walls[static_cast<std::size_t>(wall_list_.wall[ku])];
      if (!wall.active(time_)) {
        hist = contact::ContactHistory{};
        continue;
      }
      const auto& prim = wall.primitives[static_cast<std::size_t>(wall_list_.primitive[ku])];
      const auto cp = geometry::closest_point(prim, wall.displacement(time_), p_.x[i]);
      const double r = p_.radius[i];
      const double overlap = r - cp.distance;
      const auto& pw_law = law(p_.material[i], wall.material);
      // Apart (overlap <= 0): only a law that reaches this far beyond contact acts (a wall's R_eq is R).
      if (overlap <= 0 && !(pw_law.beyond_contact() && -overlap < pw_law.reach(r))) {
        hist = contact::ContactHistory{};
        continue;
      }
      // A mesh edge or vertex shared by several primitives is one contact, not several.
      bool duplicate = false;
      for (int s = 0; s < seen; ++s)
        duplicate = duplicate || (seen_wall[s] == wall_list_.wall[ku] && (seen_point[s] - cp.point).squaredNorm() < 1e-18 * r * r);
      if (duplicate) {
        hist = contact::ContactHistory{};
        continue;
      }
      if (seen < 16) {
        seen_point[seen] = cp.point;
        seen_wall[seen++] = wall_list_.wall[ku];
      }
      const auto g = pw_law.wall_geometry(cp.normal, overlap, cp.distance, r, p_.mass[i], p_.inertia[i],
                                          p_.v[i] - wall.velocity, p_.omega[i]);
      if (overlap > overlap_limit_ * r)
        note_overlap(p_.gid[i], -1 - static_cast<GlobalId>(wall_list_.wall[ku]), overlap / r);
      const auto res = contact::evaluate_with<F>(pw_law, g, hist, dt);
      p_.force[i] += res.force_i;
      p_.torque[i] += res.torque_i;
    }
  }
}

std::size_t Simulation::global_count() const {
  unsigned long n = p_.n_local;
  parallel::all_reduce(&n, 1, parallel::Op::sum, comm_);
  return n;
}

double Simulation::kinetic_energy() const {
  double e = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i)
    e += 0.5 * p_.mass[i] * p_.v[i].squaredNorm() + 0.5 * p_.inertia[i] * p_.omega[i].squaredNorm();
  parallel::all_reduce(&e, 1, parallel::Op::sum, comm_);
  return e;
}

double Simulation::translational_kinetic_energy() const {
  double e = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i) e += 0.5 * p_.mass[i] * p_.v[i].squaredNorm();
  parallel::all_reduce(&e, 1, parallel::Op::sum, comm_);
  return e;
}

double Simulation::max_overlap_ratio() const {
  double worst = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i)
    for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(pairs_.partner[k]);
      const Vec3 d = (p_.x[i] + p_.image_shift[i]) - (p_.x[j] + p_.image_shift[j]);
      const double ov = p_.radius[i] + p_.radius[j] - d.norm();
      if (ov > 0) worst = std::max(worst, ov / std::min(p_.radius[i], p_.radius[j]));
    }
  for (std::size_t i = 0; i < p_.n_local; ++i)
    for (Index k = wall_list_.offset[i]; k < wall_list_.offset[i + 1]; ++k) {
      const auto& wall = walls_.walls()[static_cast<std::size_t>(wall_list_.wall[k])];
      if (!wall.active(time_)) continue;
      const auto cp = geometry::closest_point(wall.primitives[static_cast<std::size_t>(wall_list_.primitive[k])],
                                              wall.displacement(time_), p_.x[i]);
      worst = std::max(worst, (p_.radius[i] - cp.distance) / p_.radius[i]);
    }
  parallel::all_reduce(&worst, 1, parallel::Op::max, comm_);
  return worst;
}

std::size_t Simulation::contacts() const {
  unsigned long n = 0;
  for (std::size_t i = 0; i < p_.n_local; ++i)
    for (Index k = pairs_.offset[i]; k < pairs_.offset[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(pairs_.partner[k]);
      if (j >= p_.n_local && p_.gid[j] < p_.gid[i]) continue;  // a cross-rank pair is listed on both sides
      const Vec3 d = (p_.x[i] + p_.image_shift[i]) - (p_.x[j] + p_.image_shift[j]);
      if (d.squaredNorm() < (p_.radius[i] + p_.radius[j]) * (p_.radius[i] + p_.radius[j])) ++n;
    }
  parallel::all_reduce(&n, 1, parallel::Op::sum, comm_);
  return n;
}

std::vector<ParticleState> Simulation::gather() const {
  std::vector<ParticleState> mine(p_.n_local);
  for (std::size_t i = 0; i < p_.n_local; ++i)
    mine[i] = {p_.gid[i], p_.x[i], p_.v[i], p_.omega[i], p_.force[i], p_.torque[i], p_.radius[i], p_.mass[i], p_.material[i]};
  auto all = parallel::all_gathered(mine, comm_);
  std::sort(all.begin(), all.end(), [](const ParticleState& a, const ParticleState& b) { return a.id < b.id; });
  return all;
}

}  // namespace sandshot::engine
