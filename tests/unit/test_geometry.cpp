#include <sandshot/geometry/walls.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <utility>

using namespace sandshot;
using namespace sandshot::geometry;

namespace {

// Dense samples of a triangle's surface (barycentric grid, edges and vertices included).
void sample_triangle(const Vec3& a, const Vec3& b, const Vec3& c, int n, std::vector<Vec3>& out) {
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n - i; ++j) {
      const double u = static_cast<double>(i) / n, v = static_cast<double>(j) / n;
      out.push_back(a + u * (b - a) + v * (c - a));
    }
}

double sampled_min(const std::vector<Vec3>& samples, const Vec3& p) {
  double m = std::numeric_limits<double>::infinity();
  for (const Vec3& s : samples) m = std::min(m, (p - s).norm());
  return m;
}

// Distance from q to a convex planar polygon (fan of triangles), exact, for "q lies on it".
double off_polygon(const std::vector<Vec3>& v, const Vec3& q) {
  double m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i + 1 < v.size(); ++i) {
    const Primitive t = make_triangle(v[0], v[i], v[i + 1]);
    m = std::min(m, closest_point(t, Vec3::Zero(), q).distance);
  }
  return m;
}

// Checks shared by all finite primitives: q is the true minimum (never above the sampled one),
// the sampled minimum is within the sampling spacing of it, and the normal is (p - q)/|p - q|.
void check_against_samples(const ClosestPoint& r, const Vec3& p, const std::vector<Vec3>& samples, double spacing) {
  const double brute = sampled_min(samples, p);
  EXPECT_LE(r.distance, brute + 1e-12) << "p=" << p.transpose();
  EXPECT_GE(r.distance, brute - spacing) << "p=" << p.transpose();
  EXPECT_NEAR(r.distance, (p - r.point).norm(), 1e-12);
  EXPECT_NEAR(r.normal.norm(), 1.0, 1e-12);
  if (r.distance > 1e-9) {
    EXPECT_LT((r.normal - (p - r.point) / r.distance).norm(), 1e-12);
  }
}

std::vector<Vec3> random_points(std::mt19937_64& rng, const Vec3& lo, const Vec3& hi, int n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(lo + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(hi - lo));
  return pts;
}

}  // namespace

TEST(GeometryClosestPoint, TriangleAllRegionsMatchBruteForce) {
  const Vec3 a(0.1, -0.2, 0.05), b(1.3, 0.1, -0.2), c(0.4, 0.9, 0.3);
  const Vec3 shift(0.25, -0.5, 1.0);
  const Primitive tri = make_triangle(a, b, c);
  std::vector<Vec3> samples;
  const int n = 300;
  sample_triangle(a + shift, b + shift, c + shift, n, samples);
  const double spacing = 1.5 / n;
  std::mt19937_64 rng(42);
  // Region of the closest point, from its barycentric coordinates: 0 face, 1-3 edges, 4-6 vertices.
  int hits[7] = {0, 0, 0, 0, 0, 0, 0};
  for (const Vec3& p : random_points(rng, Vec3(-1.5, -1.5, -1.0) + shift, Vec3(2.5, 2.5, 1.5) + shift, 1500)) {
    const ClosestPoint r = closest_point(tri, shift, p);
    check_against_samples(r, p, samples, spacing);
    // q on the triangle: barycentric coordinates in [0,1] and on its plane.
    const Vec3 e0 = b - a, e1 = c - a, d = r.point - shift - a;
    Eigen::Matrix<double, 3, 2> m;
    m << e0, e1;
    const Eigen::Vector2d uv = m.colPivHouseholderQr().solve(d);
    EXPECT_LT((m * uv - d).norm(), 1e-12);
    const double w0 = 1 - uv[0] - uv[1], w1 = uv[0], w2 = uv[1];
    const double tol = 1e-12;
    EXPECT_GE(std::min({w0, w1, w2}), -tol);
    const int zeros = (w0 < tol) + (w1 < tol) + (w2 < tol);
    int region = 0;
    if (zeros == 2) region = 4 + (w0 > tol ? 0 : w1 > tol ? 1 : 2);
    if (zeros == 1) region = 1 + (w2 < tol ? 0 : w0 < tol ? 1 : 2);
    ++hits[region];
    EXPECT_EQ(r.on_face, region == 0) << "p=" << p.transpose();
  }
  for (int k = 0; k < 7; ++k) EXPECT_GT(hits[k], 10) << "region " << k << " not sampled";
}

