#include <sandshot/cases/sources.hpp>
#include <sandshot/contact/hertz_mindlin.hpp>
#include <sandshot/parallel/allgather.hpp>
#include <sandshot/parallel/collectives.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>

namespace sandshot::cases {

double speed_at(const io::SpeedTable& s, double t) {
  const auto& T = s.times;
  const auto& V = s.values;
  if (T.empty()) return 0.0;
  if (t <= T.front()) return V.front();
  if (t >= T.back()) return V.back();
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(T.begin(), T.end(), t) - T.begin());  // T[k-1] <= t < T[k]
  const double f = (t - T[k - 1]) / (T[k] - T[k - 1]);
  return V[k - 1] + f * (V[k] - V[k - 1]);
}

double speed_integral(const io::SpeedTable& s, double t0, double t1) {
  if (!(t1 > t0)) return 0.0;
  // Linear between consecutive break points (t0, the knots inside, t1): trapezoids are exact.
  double sum = 0, a = t0, ua = speed_at(s, t0);
  for (double knot : s.times) {
    if (knot <= t0) continue;
    if (knot >= t1) break;
    const double uk = speed_at(s, knot);
    sum += 0.5 * (knot - a) * (ua + uk);
    a = knot;
    ua = uk;
  }
  return sum + 0.5 * (t1 - a) * (ua + speed_at(s, t1));
}

// Particles a hook adds join the run at the next step's rebuild, but a checkpoint taken in this step
// (right after its rebuild) holds only the particles already in: the seeds added in this step are kept
// under "source.<name>.pending" with the step number, and a restart at that very step adds them again.
void store_pending(engine::Simulation& sim, const std::string& name, const std::vector<engine::ParticleSeed>& seeds) {
  auto& extra = sim.extra_state();
  const std::string key = "source." + name + ".pending";
  if (seeds.empty()) {
    extra.erase(key);
    return;
  }
  std::vector<double> v{static_cast<double>(sim.step_count()), static_cast<double>(seeds.size())};
  for (const auto& sd : seeds) {
    v.insert(v.end(), {sd.x.x(), sd.x.y(), sd.x.z(), sd.v.x(), sd.v.y(), sd.v.z(), sd.omega.x(), sd.omega.y(),
                       sd.omega.z(), sd.radius, static_cast<double>(sd.material)});
  }
  extra[key] = std::move(v);
}

void restore_pending(engine::Simulation& sim, const std::string& name) {
  const auto& extra = sim.extra_state();
  const auto it = extra.find("source." + name + ".pending");
  if (it == extra.end() || it->second.size() < 2 || static_cast<long>(it->second[0]) != sim.step_count()) return;
  const auto& v = it->second;
  const std::size_t n = static_cast<std::size_t>(v[1]);
  if (v.size() != 2 + 11 * n) throw std::runtime_error("source '" + name + "': malformed pending state");
  std::vector<engine::ParticleSeed> seeds(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double* q = v.data() + 2 + 11 * i;
    seeds[i].x = Vec3(q[0], q[1], q[2]);
    seeds[i].v = Vec3(q[3], q[4], q[5]);
    seeds[i].omega = Vec3(q[6], q[7], q[8]);
    seeds[i].radius = q[9];
    seeds[i].material = static_cast<int>(q[10]);
  }
  sim.add_particles(seeds);
}

double profile_factor(const io::SourceConfig& c, double s_over_w) {
  if (c.profile != "power") return 1.0;
  const double n = c.profile_exponent;
  const double xi = std::clamp(std::abs(2.0 * s_over_w - 1.0), 0.0, 1.0);
  return (n + 1.0) / n * (1.0 - std::pow(xi, n));
}

LineSource::LineSource(io::SourceConfig config, const io::CaseConfig& case_config) : c_(std::move(config)) {
  material_ = case_config.material_index(c_.material);
  dimension_ = case_config.dimension;
  // Auto: the time a particle at the injection speed needs to clear its own diameter (plus 10 %).
  interval_ = c_.interval > 0 ? c_.interval : 2.2 * c_.max_radius() / c_.velocity.norm();
  rng_.state = c_.seed * 0x2545F4914F6CDD1Dull + 0x632BE59BD9B4E019ull;
  next_round_ = c_.start;
}

std::vector<Vec3> LineSource::points() const {
  std::vector<Vec3> out;
  const long n = c_.points;
  for (long k = 0; k < n; ++k) {
    const double s = n == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(n - 1);
    out.push_back(c_.from + s * (c_.to - c_.from));
  }
  return out;
}

