// Fixed-size linear-algebra types and small helpers shared by all firmware modules.
// Firmware rule: only fixed-size Eigen types (no Eigen::Dynamic), all double precision.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace rins {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Quat = Eigen::Quaterniond;  // Hamilton convention, see docs/conventions.md

template <int N>
using VecN = Eigen::Matrix<double, N, 1>;
template <int R, int C>
using MatRC = Eigen::Matrix<double, R, C>;

// Skew-symmetric (cross-product) matrix: skew(a) * b == a.cross(b).
inline Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

}  // namespace rins
