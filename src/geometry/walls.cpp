#include <sandshot/geometry/walls.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace sandshot::geometry {

namespace {

// Unit vector perpendicular to d, in the x-y plane when d has an x-y component (2-D segments);
// any perpendicular otherwise, so a centre lying exactly on a segment never yields a NaN normal.
Vec3 perpendicular(const Vec3& d) {
  const Vec3 xy(-d.y(), d.x(), 0.0);
  if (xy.squaredNorm() > 0) return xy.normalized();
  if (d.squaredNorm() > 0) return d.unitOrthogonal();
  return Vec3::UnitY();
}

// Closest point on segment [a, b]; `interior` tells whether it lies strictly between the endpoints.
Vec3 closest_on_segment(const Vec3& a, const Vec3& b, const Vec3& p, bool& interior) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0) {
    interior = false;
    return a;
  }
  const double t = (p - a).dot(ab) / len2;
  if (t <= 0) {
    interior = false;
    return a;
  }
  if (t >= 1) {
    interior = false;
    return b;
  }
  interior = true;
  return a + t * ab;
}

// Closest point on triangle abc (Ericson, Real-Time Collision Detection, sec. 5.1.5): Voronoi
// regions tested in order vertex, edge, face; `interior` is true only for the face region.
Vec3 closest_on_triangle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p, bool& interior) {
  interior = false;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(denom > 0)) {
    // Degenerate (zero-area) triangle: the edges are the whole primitive.
    bool unused = false;
    Vec3 best = closest_on_segment(a, b, p, unused);
    for (const auto& [u, w] : {std::pair{b, c}, std::pair{c, a}}) {
      const Vec3 q = closest_on_segment(u, w, p, unused);
      if ((p - q).squaredNorm() < (p - best).squaredNorm()) best = q;
    }
    return best;
  }
  interior = true;
  const double v = vb / denom, w = vc / denom;
  return a + v * ab + w * ac;
}

// Unit normal from (p - q), falling back to `fallback` when p lies on the primitive.
void set_normal(ClosestPoint& r, const Vec3& p, const Vec3& fallback) {
  const Vec3 d = p - r.point;
  r.distance = d.norm();
  r.normal = r.distance > 0 ? Vec3(d / r.distance) : fallback;
}

Vec3 face_normal_or_z(const Primitive& prim) {
  if (prim.normal.squaredNorm() > 0) return prim.normal;
  if (prim.vertices.size() >= 3) {
    const Vec3 n = (prim.vertices[1] - prim.vertices[0]).cross(prim.vertices[2] - prim.vertices[0]);
    if (n.squaredNorm() > 0) return n.normalized();
  }
  return Vec3::UnitZ();
}

std::string vec_str(const Vec3& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

double box_distance2(const Vec3& lo, const Vec3& hi, const Vec3& p) {
  const Vec3 d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.squaredNorm();
}

// Linear scan of one wall (query point q already in the wall's frame): planes by signed distance,
// finite primitives by the distance from q to their bounding box.
template <class Boxes, class Out>
void scan_wall(const std::vector<Primitive>& prims, const Boxes& boxes, int w, const Vec3& q, double reach, Out& out) {
  const double reach2 = reach * reach;
  for (std::size_t k = 0; k < prims.size(); ++k) {
    const Primitive& pr = prims[k];
    const bool near = pr.kind == PrimitiveKind::plane ? (q - pr.vertices[0]).dot(pr.normal) <= reach
                                                      : box_distance2(boxes[k].lo, boxes[k].hi, q) <= reach2;
    if (near) out.push_back({w, static_cast<int>(k)});
  }
}

}  // namespace