void LineSource::save(engine::Simulation& sim) const {
  sim.extra_state()["source." + c_.name] = {static_cast<double>(injected_),
                                            static_cast<double>(rng_.state >> 32),
                                            static_cast<double>(rng_.state & 0xFFFFFFFFull),
                                            next_round_,
                                            static_cast<double>(rounds_),
                                            static_cast<double>(blocked_)};
}

void LineSource::attach(engine::Simulation& sim) {
  auto& extra = sim.extra_state();
  const auto it = extra.find("source." + c_.name);
  if (it != extra.end() && it->second.size() == 6) {  // continuing a checkpoint
    const auto& s = it->second;
    injected_ = static_cast<std::size_t>(s[0]);
    rng_.state = (static_cast<std::uint64_t>(s[1]) << 32) | static_cast<std::uint64_t>(s[2]);
    next_round_ = s[3];
    rounds_ = static_cast<long>(s[4]);
    blocked_ = static_cast<long>(s[5]);
    restore_pending(sim, c_.name);
  } else {
    save(sim);
  }
  if (interval_ < 2.0 * sim.dt())
    throw std::runtime_error("source '" + c_.name + "': injection interval " + std::to_string(interval_) +
                             " s is shorter than two time steps (" + std::to_string(2.0 * sim.dt()) + " s)");
  sim.add_hook([this](engine::Simulation& s) {
    if (finished() || s.time() + 1e-12 * interval_ < next_round_) {
      if (!added_now_.empty()) {
        added_now_.clear();
        store_pending(s, c_.name, added_now_);  // drops the entry
      }
      return;
    }
    added_now_.clear();
    round(s);
    while (next_round_ <= s.time()) next_round_ += interval_;
    save(s);
    store_pending(s, c_.name, added_now_);
  });
}

void LineSource::round(engine::Simulation& sim) {
  ++rounds_;
  const double t = sim.time() - c_.start;
  const auto target = std::min<std::size_t>(c_.count, static_cast<std::size_t>(std::floor(c_.rate * t + 1e-9)) + 1);
  if (target <= injected_) return;
  std::size_t want = target - injected_;
  const std::vector<Vec3> pts = points();
  const std::size_t n = pts.size();
  // A point is blocked when a particle (any rank's) overlaps a new particle there.
  std::vector<int> blocked(n, 0);
  const auto& p = sim.particles();
  const double R = c_.max_radius();  // the largest radius the distribution can draw (blocking checks)
  const Vec3 lo = pts.front().cwiseMin(pts.back()), hi = pts.front().cwiseMax(pts.back());
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const Vec3& x = p.x[i];
    const double reach = p.radius[i] + R;
    if ((x - x.cwiseMax(lo).cwiseMin(hi)).norm() >= reach) continue;  // far from the segment's bounding box
    for (std::size_t k = 0; k < n; ++k)
      if (!blocked[k] && (x - pts[k]).squaredNorm() < reach * reach) blocked[k] = 1;
  }
  parallel::all_reduce(blocked.data(), n, parallel::Op::max, sim.comm());
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < n; ++k)
    if (!blocked[k]) free.push_back(k);
  // Random order (Fisher-Yates from the shared stream: the same on every rank).
  for (std::size_t k = free.size(); k > 1; --k) std::swap(free[k - 1], free[rng_.below(k)]);
  std::vector<engine::ParticleSeed> seeds;
  for (std::size_t k : free) {
    if (seeds.size() == want) break;
    bool ok = true;
    for (const auto& s : seeds)
      if ((s.x - pts[k]).squaredNorm() < 4 * R * R) {
        ok = false;
        break;
      }
    if (!ok) continue;
    engine::ParticleSeed s;
    s.x = pts[k];
    s.v = c_.velocity;
    s.radius = engine::draw_radius(rng_, c_.radius_distribution, c_.radius);  // no draw for a fixed radius
    s.material = material_;
    seeds.push_back(s);
  }
  if (seeds.empty()) {
    ++blocked_;
    return;
  }
  sim.add_particles(seeds);
  added_now_ = seeds;
  injected_ += seeds.size();
  (void)dimension_;
  (void)want;
}

// ---------------------------------------------------------------------------------------------
// SlotSource

