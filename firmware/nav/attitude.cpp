#include "nav/attitude.h"

#include <cmath>

#include "common/units.h"

namespace rins {
namespace nav {

namespace {
constexpr double kTwoPi = 2.0 * units::kPi;
}  // namespace

Mat3 rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  return R;
}

Mat3 rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c;
  return R;
}

Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return R;
}

Mat3 rot_axis(const Vec3& u, double a) {
  const Mat3 K = skew(u);
  return Mat3::Identity() + std::sin(a) * K + (1.0 - std::cos(a)) * K * K;
}

Mat3 dcm_from_euler(const Euler& e) {
  return rot_z(-e.heading_rad) * rot_x(e.pitch_rad) * rot_y(e.roll_rad);
}

Euler euler_from_dcm(const Mat3& C) {
  Euler e;
  double s = C(2, 1);
  if (s > 1.0) s = 1.0;
  if (s < -1.0) s = -1.0;
  e.pitch_rad = std::asin(s);
  if (std::fabs(s) < 1.0 - 1e-12) {
    e.roll_rad = std::atan2(-C(2, 0), C(2, 2));
    e.heading_rad = wrap_2pi(std::atan2(C(0, 1), C(1, 1)));
  } else {
    // Gimbal lock: heading and roll are not separable; put everything into heading.
    e.roll_rad = 0.0;
    e.heading_rad = wrap_2pi(std::atan2(-C(1, 0), C(0, 0)));
  }
  return e;
}

Quat quat_from_euler(const Euler& e) {
  const Quat qz(Eigen::AngleAxisd(-e.heading_rad, Vec3::UnitZ()));
  const Quat qx(Eigen::AngleAxisd(e.pitch_rad, Vec3::UnitX()));
  const Quat qy(Eigen::AngleAxisd(e.roll_rad, Vec3::UnitY()));
  return normalized(qz * qx * qy);
}

Euler euler_from_quat(const Quat& q) { return euler_from_dcm(dcm_from_quat(q)); }

Quat quat_from_rotvec(const Vec3& phi) {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  double c, k;  // cos(a/2), sin(a/2)/a
  if (a < 1e-4) {
    c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
    k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
  } else {
    c = std::cos(0.5 * a);
    k = std::sin(0.5 * a) / a;
  }
  return Quat(c, k * phi.x(), k * phi.y(), k * phi.z());
}

Vec3 rotvec_from_quat(const Quat& q_in) {
  Quat q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const double n = v.norm();
  const double w = q.w();
  double k;  // phi = k * v
  if (n < 1e-6 * std::fabs(w) && w > 0.0) {
    const double r2 = n * n / (w * w);
    k = 2.0 / w * (1.0 - r2 / 3.0 + r2 * r2 / 5.0);
  } else {
    k = 2.0 * std::atan2(n, w) / n;
  }
  return k * v;
}

Mat3 dcm_from_rotvec(const Vec3& phi) {
  const double a2 = phi.squaredNorm();
  const double a = std::sqrt(a2);
  double s, c;  // sin(a)/a, (1-cos a)/a^2
  if (a < 1e-4) {
    s = 1.0 - a2 / 6.0 + a2 * a2 / 120.0;
    c = 0.5 - a2 / 24.0 + a2 * a2 / 720.0;
  } else {
    s = std::sin(a) / a;
    c = (1.0 - std::cos(a)) / a2;
  }
  const Mat3 K = skew(phi);
  return Mat3::Identity() + s * K + c * K * K;
}

Vec3 rotvec_from_dcm(const Mat3& C) { return rotvec_from_quat(quat_from_dcm(C)); }

Mat3 dcm_from_quat(const Quat& q) { return normalized(q).toRotationMatrix(); }

Quat quat_from_dcm(const Mat3& C) { return normalized(Quat(orthonormalized(C))); }

Quat normalized(const Quat& q, bool* ok) {
  const double n2 = q.squaredNorm();
  if (!(n2 > 1e-300) || !std::isfinite(n2)) {
    if (ok) *ok = false;
    return Quat::Identity();
  }
  if (ok) *ok = true;
  const double k = (q.w() < 0.0 ? -1.0 : 1.0) / std::sqrt(n2);
  return Quat(k * q.w(), k * q.x(), k * q.y(), k * q.z());
}

Mat3 orthonormalized(const Mat3& C_in) {
  // Newton iteration for the polar factor: C <- (C + C^-T) / 2 converges quadratically from any
  // non-singular start; 8 fixed iterations reach machine precision for any reasonable DCM.
  Mat3 C = C_in;
  for (int i = 0; i < 8; ++i) {
    const double d = C.determinant();
    if (!(std::fabs(d) > 1e-12)) break;
    C = 0.5 * (C + C.inverse().transpose());
  }
  return C;
}

Mat3 small_angle_dcm(const Vec3& phi) { return Mat3::Identity() + skew(phi); }

Vec3 attitude_error_phi(const Quat& q_computed, const Quat& q_true) {
  return rotvec_from_quat(q_true * q_computed.conjugate());
}

Quat correct_attitude(const Quat& q_computed, const Vec3& phi) {
  return normalized(quat_from_rotvec(phi) * q_computed);
}

double wrap_pi(double a) {
  if (!std::isfinite(a)) return a;
  double r = std::fmod(a, kTwoPi);
  if (r > units::kPi) r -= kTwoPi;
  if (r <= -units::kPi) r += kTwoPi;
  return r;
}

double wrap_2pi(double a) {
  if (!std::isfinite(a)) return a;
  double r = std::fmod(a, kTwoPi);
  if (r < 0.0) r += kTwoPi;
  if (r >= kTwoPi) r -= kTwoPi;
  return r;
}

}  // namespace nav
}  // namespace rins
