// A triangulated (STL) box and the analytic box of planes give the same rebounds: a sphere thrown
// into a corner region bounces off three faces (the STL faces are split along their diagonals, so
// some contacts sit on shared edges and must count once).
#include "sim_helpers.hpp"

#include <sandshot/geometry/stl.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

using sandshot::Vec3;
using sandshot::testing::make_sim;
using sandshot::testing::state_of;

namespace {

std::string box_case(const std::string& wall) {
  return R"(
dimension: 3
domain: {lo: [-0.06, -0.06, -0.06], hi: [0.06, 0.06, 0.06]}
time: {steps: 40000, dt: 2.0e-6, max_impact_speed: 2.0}
gravity: [0, -9.81, 0]
materials:
  glass: {youngs_modulus: 1.0e8, poisson_ratio: 0.25, density: 2500}
  steel: {youngs_modulus: 2.0e11, poisson_ratio: 0.3, density: 7800}
interactions:
  - {materials: [glass, glass], restitution: 0.8, friction: 0.3}
  - {materials: [glass, steel], restitution: 0.7, friction: 0.3, rolling_friction: 0.05}
walls:
  - )" + wall + R"(
particles:
  - {type: list, material: glass, radius: 0.005, positions: [[0.0, 0.01, 0.0]], velocities: [[1.3, -0.9, 1.1]]}
)";
}

}  // namespace

TEST(Walls, MeshBoxAndAnalyticBoxGiveTheSameRebounds) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("sandshot_walls_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string stl = (dir / "box.stl").string();
  // The 12 triangles of the box's faces, normals pointing inwards does not matter (two-sided).
  const auto faces = sandshot::geometry::make_box(Vec3(-0.05, -0.05, -0.05), Vec3(0.05, 0.05, 0.05), false, 3);
  std::vector<sandshot::geometry::Primitive> tris;
  for (const auto& f : faces) {
    const auto& v = f.vertices;
    tris.push_back(sandshot::geometry::make_triangle(v[0], v[1], v[2]));
    tris.push_back(sandshot::geometry::make_triangle(v[0], v[2], v[3]));
  }
  sandshot::geometry::write_stl(stl, tris, "box");
  auto analytic = make_sim(box_case("{type: box, lo: [-0.05, -0.05, -0.05], hi: [0.05, 0.05, 0.05], inside: true, material: steel}"));
  auto mesh = make_sim(box_case("{type: stl, file: " + stl + ", material: steel}"));
  double worst = 0;
  int bounces = 0;
  Vec3 v_prev(1.3, -0.9, 1.1);
  for (int k = 0; k < 40; ++k) {
    analytic.run_steps(1000);
    mesh.run_steps(1000);
    const auto a = state_of(analytic, 0), m = state_of(mesh, 0);
    worst = std::max({worst, (a.x - m.x).norm(), (a.v - m.v).norm() * 1e-3, (a.omega - m.omega).norm() * 1e-5});
    for (int d = 0; d < 3; ++d)
      if (v_prev[d] * a.v[d] < 0) ++bounces;  // a velocity component reversed: a face was hit
    v_prev = a.v;
  }
  // Several faces were hit, and both walls agree to round-off.
  EXPECT_GE(bounces, 3);
  EXPECT_LT(worst, 1e-10) << "largest difference between the analytic and the mesh box";
  fs::remove_all(dir);
}