SlotSource::SlotSource(io::SourceConfig config, const io::CaseConfig& case_config) : c_(std::move(config)) {
  material_ = case_config.material_index(c_.material);
  dimension_ = case_config.dimension;
  const Vec3 span = c_.to - c_.from;
  width_ = span.norm();
  es_ = span / width_;
  area_ = dimension_ == 2 ? width_ : width_ * (c_.depth[1] - c_.depth[0]);
  mean_measure_ = dimension_ == 2 ? M_PI * engine::radius_moment(c_.radius_distribution, c_.radius, 2)
                                  : 4.0 / 3.0 * M_PI * engine::radius_moment(c_.radius_distribution, c_.radius, 3);
  r_lattice_ = c_.max_radius();
  h_ = std::numbers::sqrt3 * r_lattice_;  // 3-D: size_layers
  // A lattice of the largest radius holds E[r^2] / max^2 of the stream's area (57 % of the count
  // delivered for a lognormal sigma 0.3, max 2 x median, on chamber_2d_mini), and skipping blocked points
  // of a row packed with drawn radii favours small ones (E[r^2] delivered 0.82 median^2 against the
  // distribution's 1.17). In 2-D, rows of a distribution are therefore parked (park_row), spaced as a
  // hexagonal lattice of the mean radius.
  parked_ = dimension_ == 2 && c_.radius_distribution.kind != "none";
  if (parked_) {
    h_ = std::numbers::sqrt3 * engine::radius_moment(c_.radius_distribution, c_.radius, 1);
    profile_max_ = 0;
    for (int k = 0; k <= 1000; ++k) profile_max_ = std::max(profile_max_, profile_factor(c_, k / 1000.0));
  }
  const Vec3& d = c_.direction;
  if (dimension_ == 2) {
    a1_ = Vec3(-d.y(), d.x(), 0.0);
    a2_ = Vec3::Zero();
  } else {
    a1_ = (es_ - es_.dot(d) * d).normalized();
    a2_ = d.cross(a1_);
    size_layers(case_config);
  }
  rng_.state = c_.seed * 0x2545F4914F6CDD1Dull + 0x632BE59BD9B4E019ull;
}

void SlotSource::size_layers(const io::CaseConfig& case_config) {
  // Square layers (spacing 2R across, a_z along z) stacked on each other's hollows: the FCC (100)
  // stacking when a_z = 2R, closest at a layer spacing sqrt(4R^2 - R^2 - a_z^2/4). Where the slot spans
  // a periodic depth the layers wrap (a_z = depth / floor(depth / 2R)), so no site is lost at the seam;
  // the FCC close-packed layers kept R from both ends held only phi 0.549 in a 24 x 20 mm slot at R = 2 mm.
  const double R = r_lattice_, depth = c_.depth[1] - c_.depth[0];
  const auto& dom = case_config.domain;
  const std::string key = "source '" + c_.name + "'";
  wrap_z_ = dom.periodic[2] && std::abs(depth - (dom.hi.z() - dom.lo.z())) < 1e-9 * depth;
  if (depth < 2 * R * (1 - 1e-12) || width_ < 2 * R * (1 - 1e-12))
    throw io::ConfigError(key + ": the slot (" + std::to_string(width_) + " x " + std::to_string(depth) +
                          " m) is narrower than a diameter of its largest radius");
  a_z_ = wrap_z_ ? depth / std::floor(depth / (2 * R) * (1 + 1e-12)) : 2 * R;
  const double per_layer = 0.5 * static_cast<double>(row_points(0).size() + row_points(1).size());
  const double h_min = std::max(R, std::sqrt(std::max(0.0, 3 * R * R - 0.25 * a_z_ * a_z_)));
  capacity_ = per_layer * mean_measure_ / (area_ * h_min);
  if (c_.packing_fraction > capacity_ * (1 + 1e-9))
    throw io::ConfigError(key + ": packing_fraction " + std::to_string(c_.packing_fraction) +
                          " exceeds what the slot's lattice of radius " + std::to_string(R) + " m carries (" +
                          std::to_string(capacity_) + "); lower it and raise the speed to keep the flux");
  h_ = std::max(h_min, per_layer * mean_measure_ / (c_.packing_fraction * area_));
  hold_layers_ = 2;  // the free grains stay two layers ahead of the newest one
  // A held grain is released early when a contact force pushes it harder than 1.5 x the Hertz peak of
  // a released grain hitting it (immovable) at the noise's largest speed, and never below the force of
  // a 2 % R overlap: the noisy stream's collisions with the hold stay below that, while a stopped
  // stream ahead, which the hold would ram ever deeper, crosses it within a few steps.
  const auto& m = case_config.materials.at(static_cast<std::size_t>(material_)).material;
  const auto grains = contact::HertzNormal::between(m, m);  // the contact law's E*, grain on grain
  const double r_star = 0.5 * R;
  const double along = c_.along_truncate > 0 ? c_.along_truncate : 3 * c_.along_sd;
  const double v_noise = std::sqrt(along * along + 2 * c_.across_max * c_.across_max);
  const double mass = 4.0 / 3.0 * M_PI * R * R * R * m.density;  // the held grain does not move: m_eq = m
  const double peak_overlap = grains.peak_overlap(r_star, mass, v_noise);
  const auto hertz = [&](double overlap) { return grains.stiffness(r_star) * std::pow(overlap, 1.5); };
  release_force_ = std::max(1.5 * hertz(peak_overlap), hertz(0.02 * R));
}

