// The batched contact law (contact_batch.hpp), compiled once per instruction set by Highway's
// foreach_target and dispatched at run time. Each block below mirrors a slot of the scalar law
// (hertz_mindlin.hpp: PairLaw::pair_geometry, HertzNormal::force, NormalDamping::visco_elastic,
// MindlinTangential::force, RollingResistance::torque, as contact::evaluate_with calls them) with the
// same operations in the same order, so that every lane is bitwise the scalar law: keep the two in
// step when either changes.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "contact/contact_batch.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include <sandshot/contact/contact_batch.hpp>

HWY_BEFORE_NAMESPACE();
namespace sandshot::contact {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<double>;
using V = hn::Vec<D>;

struct V3 {
  V x, y, z;
};

HWY_INLINE V3 load3(D d, const double* x, const double* y, const double* z, std::size_t l) {
  return {hn::Load(d, x + l), hn::Load(d, y + l), hn::Load(d, z + l)};
}
HWY_INLINE void store3(D d, const V3& v, double* x, double* y, double* z, std::size_t l) {
  hn::Store(v.x, d, x + l);
  hn::Store(v.y, d, y + l);
  hn::Store(v.z, d, z + l);
}
// Eigen's a.dot(b) and squaredNorm() for 3-vectors: (a0 b0 + a1 b1) + a2 b2.
HWY_INLINE V dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
// Eigen's a.cross(b).
HWY_INLINE V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
HWY_INLINE V3 add(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
HWY_INLINE V3 sub(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
HWY_INLINE V3 scale(V s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
HWY_INLINE V3 scale_after(const V3& a, V s) { return {a.x * s, a.y * s, a.z * s}; }  // h *= s
HWY_INLINE V3 neg(const V3& a) { return {hn::Neg(a.x), hn::Neg(a.y), hn::Neg(a.z)}; }
template <class M>
HWY_INLINE V3 select(M m, const V3& yes, const V3& no) {
  return {hn::IfThenElse(m, yes.x, no.x), hn::IfThenElse(m, yes.y, no.y), hn::IfThenElse(m, yes.z, no.z)};
}

// rotate_into_plane (hertz_mindlin.hpp), lane-wise.
HWY_INLINE V3 rotate_into_plane(D d, const V3& h, const V3& n) {
  const V along = dot(h, n);
  const V before = dot(h, h);
  const V3 moved = sub(h, scale(along, n));
  const V after = before - along * along;
  const V q = along * along / before;
  const V series = hn::Set(d, 1.0) + q * (hn::Set(d, 0.5) + hn::Set(d, 0.375) * q);
  const V ratio = hn::Sqrt(before / after);
  const V s = hn::IfThenElse(q < hn::Set(d, 1e-5), series, hn::IfThenElse(after > hn::Zero(d), ratio, hn::Set(d, 1.0)));
  return select(along == hn::Zero(d), h, scale_after(moved, s));
}

HWY_INLINE V law_coefficient(D d, const std::vector<double>& table, int uniform, hn::Vec<hn::RebindToSigned<D>> index) {
  if (uniform >= 0) return hn::Set(d, table[static_cast<std::size_t>(uniform)]);
  return hn::GatherIndex(d, table.data(), index);
}

void EvaluatePairBatch(const LawTable& laws, const BatchOptions& opt, ContactBatch& b) {
  const D d;
  const hn::RebindToSigned<D> di;
  const std::size_t lanes = hn::Lanes(d);
  if (b.count == 0) return;
  const std::size_t end = (b.count + lanes - 1) / lanes * lanes;
  // Pad the tail with copies of the last lane: the tail is computed (and ignored) on defined values.
  for (std::size_t l = b.count; l < end; ++l) {
    const std::size_t s = b.count - 1;
    for (double* f : {b.dx, b.dy, b.dz, b.radius_i, b.radius_j, b.inv_mass_i, b.inv_mass_j, b.inv_inertia_i,
                      b.inv_inertia_j, b.vx, b.vy, b.vz, b.wix, b.wiy, b.wiz, b.wjx, b.wjy, b.wjz, b.tx, b.ty, b.tz,
                      b.rx, b.ry, b.rz, b.fn})
      f[l] = f[s];
    b.law[l] = b.law[s];
  }
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0), half = hn::Set(d, 0.5);
  const V dt = hn::Set(d, opt.dt);
  const V c_half_dt = hn::Set(d, 0.5 * opt.dt);
  const int uniform = b.uniform_law;
  for (std::size_t l = 0; l < end; l += lanes) {
    const auto law_index = hn::Load(di, b.law + l);
    const V e_eq = law_coefficient(d, laws.e_eq, uniform, law_index);
    const V g_eq = law_coefficient(d, laws.g_eq, uniform, law_index);
    const V damping_n = law_coefficient(d, laws.damping_normal_scaled, uniform, law_index);
    const V damping_t = law_coefficient(d, laws.damping_tangential_scaled, uniform, law_index);
    const V friction = law_coefficient(d, laws.friction, uniform, law_index);
    const V pulloff_per_radius = law_coefficient(d, laws.pulloff_per_radius, uniform, law_index);

    // Pair geometry (PairLaw::pair_geometry).
    const V3 dv = load3(d, b.dx, b.dy, b.dz, l);
    const V ra = hn::Load(d, b.radius_i + l), rb = hn::Load(d, b.radius_j + l);
    const V rsum = ra + rb;
    const V dist = hn::Sqrt(dot(dv, dv));
    const V3 n = scale_after(dv, one / dist);
    const V overlap = rsum - dist;
    const V radius_i = ra - half * overlap;
    const V radius_j = rb - half * overlap;
    const V r_eq = ra * rb / rsum;
    const V r_pulloff = opt.pulloff_reduced ? r_eq : hn::Min(ra, rb);
    const V r_roll = opt.rolling_harmonic ? hn::Set(d, 2.0) * r_eq : r_eq;
    const V m_eq = one / (hn::Load(d, b.inv_mass_i + l) + hn::Load(d, b.inv_mass_j + l));
    const V i_eq = one / (hn::Load(d, b.inv_inertia_i + l) + hn::Load(d, b.inv_inertia_j + l));
    const V3 v_rel = load3(d, b.vx, b.vy, b.vz, l);
    const V3 omega_i = load3(d, b.wix, b.wiy, b.wiz, l);
    const V3 omega_j = load3(d, b.wjx, b.wjy, b.wjz, l);
    const auto touching = overlap > zero;

    // Normal (HertzNormal::force) and damping (NormalDamping::visco_elastic).
    const V contact_radius = hn::Sqrt(r_eq * overlap);
    const V hertz = hn::Set(d, 4.0 / 3.0) * e_eq * contact_radius * overlap;
    const V sqrt_ma = hn::Sqrt(m_eq * contact_radius);
    const V gamma_n = damping_n * sqrt_ma;
    const V3 v_contact = sub(v_rel, cross(add(scale(radius_i, omega_i), scale(radius_j, omega_j)), n));
    const V vn = dot(v_contact, n);
    const V3 vt = sub(v_contact, scale(vn, n));
    const V pulloff = pulloff_per_radius * r_pulloff;
    const V c = c_half_dt / m_eq;
    const V normal_force_before = hn::Load(d, b.fn + l);
    const V vn_end = (vn + c * (hertz - pulloff - normal_force_before)) / (one + c * gamma_n);
    V visco = hertz - gamma_n * vn_end;
    if (opt.tension == Tension::clipped) visco = hn::IfThenElse(visco < zero, zero, visco);
    const V net_normal = visco - pulloff;
    V limit;
    switch (opt.limit_force) {
      case LimitForce::repulsive: limit = hn::IfThenElse(visco > zero, visco, zero); break;
      case LimitForce::hertz: limit = hertz; break;
      case LimitForce::net: limit = hn::Abs(net_normal); break;
      case LimitForce::hertz_pulloff: limit = hertz + pulloff; break;
      default: limit = hertz; break;
    }

    // Tangential (MindlinTangential::force).
    const V kt = hn::Set(d, 8.0) * g_eq * contact_radius;
    const V gamma_t = damping_t * sqrt_ma;
    V3 spring = rotate_into_plane(d, load3(d, b.tx, b.ty, b.tz, l), n);
    spring = add(spring, scale_after(vt, dt));
    V3 ft = sub(scale(hn::Neg(kt), spring), scale(gamma_t, vt));
    const V ft_cap = friction * limit;
    const V ft2 = dot(ft, ft);
    const auto slip = ft2 > ft_cap * ft_cap;
    ft = select(slip, scale_after(ft, ft_cap / hn::Sqrt(ft2)), ft);
    const V3 ft_over_kt = {hn::Neg(ft.x) / kt, hn::Neg(ft.y) / kt, hn::Neg(ft.z) / kt};
    spring = select(slip, ft_over_kt, spring);

    const V3 force = add(scale(net_normal, n), ft);
    const V3 n_cross_ft = cross(n, ft);
    V3 torque_i = scale(hn::Neg(radius_i), n_cross_ft);
    V3 torque_j = scale(hn::Neg(radius_j), n_cross_ft);
    V3 angle = load3(d, b.rx, b.ry, b.rz, l);

    if (opt.rolling) {  // RollingResistance::torque
      const V mu_r = law_coefficient(d, laws.rolling_friction, uniform, law_index);
      const auto rolls = mu_r > zero;
      if (!hn::AllFalse(d, rolls)) {
        V3 w_roll = sub(omega_i, omega_j);
        w_roll = sub(w_roll, scale(dot(w_roll, n), n));
        const V m_cap = mu_r * r_roll * limit;
        V3 m_roll;
        if (opt.rolling_model == RollingModel::constant_torque) {
          const V w = hn::Sqrt(dot(w_roll, w_roll));
          V cap = m_cap;
          if (opt.rolling_limiter > 0.0) cap = hn::Min(cap, hn::Set(d, opt.rolling_limiter) * i_eq * w / dt);
          const auto spinning = w > zero;
          const V s = hn::Neg(cap) / w;
          m_roll = {hn::IfThenElseZero(spinning, s * w_roll.x), hn::IfThenElseZero(spinning, s * w_roll.y),
                    hn::IfThenElseZero(spinning, s * w_roll.z)};
        } else {
          const V ratio = law_coefficient(d, laws.rolling_damping_ratio, uniform, law_index);
          V3 a = rotate_into_plane(d, angle, n);
          a = add(a, scale_after(w_roll, dt));
          const V kn_tangent = hn::Set(d, 2.0) * e_eq * contact_radius;
          const V kr = hn::Set(d, 2.25) * mu_r * mu_r * r_roll * r_roll * kn_tangent;
          const V eta = hn::Set(d, 2.0) * ratio * hn::Sqrt(i_eq * kr);
          m_roll = sub(scale(hn::Neg(kr), a), scale(eta, w_roll));
          const V m2 = dot(m_roll, m_roll);
          const auto capped = m2 > m_cap * m_cap;
          m_roll = select(capped, scale_after(m_roll, m_cap / hn::Sqrt(m2)), m_roll);
          const V3 m_over_kr = {hn::Neg(m_roll.x) / kr, hn::Neg(m_roll.y) / kr, hn::Neg(m_roll.z) / kr};
          a = select(capped, m_over_kr, a);
          angle = select(rolls, a, angle);
        }
        torque_i = select(rolls, add(torque_i, m_roll), torque_i);
        torque_j = select(rolls, sub(torque_j, m_roll), torque_j);
      }
    }

    // Lanes that do not overlap: zero, flagged for the caller's scalar evaluation.
    const V3 z3 = {zero, zero, zero};
    store3(d, select(touching, force, z3), b.fx, b.fy, b.fz, l);
    store3(d, select(touching, torque_i, z3), b.tix, b.tiy, b.tiz, l);
    store3(d, select(touching, torque_j, z3), b.tjx, b.tjy, b.tjz, l);
    store3(d, select(touching, spring, z3), b.tx, b.ty, b.tz, l);
    store3(d, select(touching, angle, z3), b.rx, b.ry, b.rz, l);
    hn::Store(hn::IfThenElseZero(touching, net_normal), d, b.fn + l);
    hn::Store(hn::IfThenZeroElse(touching, one), d, b.apart + l);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace sandshot::contact
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace sandshot::contact {

// Dispatch. Highway's own (HWY_DYNAMIC_DISPATCH) lives in libhwy.so, whose load-time initialiser executes
// RDTSCP, an instruction valgrind cannot run; choosing among the compiled targets here with the compiler's
// CPU-feature test keeps the library header-only, and valgrind (which reports no AVX-512) gets AVX2.
namespace {

using Kernel = void (*)(const LawTable&, const BatchOptions&, ContactBatch&);
struct Target {
  std::int64_t bit;
  Kernel kernel;
  bool (*supported)();
};

#if HWY_ARCH_X86
bool has_ssse3() { return __builtin_cpu_supports("ssse3"); }
bool has_sse4() {
  return has_ssse3() && __builtin_cpu_supports("sse4.1") && __builtin_cpu_supports("sse4.2") &&
         __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("aes");
}
bool has_avx2() {
  return has_sse4() && __builtin_cpu_supports("avx") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi") &&
         __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c") &&
         __builtin_cpu_supports("lzcnt") && __builtin_cpu_supports("movbe");
}
bool has_avx3() {
  return has_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw");
}
#endif
[[maybe_unused]] bool always() { return true; }

// The compiled targets, best first (Highway's order), and whether this CPU runs each.
const std::vector<Target>& compiled_targets() {
  static const std::vector<Target> targets = {
#if HWY_ARCH_X86 && (HWY_TARGETS & HWY_AVX3)
      {HWY_AVX3, &N_AVX3::EvaluatePairBatch, &has_avx3},
#endif
#if HWY_ARCH_X86 && (HWY_TARGETS & HWY_AVX2)
      {HWY_AVX2, &N_AVX2::EvaluatePairBatch, &has_avx2},
#endif
#if HWY_ARCH_X86 && (HWY_TARGETS & HWY_SSE4)
      {HWY_SSE4, &N_SSE4::EvaluatePairBatch, &has_sse4},
#endif
#if HWY_ARCH_X86 && (HWY_TARGETS & HWY_SSSE3)
      {HWY_SSSE3, &N_SSSE3::EvaluatePairBatch, &has_ssse3},
#endif
#if !HWY_ARCH_X86
      {HWY_STATIC_TARGET, &HWY_STATIC_DISPATCH(EvaluatePairBatch), &always},
#endif
#if HWY_TARGETS & HWY_EMU128
      {HWY_EMU128, &N_EMU128::EvaluatePairBatch, &always},
#endif
#if HWY_TARGETS & HWY_SCALAR
      {HWY_SCALAR, &N_SCALAR::EvaluatePairBatch, &always},
#endif
  };
  return targets;
}

std::int64_t restricted_to = 0;  // restrict_batch_target: 0 = the best supported

const Target& chosen_target() {
  static const Target* best = [] {
    for (const Target& t : compiled_targets())
      if (t.supported()) return &t;
    return &compiled_targets().back();
  }();
  if (restricted_to != 0)
    for (const Target& t : compiled_targets())
      if (t.bit == restricted_to) return t;
  return *best;
}

}  // namespace

void evaluate_pair_batch(const LawTable& laws, const BatchOptions& opt, ContactBatch& batch) {
  chosen_target().kernel(laws, opt, batch);
}

BatchOptions BatchOptions::from(const ModelOptions& model, double dt, bool rolling) {
  BatchOptions o;
  o.dt = dt;
  o.limit_force = model.limit_force;
  o.tension = model.tension;
  o.rolling_model = model.rolling_model;
  o.rolling_limiter = model.rolling_limiter;
  o.rolling = rolling;
  o.pulloff_reduced = model.pulloff_radius == PulloffRadius::reduced;
  o.rolling_harmonic = model.rolling_radius == RollingRadius::harmonic;
  return o;
}

void LawTable::assign(const std::vector<PairLaw>& table) {
  *this = LawTable{};
  for (const auto& l : table) {
    e_eq.push_back(l.e_eq);
    g_eq.push_back(l.g_eq);
    damping_normal_scaled.push_back(l.damping_normal_scaled);
    damping_tangential_scaled.push_back(l.damping_tangential_scaled);
    friction.push_back(l.friction);
    rolling_friction.push_back(l.rolling_friction);
    pulloff_per_radius.push_back(l.pulloff_per_radius);
    rolling_damping_ratio.push_back(l.rolling_damping_ratio);
  }
}

std::vector<std::int64_t> batch_targets() {
  std::vector<std::int64_t> out;
  for (const Target& t : compiled_targets())
    if (t.supported()) out.push_back(t.bit);
  return out;
}

std::string batch_target_name(std::int64_t target) { return hwy::TargetName(target); }

void restrict_batch_target(std::int64_t target) { restricted_to = target; }

std::string active_batch_target() { return batch_target_name(chosen_target().bit); }

}  // namespace sandshot::contact
#endif  // HWY_ONCE