ClosestPoint closest_point(const Primitive& prim, const Vec3& shift, const Vec3& p) {
  ClosestPoint r;
  const auto& v = prim.vertices;
  switch (prim.kind) {
    case PrimitiveKind::plane: {
      r.normal = prim.normal;
      r.distance = (p - (v[0] + shift)).dot(prim.normal);
      r.point = p - r.distance * prim.normal;
      r.on_face = true;
      return r;
    }
    case PrimitiveKind::segment: {
      bool interior = false;
      r.point = closest_on_segment(v[0] + shift, v[1] + shift, p, interior);
      r.on_face = interior;
      set_normal(r, p, perpendicular(v[1] - v[0]));
      return r;
    }
    case PrimitiveKind::triangle: {
      bool interior = false;
      r.point = closest_on_triangle(v[0] + shift, v[1] + shift, v[2] + shift, p, interior);
      r.on_face = interior;
      set_normal(r, p, face_normal_or_z(prim));
      return r;
    }
    case PrimitiveKind::polygon: {
      // Convex and counter-clockwise about its normal (make_polygon checks): the projection is inside
      // when it is left of every edge; otherwise the nearest point lies on the boundary.
      const Vec3& n = prim.normal;
      const Vec3 q0 = p - (p - (v[0] + shift)).dot(n) * n;
      const std::size_t m = v.size();
      bool inside = true, strict = true;
      for (std::size_t i = 0; i < m && inside; ++i) {
        const Vec3 a = v[i] + shift, b = v[(i + 1) % m] + shift;
        const double s = (b - a).cross(q0 - a).dot(n);
        if (s < 0) inside = false;
        if (s <= 0) strict = false;
      }
      if (inside) {
        r.point = q0;
        r.on_face = strict;
      } else {
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < m; ++i) {
          bool interior = false;
          const Vec3 q = closest_on_segment(v[i] + shift, v[(i + 1) % m] + shift, p, interior);
          const double d2 = (p - q).squaredNorm();
          if (d2 < best) {
            best = d2;
            r.point = q;
          }
        }
        r.on_face = false;
      }
      set_normal(r, p, n);
      return r;
    }
  }
  throw std::logic_error("closest_point: unknown primitive kind");
}

Primitive make_plane(const Vec3& point, const Vec3& normal) {
  if (!(normal.norm() > 0) || !normal.allFinite() || !point.allFinite())
    throw std::invalid_argument("make_plane: normal " + vec_str(normal) + " must be finite and non-zero");
  return Primitive{PrimitiveKind::plane, {point}, normal.normalized()};
}

Primitive make_segment(const Vec3& a, const Vec3& b) {
  // Normal: the left-hand perpendicular in the x-y plane (for information; contacts use p - q).
  return Primitive{PrimitiveKind::segment, {a, b}, perpendicular(b - a)};
}

Primitive make_triangle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  return Primitive{PrimitiveKind::triangle, {a, b, c}, n.squaredNorm() > 0 ? Vec3(n.normalized()) : Vec3::Zero()};
}

