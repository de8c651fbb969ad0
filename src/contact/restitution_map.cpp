#include <sandshot/contact/restitution_map.hpp>

#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace sandshot::contact {
namespace {

struct ImpactOutcome {
  double restitution;
  double duration;
};

// Integrate the scaled impact u'' = -f(u, u') with RK4 until u returns to 0.
ImpactOutcome scaled_impact(double alpha, Tension tension) {
  auto accel = [alpha, tension](double u, double w) {
    const double up = u > 0 ? u : 0.0;
    double f = up * std::sqrt(up) + alpha * std::sqrt(std::sqrt(up)) * w;
    if (tension == Tension::clipped && f < 0) f = 0;
    return -f;
  };
  const double h = 2.0e-4;
  double u = 0, w = 1, t = 0;
  // With tension allowed and strong damping the overlap creeps back towards zero without ever
  // separating (e = 0); any impact that separates does so within a few tens of t*.
  const double give_up = 80.0;
  for (long step = 0; t < give_up; ++step) {
    const double k1u = w, k1w = accel(u, w);
    const double k2u = w + 0.5 * h * k1w, k2w = accel(u + 0.5 * h * k1u, w + 0.5 * h * k1w);
    const double k3u = w + 0.5 * h * k2w, k3w = accel(u + 0.5 * h * k2u, w + 0.5 * h * k2w);
    const double k4u = w + h * k3w, k4w = accel(u + h * k3u, w + h * k3w);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    const double wn = w + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w);
    if (un <= 0 && step > 0) {
      const double s = u / (u - un);  // linear interpolation to u = 0
      return {-(w + s * (wn - w)), t + s * h};
    }
    u = un;
    w = wn;
    t += h;
    if (w < 0 && tension == Tension::clipped && accel(u, w) == 0.0) {
      // Force clipped to zero for the rest of the contact: the particle leaves at constant speed.
      return {-w, t + u / (-w)};
    }
  }
  return {0.0, give_up};
}

}  // namespace

double restitution_of_damping(double alpha, Tension tension) { return scaled_impact(alpha, tension).restitution; }

double scaled_contact_duration(double alpha, Tension tension) { return scaled_impact(alpha, tension).duration; }

double damping_for_restitution(double e, Tension tension) {
  if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must lie in (0, 1]");
  if (e == 1.0) return 0.0;
  static std::mutex guard;
  static std::map<std::pair<double, int>, double> cache;
  const std::lock_guard<std::mutex> lock(guard);
  const auto key = std::make_pair(e, static_cast<int>(tension));
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  double lo = 0.0, hi = 1.0;
  while (restitution_of_damping(hi, tension) > e) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e6) throw std::invalid_argument("restitution map: requested restitution too small");
  }
  for (int it = 0; it < 60 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_of_damping(mid, tension) > e ? lo : hi) = mid;
  }
  const double alpha = 0.5 * (lo + hi);
  cache.emplace(key, alpha);
  return alpha;
}

}  // namespace sandshot::contact