TEST(GeometryClosestPoint, TriangleCentreOnFaceGivesFaceNormal) {
  const Primitive tri = make_triangle(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0));
  const ClosestPoint r = closest_point(tri, Vec3::Zero(), Vec3(0.25, 0.25, 0));
  EXPECT_NEAR(r.distance, 0.0, 1e-15);
  EXPECT_NEAR((r.normal - Vec3::UnitZ()).norm(), 0.0, 1e-15);
  EXPECT_TRUE(r.on_face);
  // Two-sided: from below the normal points down.
  const ClosestPoint below = closest_point(tri, Vec3::Zero(), Vec3(0.25, 0.25, -0.5));
  EXPECT_NEAR(below.distance, 0.5, 1e-15);
  EXPECT_NEAR((below.normal + Vec3::UnitZ()).norm(), 0.0, 1e-15);
}

TEST(GeometryClosestPoint, PolygonSquareAndPentagonMatchBruteForce) {
  // A unit square and a regular pentagon, both tilted out of the coordinate planes.
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized())).toRotationMatrix();
  const Vec3 centre(0.3, -0.4, 0.2);
  std::vector<std::vector<Vec3>> shapes(2);
  for (int i = 0; i < 4; ++i) {
    const double x = (i == 1 || i == 2) ? 0.5 : -0.5, y = i >= 2 ? 0.5 : -0.5;
    shapes[0].push_back(centre + rot * Vec3(x, y, 0));
  }
  for (int i = 0; i < 5; ++i) {
    const double th = 2 * std::numbers::pi * i / 5;
    shapes[1].push_back(centre + rot * Vec3(0.8 * std::cos(th), 0.8 * std::sin(th), 0));
  }
  const Vec3 shift(-0.1, 0.2, 0.3);
  std::mt19937_64 rng(7);
  for (const auto& verts : shapes) {
    const Primitive poly = make_polygon(verts);
    EXPECT_NEAR((poly.normal - rot * Vec3::UnitZ()).norm(), 0.0, 1e-12);  // counter-clockwise about +z'
    std::vector<Vec3> shifted, samples;
    for (const Vec3& v : verts) shifted.push_back(v + shift);
    for (std::size_t i = 1; i + 1 < shifted.size(); ++i) sample_triangle(shifted[0], shifted[i], shifted[i + 1], 200, samples);
    int inside = 0, outside = 0;
    for (const Vec3& p : random_points(rng, centre + shift - Vec3::Constant(1.5), centre + shift + Vec3::Constant(1.5), 800)) {
      const ClosestPoint r = closest_point(poly, shift, p);
      check_against_samples(r, p, samples, 1.7 / 200);
      EXPECT_LT(off_polygon(shifted, r.point), 1e-12);
      (r.on_face ? inside : outside)++;
      if (r.on_face) {
        EXPECT_NEAR(std::abs((p - r.point).dot(poly.normal)), r.distance, 1e-12);
      }
    }
    EXPECT_GT(inside, 20);
    EXPECT_GT(outside, 20);
  }
}

