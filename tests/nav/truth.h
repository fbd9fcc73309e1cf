// Exact truth increments for the nav tests (host code, C++17).
// The emulator has its own generator; this one exists so the nav tests do not depend on it.
// Increments are integrals of the true body rate and specific force over each sample interval,
// computed by 8-point Gauss-Legendre quadrature (exact for polynomials of degree 15; for the smooth
// motions used here and 250 us samples the quadrature error is far below double rounding), never
// rate * dt. Sample k of a cycle ending at t_end covers (t_end - (n-k) h, t_end - (n-k-1) h].
#pragma once

#include <cmath>

#include "common/types.h"
#include "nav/attitude.h"
#include "nav/earth.h"

namespace rins {
namespace navtest {

struct GaussLegendre8 {
  static constexpr int kN = 8;
  static constexpr double x[kN] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                   -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                   0.7966664774136267,  0.9602898564975363};
  static constexpr double w[kN] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                   0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                   0.2223810344533745, 0.1012285362903763};
};

// Integral of a Vec3-valued f(t) over [a, b], subdivided into `parts` GL-8 panels.
template <class F>
Vec3 integrate(const F& f, double a, double b, int parts = 1) {
  Vec3 acc = Vec3::Zero();
  const double hp = (b - a) / parts;
  for (int p = 0; p < parts; ++p) {
    const double a0 = a + p * hp;
    const double c = a0 + 0.5 * hp, r = 0.5 * hp;
    for (int i = 0; i < GaussLegendre8::kN; ++i) acc += GaussLegendre8::w[i] * r * f(c + r * GaussLegendre8::x[i]);
  }
  return acc;
}

// A motion of the IMU at a fixed point on the Earth (no linear acceleration, no lever arm):
//   attitude C_b_n(t) and angular rate of b relative to n in b, w_nb_b(t).
// Then omega_ib_b = w_nb_b + C_n_b omega_ie_n, f_b = C_n_b (-g_n).
// M must provide: void at(double t, Mat3* C_b_n, Vec3* w_nb_b) const.
template <class M>
void site_increments(const M& m, const Vec3& omega_ie_n, const Vec3& g_n, double t_end, double h,
                     int n, Vec3* dth, Vec3* dv) {
  // Sample edges from the integer sample index (t_j = j h), so consecutive samples and cycles tile
  // exactly; edges computed as t_end - (n-k) h and a + h do not (ulp(t) gaps and overlaps act as a
  // 6e-12 scale error on the increments after 100 s, seen as a drift at 20 deg/s).
  const long long j_end = std::llround(t_end / h);
  for (int k = 0; k < n; ++k) {
    const double a = static_cast<double>(j_end - n + k) * h;
    const double b = static_cast<double>(j_end - n + k + 1) * h;
    dth[k] = integrate(
        [&](double t) {
          Mat3 C;
          Vec3 w;
          m.at(t, &C, &w);
          return Vec3(w + C.transpose() * omega_ie_n);
        },
        a, b);
    dv[k] = integrate(
        [&](double t) {
          Mat3 C;
          Vec3 w;
          m.at(t, &C, &w);
          return Vec3(-(C.transpose() * g_n));
        },
        a, b);
  }
}

// Constant attitude (static IMU).
struct StaticMotion {
  Mat3 C0 = Mat3::Identity();
  void at(double, Mat3* C, Vec3* w) const {
    *C = C0;
    w->setZero();
  }
};

// Constant-rate rotation about a body axis: C_b_n(t) = C0 * R(axis, rate * (t - t0)).
struct GimbalMotion {
  Mat3 C0 = Mat3::Identity();
  Vec3 axis = Vec3::UnitZ();
  double rate_radps = 0.0;
  double t0_s = 0.0;
  void at(double t, Mat3* C, Vec3* w) const {
    *C = C0 * nav::rot_axis(axis, rate_radps * (t - t0_s));
    *w = rate_radps * axis;
  }
};

// Classic coning: C(t) = C0 * exp(alpha * u(t)), u(t) = (0, cos Wt, sin Wt); the cone axis is b-x.
// Rate: w = 2 vec(q^* q_dot) evaluated in closed form.
struct ConingMotion {
  Mat3 C0 = Mat3::Identity();
  double alpha_rad = 0.0;
  double Omega_radps = 0.0;
  Quat q(double t) const {
    const double c = std::cos(0.5 * alpha_rad), s = std::sin(0.5 * alpha_rad);
    return Quat(c, 0.0, s * std::cos(Omega_radps * t), s * std::sin(Omega_radps * t));
  }
  Vec3 w(double t) const {
    const Quat qq = q(t);
    const double s = std::sin(0.5 * alpha_rad);
    const Quat qd(0.0, 0.0, -s * Omega_radps * std::sin(Omega_radps * t),
                  s * Omega_radps * std::cos(Omega_radps * t));
    const Quat r = qq.conjugate() * qd;
    return 2.0 * r.vec();
  }
  void at(double t, Mat3* C, Vec3* ww) const {
    *C = C0 * q(t).toRotationMatrix();
    *ww = w(t);
  }
};

}  // namespace navtest
}  // namespace rins
