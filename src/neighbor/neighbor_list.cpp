#include <sandshot/neighbor/neighbor_list.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sandshot::neighbor {

const ContactHistory* HistoryRecords::find(Index owner, GlobalId key) const {
  for (Index k = offset[owner]; k < offset[owner + 1]; ++k)
    if (partner_key[k] == key) return &history[k];
  return nullptr;
}

void HistoryRecords::permute(const std::vector<Index>& order) {
  // One array at a time, so that at most one array is held twice (not the whole record set). The
  // result holds only the records of the kept owners (migrate() appends received ones after them).
  std::vector<Index> out_offset(order.size() + 1, 0);
  for (std::size_t k = 0; k < order.size(); ++k) out_offset[k + 1] = out_offset[k] + static_cast<Index>(count(order[k]));
  {
    std::vector<GlobalId> out(static_cast<std::size_t>(out_offset.back()));
    for (std::size_t k = 0; k < order.size(); ++k)
      std::copy(partner_key.begin() + offset[order[k]], partner_key.begin() + offset[order[k] + 1],
                out.begin() + out_offset[k]);
    partner_key.swap(out);
  }
  {
    std::vector<ContactHistory> out(static_cast<std::size_t>(out_offset.back()));
    for (std::size_t k = 0; k < order.size(); ++k)
      std::copy(history.begin() + offset[order[k]], history.begin() + offset[order[k] + 1], out.begin() + out_offset[k]);
    history.swap(out);
  }
  offset.swap(out_offset);
}

namespace {
bool is_zero(const ContactHistory& h) {
  return h.tangential.squaredNorm() == 0.0 && h.rolling.squaredNorm() == 0.0 && h.normal_force == 0.0;
}
}  // namespace

HistoryRecords export_history(const ParticleStore& p, const PairList& pairs, const WallList& walls) {
  const std::size_t n = p.n_local;
  // Count first, then fill: each pair is recorded with every local particle in it.
  std::vector<Index> count(n + 1, 0);
  const bool have_pairs = pairs.offset.size() == n + 1;
  const bool have_walls = walls.offset.size() == n + 1;
  if (have_pairs) {
    for (std::size_t i = 0; i < n; ++i)
      for (Index k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k) {
        if (is_zero(pairs.history(static_cast<std::size_t>(k)))) continue;
        ++count[i];
        const auto j = static_cast<std::size_t>(pairs.partner[k]);
        if (j < n) ++count[j];
      }
  }
  if (have_walls)
    for (std::size_t i = 0; i < n; ++i)
      for (Index k = walls.offset[i]; k < walls.offset[i + 1]; ++k)
        if (!is_zero(walls.history[k])) ++count[i];
  HistoryRecords rec;
  rec.offset.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) rec.offset[i + 1] = rec.offset[i] + count[i];
  rec.partner_key.resize(static_cast<std::size_t>(rec.offset[n]));
  rec.history.resize(rec.partner_key.size());
  std::vector<Index> fill(rec.offset.begin(), rec.offset.end() - 1);
  if (have_pairs) {
    for (std::size_t i = 0; i < n; ++i)
      for (Index k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k) {
        const ContactHistory& h = pairs.history(static_cast<std::size_t>(k));
        if (is_zero(h)) continue;
        const auto j = static_cast<std::size_t>(pairs.partner[k]);
        rec.partner_key[fill[i]] = p.gid[j];
        rec.history[fill[i]++] = h;
        if (j < n) {
          rec.partner_key[fill[j]] = p.gid[i];
          rec.history[fill[j]++] = h;
        }
      }
  }
  if (have_walls)
    for (std::size_t i = 0; i < n; ++i)
      for (Index k = walls.offset[i]; k < walls.offset[i + 1]; ++k) {
        if (is_zero(walls.history[k])) continue;
        rec.partner_key[fill[i]] = wall_key(walls.wall[k], walls.primitive[k]);
        rec.history[fill[i]++] = walls.history[k];
      }
  return rec;
}

