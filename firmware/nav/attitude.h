// Attitude algebra (docs/conventions.md "Rotations", docs/nav.md section 2).
// - Quaternions are Hamilton, q_b_n is the same rotation as C_b_n: v_n = q_b_n * v_b.
// - Rotation vector phi (rad): rotation by |phi| about phi/|phi|, right-hand rule.
// - Euler: heading psi (North -> body y, clockwise positive, [0, 2 pi)), pitch theta (body y above
//   the horizontal), roll gamma (body x down about y): C_b_n = Rz(-psi) * Rx(theta) * Ry(gamma).
// - Attitude error (phi-angle model): C_b_n_computed = (I - [phi x]) C_b_n_true, phi in n.
// Firmware code: no heap, no exceptions, C++14. All angles in rad.
#pragma once

#include "common/types.h"

namespace rins {
namespace nav {

struct Euler {
  double heading_rad = 0.0;  // psi in [0, 2 pi)
  double pitch_rad = 0.0;    // theta in [-pi/2, pi/2]
  double roll_rad = 0.0;     // gamma in (-pi, pi]
};

// Active rotation matrices about the coordinate axes (rotate a vector by `a` rad, right hand).
Mat3 rot_x(double a_rad);
Mat3 rot_y(double a_rad);
Mat3 rot_z(double a_rad);
// Active rotation about a unit axis (Rodrigues).
Mat3 rot_axis(const Vec3& unit_axis, double a_rad);

// Euler <-> DCM / quaternion.
Mat3 dcm_from_euler(const Euler& e);
Euler euler_from_dcm(const Mat3& C_b_n);  // pitch at +-90 deg: heading + roll split, roll = 0
Quat quat_from_euler(const Euler& e);
Euler euler_from_quat(const Quat& q_b_n);

// Rotation vector <-> quaternion / DCM (exact, series near 0, stable near pi).
Quat quat_from_rotvec(const Vec3& phi_rad);
Vec3 rotvec_from_quat(const Quat& q);  // |result| <= pi (uses the w >= 0 hemisphere)
Mat3 dcm_from_rotvec(const Vec3& phi_rad);
Vec3 rotvec_from_dcm(const Mat3& C);

// Quaternion <-> DCM (the DCM is re-orthonormalised before conversion).
Mat3 dcm_from_quat(const Quat& q);
Quat quat_from_dcm(const Mat3& C);

// Normalisation: unit norm with w >= 0 (same rotation). A zero or non-finite quaternion returns
// identity and sets *ok = false when ok is given.
Quat normalized(const Quat& q, bool* ok = nullptr);
// Nearest orthonormal matrix (symmetric orthonormalisation, a few fixed iterations).
Mat3 orthonormalized(const Mat3& C);

// Small-angle helpers.
// I + [phi x] (first-order DCM of a small rotation vector).
Mat3 small_angle_dcm(const Vec3& phi_rad);
// phi-angle attitude error of a computed attitude against the true one (phi model above, exact:
// C_true * C_computed^T = exp([phi x])).
Vec3 attitude_error_phi(const Quat& q_b_n_computed, const Quat& q_b_n_true);
// Apply a phi-angle estimate to a computed attitude (feedback correction): returns
// exp(phi) * q_b_n_computed, the attitude with the estimated error removed.
Quat correct_attitude(const Quat& q_b_n_computed, const Vec3& phi_rad);
// Wrap an angle to (-pi, pi].
double wrap_pi(double a_rad);
// Wrap an angle to [0, 2 pi).
double wrap_2pi(double a_rad);

}  // namespace nav
}  // namespace rins