double SlotSource::rate_at(double t) const {
  if (t < c_.start || t > c_.end) return 0.0;
  return c_.packing_fraction * speed_at(c_.speed, t) * area_ / mean_measure_;
}

double SlotSource::expected(double t) const {
  return c_.packing_fraction * area_ / mean_measure_ * speed_integral(c_.speed, c_.start, std::min(t, c_.end));
}

std::vector<Vec3> SlotSource::row_points(long k) const {
  // Slot coordinates (s across from `from`, z): 2-D rows of a triangular lattice of spacing 2R
  // alternate between s = R, 3R, ... and 2R, 4R, ...; 3-D layers are square (size_layers).
  const double R = r_lattice_, tol = 1e-9 * R;
  std::vector<Vec3> out;
  const Vec3 origin = c_.from + R * c_.direction;
  if (dimension_ == 2) {
    for (double s = R * (1 + static_cast<double>(k % 2)); s <= width_ - R + tol; s += 2 * R)
      out.push_back(origin + s * es_);
    return out;
  }
  // 3-D: layer k % 2 == 0 at s = R, 3R, ... and z on rows a_z apart; the next on their hollows.
  const double z0 = c_.depth[0], depth = c_.depth[1] - c_.depth[0];
  const double b = static_cast<double>(k % 2);
  for (double s = R * (1 + b); s <= width_ - R + tol; s += 2 * R) {
    if (wrap_z_) {
      for (double z = 0.5 * (1 - b) * a_z_; z < depth - tol; z += a_z_) out.push_back(origin + s * es_ + Vec3(0, 0, z0 + z));
    } else {
      for (double z = R * (1 + b); z <= depth - R + tol; z += 2 * R) out.push_back(origin + s * es_ + Vec3(0, 0, z0 + z));
    }
  }
  return out;
}

Vec3 SlotSource::draw_velocity(SplitMix64& rng, double t, double s) const {
  const double u = speed_at(c_.speed, t) * profile_factor(c_, s / width_);
  const double along = truncated_normal(rng, c_.along_sd, c_.along_truncate);
  Vec3 v = (u + along) * c_.direction;
  if (c_.across_max > 0) {
    v += (2.0 * rng.uniform() - 1.0) * c_.across_max * a1_;
    if (dimension_ == 3) v += (2.0 * rng.uniform() - 1.0) * c_.across_max * a2_;
  }
  return v;
}

void SlotSource::save(engine::Simulation& sim) const {
  sim.extra_state()["source." + c_.name] = {static_cast<double>(injected_),
                                            static_cast<double>(rng_.state >> 32),
                                            static_cast<double>(rng_.state & 0xFFFFFFFFull),
                                            static_cast<double>(rows_),
                                            static_cast<double>(short_rows_),
                                            past_end_ ? 1.0 : 0.0,
                                            static_cast<double>(target_),
                                            t_row_,
                                            u_row_,
                                            retry_ ? 1.0 : 0.0,
                                            pending_r_};
  if (hold_layers_ > 0) save_held(sim);
}

void SlotSource::save_held(engine::Simulation& sim) const {
  // [early releases, layers, then per layer: index, first id, count, count x (profile, noise xyz, released)]
  std::vector<double> v{static_cast<double>(early_releases_), static_cast<double>(held_.size())};
  for (const auto& h : held_) {
    v.insert(v.end(), {static_cast<double>(h.layer), static_cast<double>(h.first), static_cast<double>(h.released.size())});
    for (std::size_t k = 0; k < h.released.size(); ++k)
      v.insert(v.end(), {h.profile[k], h.noise[k].x(), h.noise[k].y(), h.noise[k].z(), h.released[k] ? 1.0 : 0.0});
  }
  sim.extra_state()["source." + c_.name + ".held"] = std::move(v);
}

void SlotSource::restore_held(engine::Simulation& sim) {
  const auto& extra = sim.extra_state();
  const auto it = extra.find("source." + c_.name + ".held");
  held_.clear();
  if (it == extra.end()) return;  // a checkpoint from before the hold: nothing held
  const auto& v = it->second;
  const auto bad = [&] { return std::runtime_error("source '" + c_.name + "': malformed held-layer state"); };
  if (v.size() < 2) throw bad();
  early_releases_ = static_cast<long>(v[0]);
  std::size_t at = 2;
  for (std::size_t l = 0; l < static_cast<std::size_t>(v[1]); ++l) {
    if (at + 3 > v.size()) throw bad();
    HeldLayer h;
    h.layer = static_cast<long>(v[at]);
    h.first = static_cast<GlobalId>(v[at + 1]);
    const auto n = static_cast<std::size_t>(v[at + 2]);
    at += 3;
    if (at + 5 * n > v.size()) throw bad();
    for (std::size_t k = 0; k < n; ++k, at += 5) {
      h.profile.push_back(v[at]);
      h.noise.emplace_back(v[at + 1], v[at + 2], v[at + 3]);
      h.released.push_back(v[at + 4] != 0.0 ? 1 : 0);
    }
    held_.push_back(std::move(h));
  }
  if (at != v.size()) throw bad();
}

