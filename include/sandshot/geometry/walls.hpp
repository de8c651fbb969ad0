#pragma once
// Walls: infinite planes, segments (2-D polylines), triangles (3-D meshes, STL) and convex planar
// polygons (3-D), each wall a set of primitives sharing a material, a prescribed translation
// velocity and an optional removal time. The geometry answers "closest point of primitive k to a
// particle centre" and "which primitives can be within reach of a point"; it knows nothing of
// particle storage or contact laws.
#include <sandshot/core/vec.hpp>

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace sandshot::geometry {

enum class PrimitiveKind { plane, segment, triangle, polygon };

struct Primitive {
  PrimitiveKind kind = PrimitiveKind::plane;
  std::vector<Vec3> vertices;  // plane: {point}; segment: 2; triangle: 3; polygon: >= 3, convex, planar, ordered
  Vec3 normal = Vec3::Zero();  // plane: unit normal pointing to the side where particles live; polygon/triangle: face normal
};

struct ClosestPoint {
  Vec3 point = Vec3::Zero();   // closest point on the primitive (at the current wall position)
  Vec3 normal = Vec3::Zero();  // unit, from the wall point towards the particle centre
  double distance = 0;         // from the centre to the point (signed for planes: negative behind the plane)
  bool on_face = true;         // false when the closest point is on an edge or vertex (mesh de-duplication)
};

struct Wall {
  std::string name;
  int material = 0;                 // index into the case's materials
  Vec3 velocity = Vec3::Zero();     // m/s, prescribed translation
  double remove_at = std::numeric_limits<double>::infinity();  // s, wall disappears at this time
  std::vector<Primitive> primitives;

  bool active(double time) const { return time < remove_at; }
  Vec3 displacement(double time) const { return velocity * time; }
};

// Exact closest point of a primitive (translated by `shift`) to point p.
ClosestPoint closest_point(const Primitive& prim, const Vec3& shift, const Vec3& p);

// All walls of a case, with a uniform bin grid over the primitives for fast candidate queries.
class WallSet {
 public:
  WallSet() = default;
  explicit WallSet(std::vector<Wall> walls);

  const std::vector<Wall>& walls() const { return walls_; }
  std::size_t size() const { return walls_.size(); }

  // Append to `out` every (wall, primitive) whose distance to p at time t may be <= reach.
  struct Candidate {
    int wall;
    int primitive;
  };
  void candidates(const Vec3& p, double reach, double time, std::vector<Candidate>& out) const;

  // Largest distance any active wall moved between times t0 and t1 (for the neighbour skin test).
  double max_displacement(double t0, double t1) const;

  // Same answer as candidates() (same set, ascending primitive order per wall) from a linear scan over
  // every box, bypassing the bin grids: the reference the grid is tested against.
  void candidates_linear_scan(const Vec3& p, double reach, double time, std::vector<Candidate>& out) const;
  // Walls with more finite primitives than this get a bin grid; fewer are scanned linearly.
  static constexpr std::size_t grid_threshold = 64;
  // Number of bins in wall w's grid (0 when the wall is scanned linearly).
  std::size_t grid_cells(int wall) const;

 private:
  std::vector<Wall> walls_;
  // Bounding boxes of finite primitives (planes are always candidates).
  struct Box {
    Vec3 lo, hi;
  };
  std::vector<std::vector<Box>> boxes_;
  // Uniform bin grid over one wall's finite primitives, in the wall's own (undisplaced) frame.
  // Bin (i,j,k) holds items[start[b] .. start[b+1]) with b = i + n[0]*(j + n[1]*k).
  struct Grid {
    Vec3 origin = Vec3::Zero(); // low corner of the finite primitives' bounding box
    Vec3 top = Vec3::Zero();    // its high corner
    double inv_h = 0;           // 1 / bin edge length
    int n[3] = {0, 0, 0};
    std::vector<int> start;     // CSR offsets, size bins + 1
    std::vector<int> items;     // primitive indices
  };
  std::vector<Grid> grids_;     // one per wall; empty (no bins) for linearly scanned walls
  std::vector<std::vector<int>> planes_;  // per wall: indices of its plane primitives
};

// Builders used by the case reader.
Primitive make_plane(const Vec3& point, const Vec3& normal);
Primitive make_segment(const Vec3& a, const Vec3& b);
Primitive make_triangle(const Vec3& a, const Vec3& b, const Vec3& c);
Primitive make_polygon(const std::vector<Vec3>& vertices);  // throws std::invalid_argument if not planar & convex
// Axis-aligned box: inside=true gives the inward-facing planes of a container (2-D: 4, 3-D: 6);
// inside=false gives the faces of a solid block (2-D: 4 segments, 3-D: 6 rectangles).
std::vector<Primitive> make_box(const Vec3& lo, const Vec3& hi, bool inside, int dimension);

}  // namespace sandshot::geometry