Primitive make_polygon(const std::vector<Vec3>& vertices) {
  const std::size_t m = vertices.size();
  if (m < 3)
    throw std::invalid_argument("make_polygon: a polygon needs at least 3 vertices, got " + std::to_string(m));
  Vec3 lo = vertices[0], hi = vertices[0], centroid = Vec3::Zero();
  for (const Vec3& v : vertices) {
    if (!v.allFinite()) throw std::invalid_argument("make_polygon: non-finite vertex " + vec_str(v));
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    centroid += v;
  }
  centroid /= static_cast<double>(m);
  const double size = (hi - lo).norm();
  // Newell's method: the area-weighted normal of the vertex loop, right-hand rule, robust to
  // collinear vertex triples.
  Vec3 newell = Vec3::Zero();
  for (std::size_t i = 0; i < m; ++i) newell += vertices[i].cross(vertices[(i + 1) % m]);
  if (!(newell.norm() > 1e-12 * size * size))
    throw std::invalid_argument("make_polygon: vertices are collinear or coincident (zero area)");
  const Vec3 n = newell.normalized();
  const double tol = 1e-9 * size;
  for (std::size_t i = 0; i < m; ++i) {
    const double off = std::abs((vertices[i] - centroid).dot(n));
    if (off > tol) {
      std::ostringstream s;
      s << "make_polygon: vertices are not planar (vertex " << i << " is " << off
        << " from the mean plane, tolerance " << tol << ")";
      throw std::invalid_argument(s.str());
    }
  }
  // Convex and simple: every turn is left (or straight) about n and the turns add up to one full
  // revolution (a pentagram turns left everywhere but winds twice).
  double turning = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const Vec3 e0 = vertices[(i + 1) % m] - vertices[i];
    const Vec3 e1 = vertices[(i + 2) % m] - vertices[(i + 1) % m];
    if (!(e0.norm() > 1e-12 * size))
      throw std::invalid_argument("make_polygon: vertices " + std::to_string(i) + " and " +
                                  std::to_string((i + 1) % m) + " coincide");
    const double angle = std::atan2(e0.cross(e1).dot(n), e0.dot(e1));
    if (angle < -1e-9 || angle > std::numbers::pi - 1e-9)
      throw std::invalid_argument("make_polygon: polygon is not convex (turns back at vertex " +
                                  std::to_string((i + 1) % m) + ")");
    turning += angle;
  }
  if (std::abs(turning - 2 * std::numbers::pi) > 1e-6)
    throw std::invalid_argument("make_polygon: polygon is not convex (self-intersecting, winds " +
                                std::to_string(static_cast<int>(std::lround(turning / (2 * std::numbers::pi)))) +
                                " times)");
  return Primitive{PrimitiveKind::polygon, vertices, n};
}

std::vector<Primitive> make_box(const Vec3& lo, const Vec3& hi, bool inside, int dimension) {
  if (dimension != 2 && dimension != 3)
    throw std::invalid_argument("make_box: dimension must be 2 or 3, got " + std::to_string(dimension));
  for (int a = 0; a < dimension; ++a)
    if (!(lo[a] < hi[a]))
      throw std::invalid_argument("make_box: lo " + vec_str(lo) + " must be below hi " + vec_str(hi) +
                                  " in every coordinate");
  std::vector<Primitive> out;
  if (dimension == 2) {
    const Vec3 l(lo.x(), lo.y(), 0), h(hi.x(), hi.y(), 0);
    if (inside) {
      out.push_back(make_plane(l, Vec3::UnitX()));
      out.push_back(make_plane(h, -Vec3::UnitX()));
      out.push_back(make_plane(l, Vec3::UnitY()));
      out.push_back(make_plane(h, -Vec3::UnitY()));
    } else {
      // Clockwise, so each segment's left-hand normal points out of the block.
      const Vec3 c[4] = {l, Vec3(l.x(), h.y(), 0), h, Vec3(h.x(), l.y(), 0)};
      for (int i = 0; i < 4; ++i) out.push_back(make_segment(c[i], c[(i + 1) % 4]));
    }
    return out;
  }
  for (int a = 0; a < 3; ++a) {
    if (inside) {
      out.push_back(make_plane(lo, Vec3::Unit(a)));
      out.push_back(make_plane(hi, -Vec3::Unit(a)));
      continue;
    }
    // Axes u, w with e_u x e_w = e_a: the loop (u,w) lo-lo, hi-lo, hi-hi, lo-hi faces +e_a.
    const int u = (a + 1) % 3, w = (a + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      const double x = side == 0 ? lo[a] : hi[a];
      std::vector<Vec3> face(4, Vec3::Zero());
      const double us[4] = {lo[u], hi[u], hi[u], lo[u]}, ws[4] = {lo[w], lo[w], hi[w], hi[w]};
      for (int i = 0; i < 4; ++i) {
        face[i][a] = x;
        face[i][u] = us[i];
        face[i][w] = ws[i];
      }
      if (side == 0) std::reverse(face.begin(), face.end());  // the lo face looks along -e_a
      out.push_back(make_polygon(face));
    }
  }
  return out;
}