void SlotSource::attach(engine::Simulation& sim) {
  auto& extra = sim.extra_state();
  const auto it = extra.find("source." + c_.name);
  // continuing a checkpoint (10 entries: written before parking existed, nothing pending)
  if (it != extra.end() && (it->second.size() == 10 || it->second.size() == 11)) {
    const auto& s = it->second;
    injected_ = static_cast<std::size_t>(s[0]);
    rng_.state = (static_cast<std::uint64_t>(s[1]) << 32) | static_cast<std::uint64_t>(s[2]);
    rows_ = static_cast<long>(s[3]);
    short_rows_ = static_cast<long>(s[4]);
    past_end_ = s[5] != 0.0;
    target_ = static_cast<std::size_t>(s[6]);
    t_row_ = s[7];
    u_row_ = s[8];
    retry_ = s[9] != 0.0;
    pending_r_ = s.size() > 10 ? s[10] : 0.0;
    if (hold_layers_ > 0) restore_held(sim);
    restore_pending(sim, c_.name);
  } else {
    save(sim);
  }
  sim.add_hook([this](engine::Simulation& s) {
    const double t = s.time();
    if (!added_now_.empty()) {
      added_now_.clear();
      store_pending(s, c_.name, added_now_);  // drops the entry
    }
    hold_stream(s);
    if (finished() || t < c_.start) return;
    const double n = std::floor(expected(t) + 0.5);
    target_ = c_.count > 0 ? std::min<std::size_t>(c_.count, static_cast<std::size_t>(n)) : static_cast<std::size_t>(n);
    // The next row is due once the last one has moved a row spacing at the speed it was given (and
    // the mean stream has advanced as far): rows never overlap their predecessor however U(t) varies.
    const double te = std::min(t, c_.end);
    if (!(c_.count > 0 && injected_ >= c_.count)) {
      if (rows_ == 0) {
        retry_ = place_row(s, 0, 0.0, false);
        rows_ = 1;
        t_row_ = te;
        u_row_ = speed_at(c_.speed, te);
      } else {
        // t_row_ is when the last row was (virtually) at the lattice offset: placed `advance` ahead
        // at time t, it counts from t - advance / u.
        const double moved = u_row_ * (te - t_row_);
        const double mean = speed_integral(c_.speed, t_row_, te);
        if (mean >= h_ && (moved >= h_ || u_row_ <= 0)) {
          const double u_now = speed_at(c_.speed, te);
          const double advance = std::clamp((u_row_ > 0 ? moved : mean) - h_, 0.0, u_now * s.dt());
          if (retry_) ++short_rows_;  // the last row ended short of its credit
          retry_ = place_row(s, rows_, advance, false);
          ++rows_;
          if (hold_layers_ > 0) release_layers(s, rows_ - 1 - hold_layers_);
          u_row_ = u_now;
          t_row_ = u_now > 0 ? te - advance / u_now : te;
        } else if (retry_) {
          // The last row found fewer free points than the credit asked for: try its points (at the
          // slot) again each step until the next row is due; particles ahead keep clearing them.
          retry_ = place_row(s, rows_ - 1, 0.0, true);
        }
      }
    }
    if (t >= c_.end) past_end_ = true;
    if (finished() && !held_.empty()) release_layers(s, rows_);  // no layer comes after these
    save(s);
    store_pending(s, c_.name, added_now_);
  });
}

std::vector<Vec3> SlotSource::retry_points(long k) const {
  // 3-D: the layer's own sites (free grains can block them only where the stream ahead has stopped;
  // a grain off the lattice would block the next layer's sites).
  if (dimension_ == 3) return row_points(k);
  std::vector<Vec3> out;  // every R / 2 across the slot
  const double R = r_lattice_;
  for (double s = R; s <= width_ - R + 1e-9 * R; s += 0.5 * R) out.push_back(c_.from + R * c_.direction + s * es_);
  return out;
}

