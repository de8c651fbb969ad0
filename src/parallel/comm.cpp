#include <sandshot/parallel/comm.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>

namespace sandshot::parallel {
namespace {

template <class T>
void put(std::vector<char>& buf, const T& value) {
  const std::size_t at = buf.size();
  buf.resize(at + sizeof(T));
  std::memcpy(buf.data() + at, &value, sizeof(T));
}
template <class T>
T get(const char*& cursor) {
  T value;
  std::memcpy(static_cast<void*>(&value), cursor, sizeof(T));
  cursor += sizeof(T);
  return value;
}

// Exchange byte buffers with a fixed, symmetric set of partner ranks (ascending).
void exchange(MPI_Comm comm, const std::vector<int>& ranks, std::vector<std::vector<char>>& send,
              std::vector<std::vector<char>>& recv, bool sizes_known, Traffic& traffic) {
  const std::size_t n = ranks.size();
  ++traffic.calls;
  traffic.messages += static_cast<long>((sizes_known ? 1 : 2) * n);
  for (std::size_t k = 0; k < n; ++k)
    traffic.bytes += static_cast<long>(send[k].size() + (sizes_known ? 0 : sizeof(unsigned long)));
  std::vector<MPI_Request> req;
  req.reserve(2 * n);
  if (!sizes_known) {
    std::vector<unsigned long> out(n), in(n);
    for (std::size_t k = 0; k < n; ++k) out[k] = send[k].size();
    for (std::size_t k = 0; k < n; ++k) {
      req.emplace_back();
      MPI_Irecv(&in[k], 1, MPI_UNSIGNED_LONG, ranks[k], 11, comm, &req.back());
    }
    for (std::size_t k = 0; k < n; ++k) {
      req.emplace_back();
      MPI_Isend(&out[k], 1, MPI_UNSIGNED_LONG, ranks[k], 11, comm, &req.back());
    }
    MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
    req.clear();
    for (std::size_t k = 0; k < n; ++k) recv[k].resize(in[k]);
  }
  for (std::size_t k = 0; k < n; ++k) {
    req.emplace_back();
    MPI_Irecv(recv[k].data(), static_cast<int>(recv[k].size()), MPI_BYTE, ranks[k], 12, comm, &req.back());
  }
  for (std::size_t k = 0; k < n; ++k) {
    req.emplace_back();
    MPI_Isend(send[k].data(), static_cast<int>(send[k].size()), MPI_BYTE, ranks[k], 12, comm, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

// Bytes of one particle's fields in a migration message (before its history records), of one history
// record (its partner key and fields), and of one ghost in a ghost-build message (its fields and its image shift).
constexpr std::size_t migrate_record_bytes() { return phase_bytes(kParticleFields, in_migrate); }
constexpr std::size_t history_record_bytes() { return sizeof(GlobalId) + phase_bytes(kHistoryFields, in_migrate); }
constexpr std::size_t ghost_record_bytes() { return phase_bytes(kParticleFields, in_ghost) + sizeof(Vec3); }

}  // namespace

MigrateStats Comm::migrate(ParticleStore& p, neighbor::HistoryRecords& records) {
  if (p.n_ghost != 0) p.clear_ghosts();
  MigrateStats stats;
  const Vec3 lo = dec_.lo(), hi = dec_.hi(), len = dec_.length();
  const int dims = dec_.dimension() == 2 ? 2 : 3;
  const int nranks = dec_.size(), me = dec_.rank();
  std::vector<std::vector<char>> out(static_cast<std::size_t>(nranks));
  std::vector<char> keep(p.n_local, 1);
  for (std::size_t i = 0; i < p.n_local; ++i) {
    Vec3& x = p.x[i];
    bool inside = true;
    for (int d = 0; d < dims; ++d) {
      if (dec_.periodic()[d]) {
        // Wrap into [lo, hi): a step moves a particle far less than a period.
        if (x[d] >= hi[d]) x[d] -= len[d];
        else if (x[d] < lo[d]) x[d] += len[d];
        if (x[d] >= hi[d] || x[d] < lo[d]) x[d] = lo[d] + std::fmod(std::fmod(x[d] - lo[d], len[d]) + len[d], len[d]);
      } else if (x[d] < lo[d] || x[d] > hi[d] || !std::isfinite(x[d])) {
        inside = false;
      }
    }
    if (!inside) {
      keep[i] = 0;
      ++stats.lost;
      continue;
    }
    if (nranks == 1) continue;  // every block is mine
    const int dest = dec_.owner(dec_.block_of(x));
    if (dest == me) continue;
    keep[i] = 0;
    ++stats.sent;
    auto& buf = out[static_cast<std::size_t>(dest)];
#define SANDSHOT_PUT_FIELD(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_migrate)) put(buf, p.name[i]);
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_PUT_FIELD)
#undef SANDSHOT_PUT_FIELD
    const auto idx = static_cast<Index>(i);
    put(buf, static_cast<std::uint32_t>(records.count(idx)));
    for (Index r = records.offset[idx]; r < records.offset[idx + 1]; ++r) {
      put(buf, records.partner_key[r]);
      const contact::ContactHistory& h = records.history[r];
#define SANDSHOT_PUT_HISTORY(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_migrate)) put(buf, h.name);
      SANDSHOT_HISTORY_FIELDS(SANDSHOT_PUT_HISTORY)
#undef SANDSHOT_PUT_HISTORY
    }
  }
  // Keep the records of the particles that stay, in their new local order (nothing to do when all stay).
  if (stats.sent + stats.lost > 0) {
    std::vector<Index> order;
    for (std::size_t i = 0; i < p.n_local; ++i)
      if (keep[i]) order.push_back(static_cast<Index>(i));
    records.permute(order);
    p.compact_locals(keep);
  }
  if (nranks > 1) {
    std::vector<int> send_counts(static_cast<std::size_t>(nranks)), recv_counts(static_cast<std::size_t>(nranks));
    for (int r = 0; r < nranks; ++r) send_counts[r] = static_cast<int>(out[r].size());
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, dec_.comm());
    std::vector<int> sdispl(static_cast<std::size_t>(nranks) + 1, 0), rdispl(static_cast<std::size_t>(nranks) + 1, 0);
    for (int r = 0; r < nranks; ++r) {
      sdispl[r + 1] = sdispl[r] + send_counts[r];
      rdispl[r + 1] = rdispl[r] + recv_counts[r];
    }
    std::vector<char> sendbuf(static_cast<std::size_t>(sdispl[nranks])), recvbuf(static_cast<std::size_t>(rdispl[nranks]));
    for (int r = 0; r < nranks; ++r)
      if (!out[r].empty()) std::memcpy(sendbuf.data() + sdispl[r], out[r].data(), out[r].size());
    MPI_Alltoallv(sendbuf.data(), send_counts.data(), sdispl.data(), MPI_BYTE, recvbuf.data(), recv_counts.data(),
                  rdispl.data(), MPI_BYTE, dec_.comm());
    ++traffic_.migrate.calls;
    traffic_.migrate.messages += 2;  // the two collectives
    traffic_.migrate.bytes += static_cast<long>(nranks * sizeof(int)) + sdispl[nranks];
    const char* cur = recvbuf.data();
    const char* end = recvbuf.data() + recvbuf.size();
    {
      // Count the arrivals first, so that the fields grow once to their size, not by doubling.
      std::size_t arriving = 0;
      for (const char* c = cur; c < end; ++arriving) {
        c += migrate_record_bytes();
        std::uint32_t nrec;
        std::memcpy(&nrec, c, sizeof nrec);
        c += sizeof nrec + nrec * history_record_bytes();
      }
      p.reserve(p.n_local + arriving);
    }
    while (cur < end) {
      const std::size_t i = p.n_local;
      p.resize(i + 1);
      p.n_local = i + 1;
#define SANDSHOT_GET_FIELD(type, name, unit, phases, meaning) \
  p.name[i] = has_phase(phases, in_migrate) ? get<type>(cur) : field_zero<type>();
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_GET_FIELD)
#undef SANDSHOT_GET_FIELD
      const auto nrec = get<std::uint32_t>(cur);
      for (std::uint32_t r = 0; r < nrec; ++r) {
        records.partner_key.push_back(get<GlobalId>(cur));
        contact::ContactHistory h{};
#define SANDSHOT_GET_HISTORY(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_migrate)) h.name = get<type>(cur);
        SANDSHOT_HISTORY_FIELDS(SANDSHOT_GET_HISTORY)
#undef SANDSHOT_GET_HISTORY
        records.history.push_back(h);
      }
      records.offset.push_back(static_cast<Index>(records.partner_key.size()));
      ++stats.received;
    }
  }
  return stats;
}

void Comm::refresh_plan() {
  if (plan_version_ == dec_.owners_version()) return;
  plan_version_ = dec_.owners_version();
  const int me = dec_.rank();
  block_first_.assign(dec_.block_count(), -1);
  block_count_.assign(dec_.block_count(), 0);
  block_target_.clear();
  // Partners are symmetric: a rank I send ghosts to has blocks next to mine, so it sends to me too
  // (possibly nothing). Collect all ranks owning blocks adjacent to any of my blocks. One rank has none.
  std::set<int> partner_ranks;
  if (dec_.size() > 1) {
    std::vector<std::pair<int, Vec3>> nbrs;
    for (std::size_t b = 0; b < dec_.block_count(); ++b) {
      if (dec_.owner(static_cast<int>(b)) != me) continue;
      dec_.neighbours(static_cast<int>(b), nbrs);
      for (const auto& [nb, s] : nbrs) {
        const int r = dec_.owner(nb);
        if (r != me) partner_ranks.insert(r);
      }
    }
  }
  adjacent_.assign(partner_ranks.begin(), partner_ranks.end());
}

void Comm::build_ghosts(ParticleStore& p) {
  if (p.n_ghost != 0) p.clear_ghosts();
  const int me = dec_.rank();
  refresh_plan();
  // Which (rank, shift) targets each occupied block of mine has (kept until the owner map changes).
  std::map<int, Target> by_rank;
  std::vector<std::pair<int, Vec3>> nbrs;
  std::vector<int> block(p.n_local);
  for (std::size_t i = 0; i < p.n_local; ++i) block[i] = dec_.block_of(p.x[i]);
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const auto b = static_cast<std::size_t>(block[i]);
    if (block_first_[b] >= 0) continue;
    block_first_[b] = static_cast<std::int32_t>(block_target_.size());
    dec_.neighbours(block[i], nbrs);
    for (const auto& [nb, s] : nbrs) {
      const int dest = dec_.owner(nb);
      if (dest == me && s.squaredNorm() == 0.0) continue;
      const Vec3 shift = -s;
      bool dup = false;
      for (std::int32_t t = block_first_[b]; t < static_cast<std::int32_t>(block_target_.size()); ++t)
        dup = dup || (block_target_[static_cast<std::size_t>(t)].first == dest && block_target_[static_cast<std::size_t>(t)].second == shift);
      if (!dup) block_target_.emplace_back(dest, shift);
    }
    block_count_[b] = static_cast<std::int32_t>(block_target_.size()) - block_first_[b];
  }
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const auto b = static_cast<std::size_t>(block[i]);
    for (std::int32_t t = block_first_[b]; t < block_first_[b] + block_count_[b]; ++t) {
      const auto& [dest, shift] = block_target_[static_cast<std::size_t>(t)];
      Target& tg = by_rank[dest];
      tg.rank = dest;
      tg.index.push_back(static_cast<Index>(i));
      tg.shift.push_back(shift);
    }
  }
  std::set<int> partner_ranks(adjacent_.begin(), adjacent_.end());
  send_.clear();
  for (auto& [r, t] : by_rank) {
    if (r != me) partner_ranks.insert(r);
    send_.push_back(std::move(t));
  }
  // Self-copies (periodic images on this rank) are handled in rank order like the others.
  partners_.assign(partner_ranks.begin(), partner_ranks.end());
  const std::vector<int>& ranks = partners_;
  std::vector<std::vector<char>> sbuf(ranks.size()), rbuf(ranks.size());
  const Target* self = nullptr;
  for (const Target& t : send_) {
    if (t.rank == me) {
      self = &t;
      continue;
    }
    const auto k = static_cast<std::size_t>(std::lower_bound(ranks.begin(), ranks.end(), t.rank) - ranks.begin());
    auto& buf = sbuf[k];
    for (std::size_t m = 0; m < t.index.size(); ++m) {
      const auto i = static_cast<std::size_t>(t.index[m]);
#define SANDSHOT_PUT_GHOST(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_ghost)) put(buf, p.name[i]);
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_PUT_GHOST)
#undef SANDSHOT_PUT_GHOST
      put(buf, t.shift[m]);
    }
  }
  if (!ranks.empty()) exchange(dec_.comm(), ranks, sbuf, rbuf, false, traffic_.ghost_build);
  {
    // All ghosts at once: the fields grow to their size, not by doubling (twice the locals' memory).
    std::size_t ghosts = self ? self->index.size() : 0;
    for (const auto& buf : rbuf) ghosts += buf.size() / ghost_record_bytes();
    p.reserve(p.n_local + ghosts);
  }
  // Unpack in ascending source rank, self at its place in that order.
  recv_rank_.clear();
  recv_count_.clear();
  auto append_self = [&]() {
    if (!self) return;
    const std::size_t base = p.size();
    p.resize(base + self->index.size());
    for (std::size_t m = 0; m < self->index.size(); ++m) {
      const auto i = static_cast<std::size_t>(self->index[m]);
      const std::size_t g = base + m;
#define SANDSHOT_COPY_GHOST(type, name, unit, phases, meaning) \
  p.name[g] = has_phase(phases, in_ghost) ? p.name[i] : field_zero<type>();
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_COPY_GHOST)
#undef SANDSHOT_COPY_GHOST
      p.image_shift[g] = self->shift[m];
    }
    p.n_ghost += self->index.size();
    recv_rank_.push_back(me);
    recv_count_.push_back(self->index.size());
  };
  bool self_done = false;
  for (std::size_t k = 0; k < ranks.size(); ++k) {
    if (!self_done && ranks[k] > me) {
      append_self();
      self_done = true;
    }
    const char* cur = rbuf[k].data();
    const char* end = cur + rbuf[k].size();
    std::size_t count = 0;
    while (cur < end) {
      const std::size_t g = p.size();
      p.resize(g + 1);
#define SANDSHOT_GET_GHOST(type, name, unit, phases, meaning) \
  p.name[g] = has_phase(phases, in_ghost) ? get<type>(cur) : field_zero<type>();
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_GET_GHOST)
#undef SANDSHOT_GET_GHOST
      p.image_shift[g] = get<Vec3>(cur);
      ++p.n_ghost;
      ++count;
    }
    recv_rank_.push_back(ranks[k]);
    recv_count_.push_back(count);
  }
  if (!self_done) append_self();
  recv_total_ = p.n_ghost;
}