void CellGrid::setup(const Vec3& box_lo, const Vec3& box_hi, double cell_size, int dimension) {
  lo = box_lo;
  for (int d = 0; d < 3; ++d) {
    const double extent = box_hi[d] - box_lo[d];
    if (d == 2 && dimension == 2) {
      n[d] = 1;
      inv_size[d] = 0.0;
      continue;
    }
    n[d] = std::max(1, static_cast<int>(std::floor(extent / cell_size)));
    inv_size[d] = n[d] / std::max(extent, 1e-300);
  }
  const double cells = static_cast<double>(n[0]) * n[1] * n[2];
  if (cells > 2.0e8) throw std::runtime_error("cell grid too large: " + std::to_string(cells) + " cells");
}

int CellGrid::cell_of(const Vec3& x) const {
  int c[3];
  for (int d = 0; d < 3; ++d) {
    const int k = static_cast<int>(std::floor((x[d] - lo[d]) * inv_size[d]));
    c[d] = std::clamp(k, 0, n[d] - 1);
  }
  return (c[2] * n[1] + c[1]) * n[0] + c[0];
}

void CellGrid::bin(const std::vector<Vec3>& positions, std::size_t count) {
  bin(positions, nullptr, count);
}

void CellGrid::bin(const std::vector<Vec3>& positions, const std::vector<Vec3>* shift, std::size_t count) {
  const std::size_t cells = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  start.assign(cells + 1, 0);
  std::vector<int> cell(count);
  for (std::size_t i = 0; i < count; ++i) {
    cell[i] = cell_of(shift ? Vec3(positions[i] + (*shift)[i]) : positions[i]);
    ++start[static_cast<std::size_t>(cell[i]) + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
  items.resize(count);
  std::vector<Index> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < count; ++i) items[fill[cell[i]]++] = static_cast<Index>(i);
}

BuildStats build_lists(const ParticleStore& p, int dimension, double skin, double range,
                       const geometry::WallSet& walls, double time, const HistoryRecords& records, CellGrid& grid,
                       PairList& pairs, WallList& wall_list) {
  const std::size_t n_local = p.n_local, n_all = p.size();
  // Positions of images: owner position plus periodic shift, formed where needed (no copy of all
  // positions: at a million particles that is 24 MB held through the build).
  const auto pos = [&p](std::size_t i) -> Vec3 { return p.x[i] + p.image_shift[i]; };
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  double r_max = 0;
  for (std::size_t i = 0; i < n_all; ++i) {
    const Vec3 xi = pos(i);
    lo = lo.cwiseMin(xi);
    hi = hi.cwiseMax(xi);
    r_max = std::max(r_max, p.radius[i]);
  }
  pairs.offset.assign(n_local + 1, 0);
  pairs.partner.clear();
  pairs.slot.clear();
  pairs.pool.clear();
  pairs.free_slots.clear();
  BuildStats stats;
  if (n_all > 0) {
    const double cutoff = 2 * r_max + range + skin;
    grid.setup(lo, hi + Vec3::Constant(1e-12), cutoff, dimension);
    grid.bin(p.x, &p.image_shift, n_all);
    const int zr = dimension == 2 ? 0 : 1;
    std::size_t touching = 0;  // entries within the law's reach now (a bridge's range included)
    for (std::size_t i = 0; i < n_local; ++i) {
      const Vec3 xi = pos(i);
      int ci[3];
      for (int d = 0; d < 3; ++d)
        ci[d] = std::clamp(static_cast<int>(std::floor((xi[d] - grid.lo[d]) * grid.inv_size[d])), 0, grid.n[d] - 1);
      const std::size_t first = pairs.partner.size();
      const int x_lo = std::max(ci[0] - 1, 0), x_hi = std::min(ci[0] + 1, grid.n[0] - 1);
      const double ri = p.radius[i];
      for (int dz = -zr; dz <= zr; ++dz) {
        const int cz = ci[2] + dz;
        if (cz < 0 || cz >= grid.n[2]) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int cy = ci[1] + dy;
          if (cy < 0 || cy >= grid.n[1]) continue;
          // The three cells of a row (x - 1, x, x + 1) are consecutive in the grid, so their particles are one
          // range of items: the same candidates in the same order as cell by cell.
          const int row = (cz * grid.n[1] + cy) * grid.n[0];
          const Index s_end = grid.start[row + x_hi + 1];
          for (Index s = grid.start[row + x_lo]; s < s_end; ++s) {
            const auto j = static_cast<std::size_t>(grid.items[s]);
            if (j < n_local && j <= i) continue;
            const double reach = ri + p.radius[j] + range + skin;
            const double r2 = (pos(j) - xi).squaredNorm();
            if (r2 < reach * reach) {
              pairs.partner.push_back(static_cast<Index>(j));
              const double touch = reach - skin;
              touching += r2 < touch * touch ? 1 : 0;
            }
          }
        }
      }
      // Sorted partners: deterministic order independent of cell traversal.
      std::sort(pairs.partner.begin() + static_cast<std::ptrdiff_t>(first), pairs.partner.end());
      pairs.offset[i + 1] = static_cast<Index>(pairs.partner.size());
    }
    pairs.partner.shrink_to_fit();  // drop the slack of growing by push_back
    pairs.slot.assign(pairs.partner.size(), -1);
    // Room for the pairs evaluated now and a margin for those that close before the next rebuild, so that
    // the pool does not grow by doubling (which holds the old and new buffers at once: the memory peak);
    // capacity not yet written to is not resident.
    pairs.pool.reserve(touching + touching / 4 + 64);
    const bool have_records = records.offset.size() == n_local + 1;
    if (have_records) {
      for (std::size_t i = 0; i < n_local; ++i)
        for (Index k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k)
          if (const ContactHistory* h = records.find(static_cast<Index>(i), p.gid[pairs.partner[k]]))
            pairs.acquire(static_cast<std::size_t>(k)) = *h;
    }
  }
  stats.pairs = pairs.partner.size();

  wall_list.offset.assign(n_local + 1, 0);
  wall_list.wall.clear();
  wall_list.primitive.clear();
  wall_list.history.clear();
  std::vector<geometry::WallSet::Candidate> cand;
  const bool have_records = records.offset.size() == n_local + 1;
  for (std::size_t i = 0; i < n_local; ++i) {
    cand.clear();
    walls.candidates(p.x[i], p.radius[i] + range + skin, time, cand);
    for (const auto& c : cand) {
      wall_list.wall.push_back(c.wall);
      wall_list.primitive.push_back(c.primitive);
      const ContactHistory* h =
          have_records ? records.find(static_cast<Index>(i), wall_key(c.wall, c.primitive)) : nullptr;
      wall_list.history.push_back(h ? *h : ContactHistory{});
    }
    wall_list.offset[i + 1] = static_cast<Index>(wall_list.wall.size());
  }
  stats.wall_entries = wall_list.wall.size();
  return stats;
}