SlotSource::LayerNeighbours SlotSource::near_layer(engine::Simulation& sim, const Vec3& o, const Vec3& normal) const {
  // 2-D parking: where the particles will be at the next step's rebuild (after the drift), as slot
  // coordinates (s across, offset from the layer), every rank's.
  const double R = r_lattice_, dt = sim.dt();
  const auto& p = sim.particles();
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const Vec3 x = p.x[i] + dt * p.v[i];
    const double reach = p.radius[i] + R;
    const double off = (x - o).dot(normal), s = (x - o).dot(es_);
    if (std::abs(off) >= reach || s < -reach || s > width_ + reach) continue;
    mine.insert(mine.end(), {s, off, p.radius[i]});
  }
  const std::vector<double> all = parallel::all_gathered(mine, sim.comm());
  LayerNeighbours n;
  n.cell = 2 * R;  // reach r + r_j <= 2 R_L: a candidate's neighbours lie in its cell and the next ones
  n.s0 = -2 * R;
  n.ns = static_cast<long>((width_ + 4 * R) / n.cell) + 1;
  n.bins.assign(static_cast<std::size_t>(n.ns), {});
  for (std::size_t j = 0; j + 2 < all.size(); j += 3) {
    const std::size_t k = n.s.size();
    n.s.push_back(all[j]), n.off.push_back(all[j + 1]), n.r.push_back(all[j + 2]);
    n.bins[static_cast<std::size_t>(std::clamp(static_cast<long>(std::floor((all[j] - n.s0) / n.cell)), 0L, n.ns - 1))].push_back(k);
  }
  return n;
}

bool SlotSource::free_on_layer(const LayerNeighbours& near, const Vec3& o, const Vec3& x, double r,
                               const std::vector<engine::ParticleSeed>& placed) const {
  const double tol = 1e-3 * r_lattice_;
  const double s = (x - o).dot(es_);
  const long bs = static_cast<long>(std::floor((s - near.s0) / near.cell));
  for (long cs = std::max(0L, bs - 1); cs <= std::min(near.ns - 1, bs + 1); ++cs)
    for (std::size_t j : near.bins[static_cast<std::size_t>(cs)]) {
      const double ds = s - near.s[j], reach = r + near.r[j] - tol;
      if (ds * ds + near.off[j] * near.off[j] < reach * reach) return false;
    }
  for (const auto& q : placed) {
    const double reach = r + q.radius - tol;
    if ((x - q.x).squaredNorm() < reach * reach) return false;
  }
  return true;
}

engine::ParticleSeed SlotSource::seed_at(const Vec3& x, double r, double t, double s) {
  engine::ParticleSeed sd;
  sd.x = x;
  sd.radius = r;
  sd.v = draw_velocity(rng_, t, s);
  sd.material = material_;
  if (hold_layers_ > 0) {  // held: the stream's mean speed now, u(s) and the noise at the release
    const double f = profile_factor(c_, s / width_), u = speed_at(c_.speed, t);
    row_profile_.push_back(f);
    row_noise_.push_back(sd.v - u * f * c_.direction);
    sd.v = u * c_.direction;
  }
  return sd;
}

void SlotSource::add_seeds(engine::Simulation& sim, const std::vector<engine::ParticleSeed>& seeds, long layer) {
  if (seeds.empty()) return;
  const GlobalId first = sim.add_particles(seeds);
  added_now_.insert(added_now_.end(), seeds.begin(), seeds.end());
  injected_ += seeds.size();
  if (hold_layers_ > 0) {
    held_.push_back({layer, first, std::move(row_profile_), std::move(row_noise_), std::vector<char>(seeds.size(), 0)});
    row_profile_.clear();
    row_noise_.clear();
  }
}

std::size_t SlotSource::held_particles() const {
  std::size_t n = 0;
  for (const auto& h : held_)
    for (char r : h.released) n += r ? 0 : 1;
  return n;
}

namespace {
// The held layer and index of global id g, or nullptr (held_ is in id order: few entries).
template <class Layers>
auto find_held(Layers& held, GlobalId g) -> decltype(&held.front()) {
  if (held.empty() || g < held.front().first) return nullptr;
  for (auto& h : held)
    if (g >= h.first && g < h.first + static_cast<GlobalId>(h.released.size())) return &h;
  return nullptr;
}
}  // namespace