void Comm::update_ghosts(ParticleStore& p) {
  const int me = dec_.rank();
  const std::vector<int>& ranks = partners_;
  // The buffers are kept from step to step (their size changes only at a rebuild): no allocation per step.
  std::vector<std::vector<char>>& sbuf = send_buf_;
  std::vector<std::vector<char>>& rbuf = recv_buf_;
  sbuf.resize(ranks.size());
  rbuf.resize(ranks.size());
  for (auto& b : sbuf) b.clear();
  for (const Target& t : send_) {
    if (t.rank == me) continue;
    const auto k = static_cast<std::size_t>(std::lower_bound(ranks.begin(), ranks.end(), t.rank) - ranks.begin());
    auto& buf = sbuf[k];
    buf.reserve(t.index.size() * ghost_update_bytes_per_particle());
    for (const Index i : t.index) {
#define SANDSHOT_PUT_UPDATE(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_ghost_update)) put(buf, p.name[static_cast<std::size_t>(i)]);
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_PUT_UPDATE)
#undef SANDSHOT_PUT_UPDATE
    }
  }
  for (std::size_t k = 0; k < ranks.size(); ++k) {
    std::size_t count = 0;
    for (std::size_t m = 0; m < recv_rank_.size(); ++m)
      if (recv_rank_[m] == ranks[k]) count = recv_count_[m];
    rbuf[k].resize(count * ghost_update_bytes_per_particle());
  }
  if (!ranks.empty()) exchange(dec_.comm(), ranks, sbuf, rbuf, true, traffic_.ghost_update);
  std::size_t g = p.n_local;
  for (std::size_t m = 0; m < recv_rank_.size(); ++m) {
    if (recv_rank_[m] == me) {
      for (const Target& t : send_)
        if (t.rank == me)
          for (std::size_t q = 0; q < t.index.size(); ++q, ++g) {
            const auto i = static_cast<std::size_t>(t.index[q]);
#define SANDSHOT_COPY_UPDATE(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_ghost_update)) p.name[g] = p.name[i];
            SANDSHOT_PARTICLE_FIELDS(SANDSHOT_COPY_UPDATE)
#undef SANDSHOT_COPY_UPDATE
          }
      continue;
    }
    const auto k = static_cast<std::size_t>(std::lower_bound(ranks.begin(), ranks.end(), recv_rank_[m]) - ranks.begin());
    const char* cur = rbuf[k].data();
    for (std::size_t q = 0; q < recv_count_[m]; ++q, ++g) {
#define SANDSHOT_GET_UPDATE(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_ghost_update)) p.name[g] = get<type>(cur);
      SANDSHOT_PARTICLE_FIELDS(SANDSHOT_GET_UPDATE)
#undef SANDSHOT_GET_UPDATE
    }
  }
}

}  // namespace sandshot::parallel
