// Linear static error model of the ENU strapdown mechanization (phi-angle model, held height),
// used as the closed-form reference x(t) = expm(A t) x(0) of the long strapdown tests.
// States: phi(0..2), dv(3..5), dL(6), dlambda(7), gyro bias eps_n(8..10), accel bias nabla_n(11..13).
//   phi_dot = -w_ie x phi + d(w_in)(dv, dL) - eps
//   dv_dot  = f_n x phi - 2 w_ie x dv + nabla + dg(dL)
//   dL_dot = dvN / (RM+h),  dlambda_dot = dvE / ((RN+h) cos L)
#pragma once

#include <unsupported/Eigen/MatrixFunctions>

#include "nav/earth.h"

namespace rins {
namespace navtest {

using Mat14 = Eigen::Matrix<double, 14, 14>;
using Vec14 = Eigen::Matrix<double, 14, 1>;

inline Mat14 static_error_model(double lat, double h) {
  const nav::EarthState e = nav::earth_state(lat, h, Vec3::Zero());
  const double W = nav::wgs84::kOmegaIe_radps, sL = std::sin(lat), cL = std::cos(lat);
  const double rm = e.RM_m + h, rn = e.RN_m + h;
  Mat14 A = Mat14::Zero();
  A.block<3, 3>(0, 0) = -skew(e.omega_ie_n_radps);
  A(0, 4) = -1.0 / rm;
  A(1, 3) = 1.0 / rn;
  A(2, 3) = sL / cL / rn;
  A(1, 6) = -W * sL;
  A(2, 6) = W * cL;
  A.block<3, 3>(0, 8) = -Mat3::Identity();
  A.block<3, 3>(3, 0) = skew(Vec3(0.0, 0.0, e.g_mps2));
  A.block<3, 3>(3, 3) = -2.0 * skew(e.omega_ie_n_radps);
  A.block<3, 3>(3, 11) = Mat3::Identity();
  const double dL = 1e-6;
  A(5, 6) = -(nav::normal_gravity_mps2(lat + dL, h) - nav::normal_gravity_mps2(lat - dL, h)) / (2 * dL);
  A(6, 4) = 1.0 / rm;
  A(7, 3) = 1.0 / (rn * cL);
  return A;
}

inline Vec14 static_error_solution(const Mat14& A, const Vec14& x0, double t) {
  const Mat14 At = A * t;
  return At.exp() * x0;
}

}  // namespace navtest
}  // namespace rins
