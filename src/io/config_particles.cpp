// The `particles:` keys and `radius_distribution` (drawn by engine/generators.hpp and engine/radius.hpp).
// Part of the case reader (config_parser.hpp).
#include "config_parser.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <system_error>
#include <tuple>

namespace sandshot::io::case_reader {

// Region lo/hi of a generator, inside the domain on non-periodic axes.
void CaseParser::region(const Map& block, ParticleBlockConfig& b, const CaseConfig& cfg) {
  const Value rv = block.need("region");
  std::tie(b.region_lo, b.region_hi) = read_box(rv, dim_);
  const double tol = 1e-12 * (cfg.domain.hi - cfg.domain.lo).norm();
  for (int k = 0; k < used_axes(dim_); ++k)
    if (!cfg.domain.periodic[static_cast<std::size_t>(k)] &&
        (b.region_lo[k] < cfg.domain.lo[k] - tol || b.region_hi[k] > cfg.domain.hi[k] + tol))
      rv.fail(std::string("the region reaches outside the domain on ") + axis_name(k));
}

ParticleBlockConfig CaseParser::particle_block(const Value& v, const CaseConfig& cfg) {
  block_values_.push_back(v);
  const Map m = v.map();
  ParticleBlockConfig b;
  const Value type = m.need("type");
  b.kind = type.choice({"list", "lattice", "random_fill", "lammps_data"});
  b.material = material_name(m.need("material"), cfg);
  if (b.kind == "list") {
    const Value pv = m.need("positions");
    b.positions = pv.vec_list(dim_);
    if (b.positions.empty()) pv.fail("at least one position is required");
    if (auto vv = m.get("velocities")) {
      b.velocities = vv->vec_list(dim_);
      if (b.velocities.size() != b.positions.size())
        vv->fail("expected one velocity per position (" + std::to_string(b.positions.size()) + "), got " +
                 std::to_string(b.velocities.size()));
    }
    const auto radius = m.get("radius");
    const auto radii = m.get("radii");
    if (radius && radii) radii->fail("give either radius or radii, not both");
    if (!radius && !radii) src_.fail(join(m.path(), "radius"), v.node().Mark(), "missing required key (give radius or radii)");
    if (radius) {
      b.radius = positive(*radius);
      b.radii.assign(b.positions.size(), b.radius);
    } else {
      const auto items = radii->sequence();
      if (items.size() != b.positions.size())
        radii->fail("expected one radius per position (" + std::to_string(b.positions.size()) + "), got " +
                    std::to_string(items.size()));
      for (const auto& item : items) b.radii.push_back(positive(item));
      b.radius = *std::max_element(b.radii.begin(), b.radii.end());
    }
  } else if (b.kind == "lattice" || b.kind == "random_fill") {
    // Exactly one of `radius` and `radius_distribution` (then `radius` is the distribution's largest).
    const auto rv = m.get("radius");
    const auto dv = m.get("radius_distribution");
    if (rv && dv) dv->fail("give either 'radius' or 'radius_distribution', not both");
    if (!rv && !dv) m.need("radius");  // fails: missing required key
    if (rv) {
      b.radius = positive(*rv);
    } else {
      b.radius_distribution = radius_distribution(*dv);
      b.radius = b.radius_distribution.max;
    }
    region(m, b, cfg);
    if (b.kind == "lattice") {
      const Value sv = m.need("spacing");
      b.spacing = positive(sv);
      require(b.spacing >= 2.0 * b.radius, sv, "must be at least the " + std::string(dv ? "largest " : "") + "diameter " +
              std::to_string(2.0 * b.radius) + " (particles would overlap)");
      if (auto j = m.get("jitter")) b.jitter = non_negative(*j);
    } else {
      const Value cv = m.need("count");
      b.count = static_cast<std::size_t>(positive_long(cv));
      // Random sequential addition of equal particles jams at a solid fraction of about 0.547 (discs) or
      // 0.38 (spheres): a larger count can never be placed, and the attempts would run for ever. A size
      // distribution packs denser, so it is bounded by its smallest grains at the densest packing.
      const bool sized = b.radius_distribution.kind != "none";
      const double jam = sized ? (dim_ == 2 ? 0.9069 : 0.7405) : (dim_ == 2 ? 0.547 : 0.382);
      const double r = sized ? b.radius_distribution.min : b.radius;
      double space = 1;
      for (int k = 0; k < used_axes(dim_); ++k) space *= b.region_hi[k] - b.region_lo[k];
      const double each = dim_ == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * std::pow(r, 3);
      const double most = std::min(5e7, std::floor(jam * space / each));
      if (static_cast<double>(b.count) > most)
        cv.fail("cannot place " + cv.node().Scalar() + " particles of " + (sized ? "smallest " : "") + "radius " +
                std::to_string(r) + " m without overlap in the region: at most " +
                std::to_string(static_cast<long long>(most)) +
                (most >= 5e7 ? std::string(" (the limit of random_fill)")
                             : std::string(sized ? " (the densest packing, at " : " (random sequential addition jams at ") +
                                   "a solid fraction of " + (dim_ == 2 ? (sized ? "0.907" : "0.547") : (sized ? "0.741" : "0.382")) + ")") +
                "; lower count or enlarge the region");
    }
    if (auto s = m.get("seed")) {
      const long long seed = s->integer();
      require(seed >= 0, *s, "must not be negative, got " + s->node().Scalar());
      b.seed = static_cast<std::uint64_t>(seed);
    }
    if (auto vel = m.get("velocity")) b.velocity = vel->vec(dim_);
  } else {  // lammps_data
    const Value fv = m.need("file");
    const fs::path path = resolve(fv.string());
    std::error_code ec;
    if (!fs::exists(path, ec)) fv.fail("cannot open '" + path.string() + "': no such file");
    if (!fs::is_regular_file(path, ec)) fv.fail("'" + path.string() + "' is not a regular file");
    b.path = path.string();
  }
  m.done();
  return b;
}

// `radius_distribution: {kind: uniform, min, max}`, `{kind: lognormal, median, sigma, min, max}` or
// `{kind: sieve, classes: [edges], mass_fractions: [...]}`.
RadiusDistribution CaseParser::radius_distribution(const Value& v) {
  const Map m = v.map();
  RadiusDistribution d;
  d.kind = m.need("kind").choice({"uniform", "lognormal", "sieve"});
  if (d.kind == "sieve") {
    sieve_table(m, d);
    m.done();
    return d;
  }
  d.min = positive(m.need("min"));
  const Value maxv = m.need("max");
  d.max = positive(maxv);
  if (!(d.max > d.min)) maxv.fail("max must be greater than min");
  if (d.kind == "lognormal") {
    d.median = positive(m.need("median"));
    const Value sv = m.need("sigma");
    // sigma 0 is every particle at the median: the monodisperse end of a size-distribution effect.
    d.sigma = non_negative(sv);
    if (d.sigma == 0) {
      if (d.median < d.min || d.median > d.max) sv.fail("sigma 0 puts every radius at the median, which must lie in [min, max]");
    } else {
      // The truncation interval must hold a fair share of the distribution (draws resample outside it).
      const auto Phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
      const double p = Phi(std::log(d.max / d.median) / d.sigma) - Phi(std::log(d.min / d.median) / d.sigma);
      if (!(p >= 1e-3))
        maxv.fail("[min, max] holds only " + std::to_string(p) + " of the lognormal's probability (at least 0.001 needed)");
    }
  }
  m.done();
  return d;
}

// A sieve analysis: K + 1 class edges (radii, m, strictly increasing) and K mass fractions (>= 0, sum 1
// within 1e-6); min and max are the outer edges of the classes that hold mass (they size dt and the cutoff).
void CaseParser::sieve_table(const Map& m, RadiusDistribution& d) {
  for (const char* key : {"min", "max", "median", "sigma"})
    if (auto extra = m.get(key)) extra->fail("a sieve distribution takes its range from 'classes'; remove this key");
  const Value cv = m.need("classes");
  const Value fv = m.need("mass_fractions");
  const auto edges = cv.sequence();
  const auto fractions = fv.sequence();
  if (edges.size() < 2) cv.fail("expected at least 2 class edges (radii, increasing), got " + std::to_string(edges.size()));
  if (fractions.size() + 1 != edges.size())
    fv.fail("expected one mass fraction per class: " + std::to_string(edges.size() - 1) + " for " + std::to_string(edges.size()) +
            " class edges, got " + std::to_string(fractions.size()));
  for (std::size_t k = 0; k < edges.size(); ++k) {
    d.classes.push_back(positive(edges[k]));
    if (k > 0 && !(d.classes[k] > d.classes[k - 1]))
      edges[k].fail("class edges must increase: " + std::to_string(d.classes[k]) + " after " + std::to_string(d.classes[k - 1]));
  }
  double sum = 0;
  for (const auto& f : fractions) {
    d.mass_fractions.push_back(non_negative(f));
    sum += d.mass_fractions.back();
  }
  if (!(std::abs(sum - 1.0) <= 1e-6)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", sum);
    fv.fail(std::string("mass fractions must sum to 1 (within 1e-6), they sum to ") + buf);
  }
  std::size_t first = 0, last = d.mass_fractions.size() - 1;
  while (d.mass_fractions[first] == 0.0) ++first;
  while (d.mass_fractions[last] == 0.0) --last;
  d.min = d.classes[first];
  d.max = d.classes[last + 1];
}

}  // namespace sandshot::io::case_reader