TEST(GeometryClosestPoint, SegmentIn3DAnd2DMatchesBruteForce) {
  const Vec3 a(0.2, -0.3, 0.4), b(1.1, 0.8, -0.2), shift(0.5, 0.5, -0.5);
  const Primitive seg = make_segment(a, b);
  std::vector<Vec3> samples;
  const int n = 20000;
  for (int i = 0; i <= n; ++i) samples.push_back(a + shift + (static_cast<double>(i) / n) * (b - a));
  std::mt19937_64 rng(3);
  int ends = 0, middle = 0;
  for (const Vec3& p : random_points(rng, Vec3::Constant(-1.5), Vec3::Constant(2.5), 1500)) {
    const ClosestPoint r = closest_point(seg, shift, p);
    check_against_samples(r, p, samples, 1.6 / n);
    // q on the segment: collinear with a, b and between them.
    const Vec3 d = r.point - shift - a;
    const double t = d.dot(b - a) / (b - a).squaredNorm();
    EXPECT_LT((d - t * (b - a)).norm(), 1e-12);
    EXPECT_GE(t, -1e-12);
    EXPECT_LE(t, 1 + 1e-12);
    const bool at_end = (r.point - shift - a).norm() < 1e-14 || (r.point - shift - b).norm() < 1e-14;
    EXPECT_EQ(r.on_face, !at_end);
    (at_end ? ends : middle)++;
  }
  EXPECT_GT(ends, 50);
  EXPECT_GT(middle, 50);
  // A 2-D segment with the centre exactly on it: the normal is perpendicular, in the x-y plane.
  const Primitive flat = make_segment(Vec3(0, 0, 0), Vec3(2, 1, 0));
  const ClosestPoint on = closest_point(flat, Vec3::Zero(), Vec3(1, 0.5, 0));
  EXPECT_EQ(on.distance, 0.0);
  EXPECT_NEAR(on.normal.norm(), 1.0, 1e-15);
  EXPECT_NEAR(on.normal.dot(Vec3(2, 1, 0)), 0.0, 1e-15);
  EXPECT_EQ(on.normal.z(), 0.0);
}

TEST(GeometryClosestPoint, PlaneSignedDistanceBothSides) {
  const Vec3 n = Vec3(1, -2, 2) / 3.0, pt(0.5, 0.1, -0.3), shift(0, 0, 0.6);
  const Primitive plane = make_plane(pt, 3.0 * n);  // normalised by the builder
  EXPECT_NEAR((plane.normal - n).norm(), 0.0, 1e-15);
  std::mt19937_64 rng(11);
  int front = 0, behind = 0;
  for (const Vec3& p : random_points(rng, Vec3::Constant(-2), Vec3::Constant(2), 500)) {
    const ClosestPoint r = closest_point(plane, shift, p);
    const double expected = (p - pt - shift).dot(n);
    EXPECT_NEAR(r.distance, expected, 1e-13);
    EXPECT_NEAR((r.point - pt - shift).dot(n), 0.0, 1e-13);  // q on the plane
    EXPECT_NEAR((p - r.point).norm(), std::abs(expected), 1e-13);
    EXPECT_NEAR((r.normal - n).norm(), 0.0, 1e-15);
    EXPECT_TRUE(r.on_face);
    (expected > 0 ? front : behind)++;
  }
  EXPECT_GT(front, 100);
  EXPECT_GT(behind, 100);
  EXPECT_THROW(make_plane(pt, Vec3::Zero()), std::invalid_argument);
}

TEST(GeometryPolygon, RejectsTooFewNonPlanarNonConvex) {
  EXPECT_THROW(make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0)}), std::invalid_argument);
  try {
    make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0)});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 3 vertices"), std::string::npos) << e.what();
  }
  // Non-planar: one corner of a unit square lifted by 1e-6 (tolerance 1e-9 of the size).
  EXPECT_THROW(make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 1e-6), Vec3(0, 1, 0)}), std::invalid_argument);
  EXPECT_NO_THROW(make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 1e-13), Vec3(0, 1, 0)}));
  // Non-convex: a dart (reflex vertex at (0.5, 0.3)).
  try {
    make_polygon({Vec3(0, 0, 0), Vec3(0.5, 0.3, 0), Vec3(1, 0, 0), Vec3(0.5, 1, 0)});
    ADD_FAILURE() << "dart accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not convex"), std::string::npos) << e.what();
  }
  // Self-intersecting pentagram: turns the same way everywhere but winds twice.
  std::vector<Vec3> star;
  for (int i = 0; i < 5; ++i) {
    const double th = 4 * std::numbers::pi * i / 5;
    star.emplace_back(std::cos(th), std::sin(th), 0);
  }
  EXPECT_THROW(make_polygon(star), std::invalid_argument);
  // Collinear points and a repeated vertex are rejected too.
  EXPECT_THROW(make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)}), std::invalid_argument);
  EXPECT_THROW(make_polygon({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}), std::invalid_argument);
  // Right-hand rule: clockwise seen from +z gives -z.
  const Primitive cw = make_polygon({Vec3(0, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(1, 0, 0)});
  EXPECT_NEAR((cw.normal + Vec3::UnitZ()).norm(), 0.0, 1e-15);
}