void SlotSource::hold_stream(engine::Simulation& sim) {
  if (held_.empty()) return;
  auto& p = sim.particles();
  const Vec3 g = sim.config().gravity;
  struct Local {
    std::size_t i;
    HeldLayer* layer;
    std::size_t k;
  };
  std::vector<Local> held_here, pushed;  // held grains on this rank; those a contact force pushes
  for (std::size_t i = 0; i < p.n_local; ++i) {
    HeldLayer* h = find_held(held_, p.gid[i]);
    if (!h) continue;
    const auto k = static_cast<std::size_t>(p.gid[i] - h->first);
    if (h->released[k]) continue;
    ((p.force[i] - p.mass[i] * g).norm() > release_force_ ? pushed : held_here).push_back({i, h, k});
  }
  // The stream ahead has stopped: release the pushed ones, and tell every rank (a grain that
  // migrates must stay released).
  const int total = parallel::all_reduced(static_cast<int>(pushed.size()), parallel::Op::sum, sim.comm());
  if (total > 0) {
    std::vector<GlobalId> mine;
    for (const auto& l : pushed) mine.push_back(p.gid[l.i]);
    for (GlobalId id : parallel::all_gathered(mine, sim.comm())) {
      HeldLayer* h = find_held(held_, id);
      h->released[static_cast<std::size_t>(id - h->first)] = 1;
    }
    early_releases_ += total;
  }
  const double u = speed_at(c_.speed, std::min(sim.time(), c_.end));
  for (const auto& l : pushed) p.v[l.i] = u * l.layer->profile[l.k] * c_.direction + l.layer->noise[l.k];  // its force acts from the next kick on
  for (const auto& l : held_here) {
    // Rigid at U(t): with no force the next half kick leaves v, and every held grain drifts alike.
    p.v[l.i] = u * c_.direction;
    p.omega[l.i] = Vec3::Zero();
    p.force[l.i] = Vec3::Zero();
    p.torque[l.i] = Vec3::Zero();
  }
}

void SlotSource::release_layers(engine::Simulation& sim, long up_to_layer) {
  auto& p = sim.particles();
  const double u = speed_at(c_.speed, std::min(sim.time(), c_.end));
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const auto* h = find_held(held_, p.gid[i]);
    if (!h || h->layer > up_to_layer) continue;
    const auto k = static_cast<std::size_t>(p.gid[i] - h->first);
    if (!h->released[k]) p.v[i] = u * h->profile[k] * c_.direction + h->noise[k];
  }
  held_.erase(std::remove_if(held_.begin(), held_.end(), [&](const HeldLayer& h) { return h.layer <= up_to_layer; }),
              held_.end());
}

bool SlotSource::park_row(engine::Simulation& sim, double advance) {
  if (target_ <= injected_) return false;
  const std::size_t want = target_ - injected_;
  const double R = r_lattice_;
  const Vec3 o = c_.from + (R + advance) * c_.direction;  // the layer: R (the largest radius) inside the slot
  const Vec3 normal(-es_.y(), es_.x(), 0.0);
  const LayerNeighbours near = near_layer(sim, o, normal);  // the same on every rank: all park alike
  constexpr int kAttempts = 40;  // positions tried per particle and call before it waits for the next step
  std::vector<engine::ParticleSeed> seeds;
  const double t = sim.time();
  bool short_row = false;
  while (seeds.size() < want) {
    const double r = pending_r_ > 0 ? pending_r_ : engine::draw_radius(rng_, c_.radius_distribution, c_.radius);
    bool placed = false;
    for (int a = 0; a < kAttempts && !placed && width_ > 2 * r; ++a) {
      const double s = r + (width_ - 2 * r) * rng_.uniform();
      if (rng_.uniform() * profile_max_ > profile_factor(c_, s / width_)) continue;  // flux across the slot follows u(s)
      if (!free_on_layer(near, o, o + s * es_, r, seeds)) continue;
      seeds.push_back(seed_at(o + s * es_, r, t, s));
      placed = true;
    }
    if (!placed) {
      pending_r_ = r;  // this radius goes first next time: the sizes delivered stay those drawn
      short_row = true;
      break;
    }
    pending_r_ = 0;
  }
  add_seeds(sim, seeds, rows_);
  return short_row;
}