WallSet::WallSet(std::vector<Wall> walls) : walls_(std::move(walls)) {
  boxes_.resize(walls_.size());
  grids_.resize(walls_.size());
  planes_.resize(walls_.size());
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const auto& prims = walls_[w].primitives;
    auto& boxes = boxes_[w];
    boxes.resize(prims.size());
    std::size_t finite = 0;
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    double mean_size = 0;
    for (std::size_t k = 0; k < prims.size(); ++k) {
      const Primitive& pr = prims[k];
      const std::size_t need = pr.kind == PrimitiveKind::plane     ? 1
                               : pr.kind == PrimitiveKind::segment ? 2
                                                                   : 3;
      if (pr.vertices.size() < need || (pr.kind == PrimitiveKind::triangle && pr.vertices.size() != 3))
        throw std::invalid_argument("WallSet: wall '" + walls_[w].name + "' primitive " + std::to_string(k) +
                                    " has " + std::to_string(pr.vertices.size()) + " vertices");
      if (pr.kind == PrimitiveKind::plane) {
        planes_[w].push_back(static_cast<int>(k));
        continue;
      }
      Box b{pr.vertices[0], pr.vertices[0]};
      for (const Vec3& v : pr.vertices) {
        b.lo = b.lo.cwiseMin(v);
        b.hi = b.hi.cwiseMax(v);
      }
      boxes[k] = b;
      lo = lo.cwiseMin(b.lo);
      hi = hi.cwiseMax(b.hi);
      mean_size += (b.hi - b.lo).maxCoeff();
      ++finite;
    }
    if (finite <= grid_threshold) continue;
    // Bin edge about the mean primitive size, so each primitive spans a few bins and each bin holds a
    // few primitives; capped so a mesh with one huge outlier cannot ask for an enormous grid.
    mean_size /= static_cast<double>(finite);
    const Vec3 extent = hi - lo;
    double h = std::max(mean_size, extent.maxCoeff() / 256.0);
    if (!(h > 0)) h = 1.0;
    Grid& g = grids_[w];
    auto dims = [&](double edge) {
      std::size_t cells = 1;
      for (int a = 0; a < 3; ++a) {
        g.n[a] = std::max(1, static_cast<int>(std::ceil(extent[a] / edge)));
        cells *= static_cast<std::size_t>(g.n[a]);
      }
      return cells;
    };
    while (dims(h) > std::max<std::size_t>(8 * finite, 4096)) h *= 1.5;
    g.origin = lo;
    g.top = hi;
    g.inv_h = 1.0 / h;
    const std::size_t cells = dims(h);
    auto cell_range = [&](const Vec3& a, const Vec3& b, std::array<int, 3>& c0, std::array<int, 3>& c1) {
      for (int d = 0; d < 3; ++d) {
        c0[d] = std::clamp(static_cast<int>(std::floor((a[d] - g.origin[d]) * g.inv_h)), 0, g.n[d] - 1);
        c1[d] = std::clamp(static_cast<int>(std::floor((b[d] - g.origin[d]) * g.inv_h)), 0, g.n[d] - 1);
      }
    };
    // Two passes (count, then fill) build the compressed bin lists without per-bin vectors.
    g.start.assign(cells + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<int> fill;
      if (pass == 1) {
        for (std::size_t c = 0; c < cells; ++c) g.start[c + 1] += g.start[c];
        g.items.resize(static_cast<std::size_t>(g.start[cells]));
        fill.assign(g.start.begin(), g.start.end() - 1);
      }
      for (std::size_t k = 0; k < prims.size(); ++k) {
        if (prims[k].kind == PrimitiveKind::plane) continue;
        std::array<int, 3> c0{}, c1{};
        cell_range(boxes[k].lo, boxes[k].hi, c0, c1);
        for (int z = c0[2]; z <= c1[2]; ++z)
          for (int y = c0[1]; y <= c1[1]; ++y)
            for (int x = c0[0]; x <= c1[0]; ++x) {
              const std::size_t c = static_cast<std::size_t>(x + g.n[0] * (y + g.n[1] * z));
              if (pass == 0)
                ++g.start[c + 1];
              else
                g.items[static_cast<std::size_t>(fill[c]++)] = static_cast<int>(k);
            }
      }
    }
  }
}