TEST(GeometryBox, TwoDimensionalPlanesAndSegments) {
  const Vec3 lo(-1, 0, 5), hi(2, 3, 7);  // z ignored in 2-D
  const auto planes = make_box(lo, hi, true, 2);
  ASSERT_EQ(planes.size(), 4u);
  const Vec3 p(0.5, 1.0, 0);
  std::multiset<double> d;
  for (const auto& pl : planes) {
    EXPECT_EQ(pl.kind, PrimitiveKind::plane);
    EXPECT_EQ(pl.normal.z(), 0.0);
    EXPECT_EQ(pl.vertices[0].z(), 0.0);
    d.insert(closest_point(pl, Vec3::Zero(), p).distance);
  }
  // Inward normals: a point inside is in front of all four, at its distances to the sides.
  EXPECT_EQ(d, (std::multiset<double>{1.5, 1.5, 1.0, 2.0}));

  const auto segs = make_box(lo, hi, false, 2);
  ASSERT_EQ(segs.size(), 4u);
  std::set<std::pair<double, double>> corners;
  double length = 0;
  for (const auto& s : segs) {
    EXPECT_EQ(s.kind, PrimitiveKind::segment);
    for (const Vec3& v : s.vertices) {
      EXPECT_EQ(v.z(), 0.0);
      corners.insert({v.x(), v.y()});
    }
    length += (s.vertices[1] - s.vertices[0]).norm();
    // Stored normal points out of the block.
    const Vec3 mid = 0.5 * (s.vertices[0] + s.vertices[1]);
    EXPECT_GT(s.normal.dot(mid - Vec3(0.5, 1.5, 0)), 0.0);
  }
  EXPECT_EQ(corners, (std::set<std::pair<double, double>>{{-1, 0}, {2, 0}, {2, 3}, {-1, 3}}));
  EXPECT_DOUBLE_EQ(length, 12.0);
  EXPECT_THROW(make_box(hi, lo, true, 2), std::invalid_argument);
  EXPECT_THROW(make_box(lo, hi, true, 4), std::invalid_argument);
}

TEST(GeometryBox, ThreeDimensionalPlanesAndFaces) {
  const Vec3 lo(-1, 0, 1), hi(2, 3, 5), mid = 0.5 * (lo + hi);
  const auto planes = make_box(lo, hi, true, 3);
  ASSERT_EQ(planes.size(), 6u);
  const Vec3 p(0, 1, 2);
  std::multiset<double> d;
  Vec3 sum = Vec3::Zero();
  for (const auto& pl : planes) {
    EXPECT_EQ(pl.kind, PrimitiveKind::plane);
    d.insert(closest_point(pl, Vec3::Zero(), p).distance);
    sum += pl.normal;
    EXPECT_GT(pl.normal.dot(mid - pl.vertices[0]), 0.0);  // inward
  }
  EXPECT_EQ(d, (std::multiset<double>{1, 2, 1, 2, 1, 3}));
  EXPECT_NEAR(sum.norm(), 0.0, 1e-15);

  const auto faces = make_box(lo, hi, false, 3);
  ASSERT_EQ(faces.size(), 6u);
  double area = 0;
  for (const auto& f : faces) {
    EXPECT_EQ(f.kind, PrimitiveKind::polygon);
    ASSERT_EQ(f.vertices.size(), 4u);
    Vec3 c = Vec3::Zero();
    for (const Vec3& v : f.vertices) {
      c += v / 4.0;
      for (int a = 0; a < 3; ++a) EXPECT_TRUE(v[a] == lo[a] || v[a] == hi[a]);
    }
    EXPECT_GT(f.normal.dot(c - mid), 0.0);  // outward
    EXPECT_NEAR(std::abs(f.normal.maxCoeff()) + std::abs(f.normal.minCoeff()), 1.0, 1e-15);  // axis-aligned
    area += ((f.vertices[1] - f.vertices[0]).cross(f.vertices[2] - f.vertices[1])).norm();
  }
  EXPECT_NEAR(area, 2 * (3 * 3 + 3 * 4 + 3 * 4), 1e-12);
  // Outside the block, the nearest face point of the solid is found: above the top, 1 m away.
  const ClosestPoint top = closest_point(faces[5], Vec3::Zero(), Vec3(0, 1, 6));
  EXPECT_NEAR(top.distance, 1.0, 1e-15);
  EXPECT_NEAR((top.normal - Vec3::UnitZ()).norm(), 0.0, 1e-15);
}

