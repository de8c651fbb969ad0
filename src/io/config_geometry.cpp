// The `walls:` keys: the geometry module's walls (geometry/walls.hpp), built here. Part of the case
// reader (config_parser.hpp).
#include "config_parser.hpp"

#include <sandshot/geometry/stl.hpp>

#include <exception>
#include <stdexcept>

namespace sandshot::io::case_reader {

WallConfig CaseParser::wall(const Value& v, const CaseConfig& cfg) {
  const std::size_t index = wall_values_.size();
  wall_values_.push_back(v);
  const Map m = v.map();
  WallConfig w;
  const Value type = m.need("type");
  w.source = type.choice({"plane", "box", "polyline", "polygon", "stl"});
  const auto only_in = [&](int d) {
    if (dim_ != d) type.fail("a '" + w.source + "' wall is for " + std::to_string(d) + "-D cases only");
  };
  w.wall.name = w.source + std::to_string(index);
  if (auto n = m.get("name")) w.wall.name = n->string();
  w.wall.material = cfg.material_index(material_name(m.need("material"), cfg));
  if (auto vel = m.get("velocity")) w.wall.velocity = vel->vec(dim_);
  if (auto r = m.get("remove_at")) w.wall.remove_at = non_negative(*r);
  // std::invalid_argument from the geometry builders becomes a message on the wall's key.
  const auto build = [&](const Value& at, auto&& make) {
    try {
      make();
    } catch (const std::invalid_argument& e) {
      at.fail(e.what());
    }
  };
  if (w.source == "plane") {
    const Vec3 point = m.need("point").vec(dim_);
    const Value nv = m.need("normal");
    Vec3 normal = nv.vec(dim_);
    if (normal.norm() == 0.0) nv.fail("the normal must not be the zero vector");
    normal.normalize();
    build(nv, [&] { w.wall.primitives.push_back(geometry::make_plane(point, normal)); });
  } else if (w.source == "box") {
    const Vec3 lo = m.need("lo").vec(dim_);
    const Value hv = m.need("hi");
    const Vec3 hi = hv.vec(dim_);
    check_box(hv, lo, hi, dim_);
    const bool inside = m.boolean("inside", true);
    build(hv, [&] { w.wall.primitives = geometry::make_box(lo, hi, inside, dim_); });
  } else if (w.source == "polyline") {
    only_in(2);
    const Value pv = m.need("points");
    const std::vector<Vec3> points = pv.vec_list(dim_);
    if (points.size() < 2) pv.fail("a polyline needs at least 2 points, got " + std::to_string(points.size()));
    const bool closed = m.boolean("closed", false);
    const std::size_t n = closed ? points.size() : points.size() - 1;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& a = points[i];
      const Vec3& b = points[(i + 1) % points.size()];
      if ((b - a).norm() == 0.0) pv.fail("segment " + std::to_string(i) + " has zero length (repeated point)");
      build(pv, [&] { w.wall.primitives.push_back(geometry::make_segment(a, b)); });
    }
  } else if (w.source == "polygon") {
    only_in(3);
    const Value pv = m.need("vertices");
    const std::vector<Vec3> vertices = pv.vec_list(dim_);
    if (vertices.size() < 3) pv.fail("a polygon needs at least 3 vertices, got " + std::to_string(vertices.size()));
    build(pv, [&] { w.wall.primitives.push_back(geometry::make_polygon(vertices)); });
  } else {  // stl
    only_in(3);
    const Value fv = m.need("file");
    const std::string path = resolve(fv.string()).string();
    w.path = path;
    geometry::StlTransform tr;
    if (auto s = m.get("scale")) tr.scale = positive(*s);
    if (auto t = m.get("translate")) tr.translate = t->vec(dim_);
    try {
      w.wall.primitives = geometry::read_stl(path, tr);
    } catch (const std::exception& e) {
      const std::string msg = e.what();
      fv.fail(msg.find(path) == std::string::npos ? "'" + path + "': " + msg : msg);
    }
    if (w.wall.primitives.empty()) fv.fail("'" + path + "' holds no triangles");
  }
  m.done();
  return w;
}

}  // namespace sandshot::io::case_reader
