#pragma once
// STL reader (ASCII and binary). Errors name the file, the line (ASCII) or triangle (binary) and
// the reason, via std::runtime_error.
#include <sandshot/geometry/walls.hpp>

#include <string>
#include <vector>

namespace sandshot::geometry {

struct StlTransform {
  double scale = 1.0;                 // applied first (e.g. 1e-3 for a file in mm)
  Vec3 translate = Vec3::Zero();      // then this
};

std::vector<Primitive> read_stl(const std::string& path, const StlTransform& transform = {});
// Write an ASCII STL (used by tests and by the case tools to export reconstructed geometry).
void write_stl(const std::string& path, const std::vector<Primitive>& triangles, const std::string& solid_name);

}  // namespace sandshot::geometry