namespace {

// A UV sphere of radius r about c: 2*nu*(nv-1) triangles, none degenerate.
std::vector<Primitive> sphere_mesh(const Vec3& c, double r, int nu, int nv) {
  auto at = [&](int i, int j) {
    const double th = std::numbers::pi * j / nv, ph = 2 * std::numbers::pi * i / nu;
    return Vec3(c + r * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
  };
  std::vector<Primitive> t;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const Vec3 a = at(i, j), b = at(i + 1, j), cc = at(i + 1, j + 1), d = at(i, j + 1);
      if (j != 0) t.push_back(make_triangle(a, b, cc));
      if (j != nv - 1) t.push_back(make_triangle(a, cc, d));
    }
  return t;
}

std::vector<std::pair<int, int>> as_pairs(const std::vector<WallSet::Candidate>& c) {
  std::vector<std::pair<int, int>> v;
  for (const auto& x : c) v.emplace_back(x.wall, x.primitive);
  return v;
}

}  // namespace

TEST(GeometryWallSet, MeshGridMatchesLinearScan) {
  Wall sphere{"sphere", 0, Vec3(0.1, 0, -0.05), 10.0, sphere_mesh(Vec3(0.2, -0.1, 0.3), 0.5, 60, 30)};
  // A flat plate of 2*40*40 triangles (zero thickness: the grid has one bin across z).
  Wall plate{"plate", 1, Vec3::Zero(), std::numeric_limits<double>::infinity(), {}};
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      const double h = 0.05;
      const Vec3 a(-1 + i * h, -1 + j * h, -0.5);
      plate.primitives.push_back(make_triangle(a, a + Vec3(h, 0, 0), a + Vec3(h, h, 0)));
      plate.primitives.push_back(make_triangle(a, a + Vec3(h, h, 0), a + Vec3(0, h, 0)));
    }
  plate.primitives.push_back(make_plane(Vec3(0, 0, -2), Vec3::UnitZ()));  // a plane inside a gridded wall
  Wall box{"box", 0, Vec3::Zero(), std::numeric_limits<double>::infinity(), make_box(Vec3(-3, -3, -3), Vec3(3, 3, 3), true, 3)};
  ASSERT_EQ(sphere.primitives.size(), 2u * 60 * 29);
  const WallSet set({sphere, plate, box});
  EXPECT_GT(set.grid_cells(0), 0u);
  EXPECT_GT(set.grid_cells(1), 0u);
  EXPECT_EQ(set.grid_cells(2), 0u);  // six planes: linear scan

  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ur(0.0, 0.3), ut(0.0, 2.0);
  std::size_t total = 0, exact_hits = 0;
  for (const Vec3& p : random_points(rng, Vec3::Constant(-1.3), Vec3::Constant(1.3), 2000)) {
    const double reach = ur(rng), t = ut(rng);
    std::vector<WallSet::Candidate> grid, linear;
    set.candidates(p, reach, t, grid);
    set.candidates_linear_scan(p, reach, t, linear);
    ASSERT_EQ(as_pairs(grid), as_pairs(linear)) << "p=" << p.transpose() << " reach=" << reach;
    total += grid.size();
    // Every primitive truly within reach is a candidate.
    const auto got = as_pairs(grid);
    const std::set<std::pair<int, int>> got_set(got.begin(), got.end());
    for (int w = 0; w < 2; ++w) {
      const Wall& wall = set.walls()[static_cast<std::size_t>(w)];
      for (std::size_t k = 0; k < wall.primitives.size(); ++k)
        if (closest_point(wall.primitives[k], wall.displacement(t), p).distance <= reach) {
          ++exact_hits;
          EXPECT_TRUE(got_set.count({w, static_cast<int>(k)})) << "missed wall " << w << " primitive " << k;
        }
    }
  }
  EXPECT_GT(exact_hits, 1000u);  // the queries do reach the meshes
  // The grid is selective: on average under a tenth of the 6,680 primitives per query.
  EXPECT_LT(static_cast<double>(total) / 2000.0, 668.0);
}