std::vector<std::array<GlobalId, 3>> brute_force_pairs(const ParticleStore& p, double skin, double range) {
  std::vector<std::array<GlobalId, 3>> out;
  for (std::size_t i = 0; i < p.n_local; ++i)
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (j < p.n_local && j <= i) continue;
      const double reach = p.radius[i] + p.radius[j] + range + skin;
      const Vec3 d = (p.x[i] + p.image_shift[i]) - (p.x[j] + p.image_shift[j]);
      if (d.squaredNorm() >= reach * reach) continue;
      if (j < p.n_local)
        out.push_back({std::min(p.gid[i], p.gid[j]), std::max(p.gid[i], p.gid[j]), 0});
      else
        out.push_back({p.gid[i], p.gid[j], 1});
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::array<GlobalId, 3>> list_entries(const ParticleStore& p, const PairList& pairs) {
  std::vector<std::array<GlobalId, 3>> out;
  for (std::size_t i = 0; i < p.n_local; ++i)
    for (Index k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(pairs.partner[k]);
      if (j < p.n_local)
        out.push_back({std::min(p.gid[i], p.gid[j]), std::max(p.gid[i], p.gid[j]), 0});
      else
        out.push_back({p.gid[i], p.gid[j], 1});
    }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace sandshot::neighbor