bool SlotSource::place_row(engine::Simulation& sim, long k, double advance, bool retry) {
  if (parked_) return park_row(sim, advance);
  if (target_ <= injected_) return false;  // no credit: nothing to place in this row
  const std::size_t want = target_ - injected_;
  std::vector<Vec3> pts = retry ? retry_points(k) : row_points(k);
  for (auto& x : pts) x += advance * c_.direction;
  const std::size_t n = pts.size();
  if (n == 0) return false;
  const double R = r_lattice_;
  const double tol = 1e-3 * R;  // touching (to rounding) is not overlapping: exact lattice rows stay free
  // Bins of lattice points by slot coordinates (cell 2R) for the overlap test.
  const Vec3 o = c_.from + (R + advance) * c_.direction;  // slot coordinate s = (x - o) . es on the layer
  const Vec3 normal = dimension_ == 2 ? Vec3(-es_.y(), es_.x(), 0.0) : es_.cross(Vec3::UnitZ());
  const double cell = 2 * R;
  const double zlo = dimension_ == 3 ? c_.depth[0] : 0.0;
  const long ns = static_cast<long>(width_ / cell) + 1;
  const long nz = dimension_ == 3 ? static_cast<long>((c_.depth[1] - c_.depth[0]) / cell) + 1 : 1;
  std::vector<std::vector<std::size_t>> bins(static_cast<std::size_t>(ns * nz));
  const auto bin_s = [&](double s) { return std::clamp(static_cast<long>(std::floor(s / cell)), 0L, ns - 1); };
  const auto bin_z = [&](double z) {
    return dimension_ == 3 ? std::clamp(static_cast<long>(std::floor((z - zlo) / cell)), 0L, nz - 1) : 0L;
  };
  for (std::size_t q = 0; q < n; ++q)
    bins[static_cast<std::size_t>(bin_z(pts[q].z()) * ns + bin_s((pts[q] - o).dot(es_)))].push_back(q);
  std::vector<int> blocked(n, 0);
  const auto& p = sim.particles();
  const auto& dom = sim.config().domain;
  const bool wrap_z = dimension_ == 3 && dom.periodic[2];
  const double lz = dom.hi.z() - dom.lo.z();
  // New particles appear at the next step's rebuild, after the drift: test against where the
  // existing particles will be then.
  const double dt = sim.dt();
  for (std::size_t i = 0; i < p.n_local; ++i) {
    const double reach = p.radius[i] + R - tol;
    const Vec3 xi = p.x[i] + dt * p.v[i];
    const double off = (xi - o).dot(normal);
    if (std::abs(off) >= reach) continue;  // far from the layer's plane
    for (int w = wrap_z ? -1 : 0; w <= (wrap_z ? 1 : 0); ++w) {
      Vec3 x = xi;
      x.z() += w * lz;
      const double s = (x - o).dot(es_);
      if (s < -reach || s > width_ + reach) continue;
      if (dimension_ == 3 && (x.z() < zlo - reach || x.z() > c_.depth[1] + reach)) continue;
      for (long bz = bin_z(x.z() - reach); bz <= bin_z(x.z() + reach); ++bz)
        for (long bs = bin_s(s - reach); bs <= bin_s(s + reach); ++bs)
          for (std::size_t q : bins[static_cast<std::size_t>(bz * ns + bs)])
            if (!blocked[q] && (x - pts[q]).squaredNorm() < reach * reach) blocked[q] = 1;
    }
  }
  parallel::all_reduce(blocked.data(), n, parallel::Op::max, sim.comm());
  // Free points in a random order weighted by the profile (exponential race: the flux across the
  // slot follows u(s)); from the shared stream, so the same on every rank.
  std::vector<std::pair<double, std::size_t>> order;
  for (std::size_t q = 0; q < n; ++q) {
    if (blocked[q]) continue;
    const double w = profile_factor(c_, (pts[q] - o).dot(es_) / width_);
    order.emplace_back(-std::log(rng_.uniform_open()) / std::max(w, 1e-12), q);
  }
  std::sort(order.begin(), order.end());
  const bool short_row = order.size() < want;
  std::vector<engine::ParticleSeed> seeds;
  const double t = sim.time();
  const double clear = 2 * R - tol;  // retry points are closer than a diameter: keep the chosen apart
  for (const auto& [key, q] : order) {
    if (seeds.size() == want) break;
    if (blocked[q]) continue;
    if (retry) {
      const Vec3& x = pts[q];
      const double s = (x - o).dot(es_);
      for (long bz = bin_z(x.z() - clear); bz <= bin_z(x.z() + clear); ++bz)
        for (long bs = bin_s(s - clear); bs <= bin_s(s + clear); ++bs)
          for (std::size_t r : bins[static_cast<std::size_t>(bz * ns + bs)])
            if ((x - pts[r]).squaredNorm() < clear * clear) blocked[r] = 1;
    }
    seeds.push_back(seed_at(pts[q], engine::draw_radius(rng_, c_.radius_distribution, c_.radius), t, (pts[q] - o).dot(es_)));
  }
  add_seeds(sim, seeds, k);
  // 2-D: short when fewer points were free than asked for (a retry row's spacing rule may place fewer
  // still; kept as it was when the 2-D references were measured); 3-D: short when fewer were placed
  // because sites were blocked (a layer that took all its sites leaves its credit to the next: the
  // two stackings hold different counts, and retrying a full layer could place nothing).
  return dimension_ == 3 ? seeds.size() < want && order.size() < n : short_row;
}

}  // namespace sandshot::cases