TEST(GeometryWallSet, MovingAndRemovedWalls) {
  // A lid plane moving down at 0.5 m/s, removed at t = 1 s; a fixed floor segment.
  Wall lid{"lid", 0, Vec3(0, -0.5, 0), 1.0, {make_plane(Vec3(0, 2, 0), -Vec3::UnitY())}};
  Wall ground{"ground", 1, Vec3::Zero(), std::numeric_limits<double>::infinity(), {make_segment(Vec3(-1, 0, 0), Vec3(1, 0, 0))}};
  // A moving mesh (gridded) wall: 100 triangles, moving +x at 2 m/s.
  Wall mesh{"mesh", 0, Vec3(2, 0, 0), std::numeric_limits<double>::infinity(), {}};
  for (int i = 0; i < 100; ++i) {
    const Vec3 a(0.1 * i, 5, 0);
    mesh.primitives.push_back(make_triangle(a, a + Vec3(0.1, 0, 0), a + Vec3(0, 0, 0.1)));
  }
  const WallSet set({lid, ground, mesh});
  EXPECT_GT(set.grid_cells(2), 0u);
  std::vector<WallSet::Candidate> out;
  const Vec3 p(0, 1.2, 0);
  set.candidates(p, 0.3, 0.0, out);  // lid 0.8 away: not yet
  EXPECT_TRUE(out.empty());
  set.candidates(p, 0.31, 1.0 - 1e-9, out);  // lid at y = 1.5, 0.3 away: candidate; closest point moved
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].wall, 0);
  const ClosestPoint r = closest_point(set.walls()[0].primitives[0], set.walls()[0].displacement(0.999), p);
  EXPECT_NEAR(r.distance, 1.5005 - 1.2, 1e-12);
  out.clear();
  set.candidates(Vec3(0, 1.2, 0), 0.3, 1.0, out);  // removed at t = 1 exactly
  EXPECT_TRUE(out.empty());
  set.candidates(Vec3(0, 0.1, 0), 0.2, 5.0, out);  // the fixed floor stays
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].wall, 1);
  // The mesh at t = 1.5 s is shifted by 3 m: triangle 0 now spans x in [3, 3.1].
  out.clear();
  set.candidates(Vec3(3.05, 5, 0.02), 0.01, 1.5, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].wall, 2);
  EXPECT_EQ(out[0].primitive, 0);
  out.clear();
  set.candidates(Vec3(0.05, 5, 0.02), 0.01, 1.5, out);  // its original place is empty
  EXPECT_TRUE(out.empty());
  // Largest motion among walls active at t0: mesh 2 m/s (the lid is also counted before removal).
  EXPECT_DOUBLE_EQ(set.max_displacement(0.0, 0.25), 0.5);
  EXPECT_DOUBLE_EQ(set.max_displacement(1.0, 1.5), 1.0);
  const WallSet lid_only({lid, ground});
  EXPECT_DOUBLE_EQ(lid_only.max_displacement(0.5, 0.9), 0.5 * 0.4);
  EXPECT_DOUBLE_EQ(lid_only.max_displacement(1.0, 2.0), 0.0);  // removed: does not move the skin
}