std::size_t WallSet::grid_cells(int wall) const {
  const Grid& g = grids_.at(static_cast<std::size_t>(wall));
  return g.start.empty() ? 0 : g.start.size() - 1;
}

void WallSet::candidates(const Vec3& p, double reach, double time, std::vector<Candidate>& out) const {
  const double reach2 = reach * reach;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const Wall& wall = walls_[w];
    if (!wall.active(time)) continue;
    const Grid& g = grids_[w];
    const Vec3 q = p - wall.displacement(time);  // query in the wall's own frame
    if (g.start.empty()) {
      // Few primitives: a linear scan is as fast as any index and keeps the primitive order.
      scan_wall(wall.primitives, boxes_[w], static_cast<int>(w), q, reach, out);
      continue;
    }
    const std::size_t first = out.size();
    for (int k : planes_[w])
      if ((q - wall.primitives[static_cast<std::size_t>(k)].vertices[0])
              .dot(wall.primitives[static_cast<std::size_t>(k)].normal) <= reach)
        out.push_back({static_cast<int>(w), k});
    // Bins overlapped by the query cube, grown by a millionth of a bin so that rounding in the bin
    // index can never drop a box that the exact test below would accept.
    const double r = reach + 1e-6 / g.inv_h;
    int c0[3], c1[3];
    bool any = true;
    for (int d = 0; d < 3; ++d) {
      if (q[d] + r < g.origin[d] || q[d] - r > g.top[d]) {
        any = false;
        break;
      }
      const double top = static_cast<double>(g.n[d] - 1);
      c0[d] = static_cast<int>(std::clamp(std::floor((q[d] - r - g.origin[d]) * g.inv_h), 0.0, top));
      c1[d] = static_cast<int>(std::clamp(std::floor((q[d] + r - g.origin[d]) * g.inv_h), 0.0, top));
    }
    if (any) {
      for (int z = c0[2]; z <= c1[2]; ++z)
        for (int y = c0[1]; y <= c1[1]; ++y)
          for (int x = c0[0]; x <= c1[0]; ++x) {
            const std::size_t c = static_cast<std::size_t>(x + g.n[0] * (y + g.n[1] * z));
            for (int i = g.start[c]; i < g.start[c + 1]; ++i) {
              const int k = g.items[static_cast<std::size_t>(i)];
              const Box& b = boxes_[w][static_cast<std::size_t>(k)];
              if (box_distance2(b.lo, b.hi, q) <= reach2) out.push_back({static_cast<int>(w), k});
            }
          }
    }
    // A primitive spanning several bins is found once per bin: sort this wall's tail and de-duplicate,
    // which also gives the same ascending order as the linear scan.
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
              [](const Candidate& a, const Candidate& b) { return a.primitive < b.primitive; });
    out.erase(std::unique(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
                          [](const Candidate& a, const Candidate& b) { return a.primitive == b.primitive; }),
              out.end());
  }
}

void WallSet::candidates_linear_scan(const Vec3& p, double reach, double time, std::vector<Candidate>& out) const {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const Wall& wall = walls_[w];
    if (!wall.active(time)) continue;
    scan_wall(wall.primitives, boxes_[w], static_cast<int>(w), p - wall.displacement(time), reach, out);
  }
}

double WallSet::max_displacement(double t0, double t1) const {
  double m = 0;
  for (const Wall& w : walls_)
    if (w.active(t0)) m = std::max(m, w.velocity.norm() * (t1 - t0));
  return m;
}

}  // namespace sandshot::geometry
