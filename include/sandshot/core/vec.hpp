#pragma once
// Vectors: SI units throughout. 2-D runs use the x-y plane with z components held at zero.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace sandshot {
using Vec3 = Eigen::Vector3d;
using Index = std::int32_t;      // local index into a rank's particle arrays (locals then ghosts)
using GlobalId = std::int64_t;   // identity of a particle for its whole life, on any rank
}  // namespace sandshot
