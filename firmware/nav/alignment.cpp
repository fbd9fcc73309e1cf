#include "nav/alignment.h"

#include <cmath>

#include "nav/attitude.h"

namespace rins {
namespace nav {

namespace {
inline bool finite3(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// 1 - cos x, x - sin x, x^2/2 - (1 - cos x), x^3/6 - (x - sin x) without cancellation.
inline double c1(double x) {
  const double h = std::sin(0.5 * x);
  return 2.0 * h * h;
}
inline double s3(double x) {
  if (std::fabs(x) > 0.5) return x - std::sin(x);
  const double x2 = x * x;
  return x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0))));
}
inline double c2(double x) {
  if (std::fabs(x) > 0.5) return 0.5 * x * x - c1(x);
  const double x2 = x * x;
  return x2 * x2 / 24.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0 * (1.0 - x2 / 132.0))));
}
inline double c3(double x) {
  if (std::fabs(x) > 0.5) return x * x * x / 6.0 - s3(x);
  const double x2 = x * x;
  return x * x2 * x2 / 120.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0 * (1.0 - x2 / 156.0))));
}

// Orthonormal triad of two non-parallel vectors (a, a x b, a x (a x b)); false when degenerate.
inline bool triad(const Vec3& a, const Vec3& b, double min_sin, Mat3* M) {
  const double na = a.norm(), nb = b.norm();
  const Vec3 c = a.cross(b);
  const double nc = c.norm();
  if (!(na > 0.0) || !(nb > 0.0) || !(nc > min_sin * na * nb)) return false;
  M->col(0) = a / na;
  M->col(1) = c / nc;
  M->col(2) = M->col(0).cross(M->col(1));
  return true;
}
}  // namespace

// ------------------------------------------------------------------------------------ coarse
void CoarseAlignment::reset() {
  dtheta_acc_rad_.setZero();
  dv_acc_mps_.setZero();
  T_acc_s_ = 0.0;
  rejected_ = 0;
  q_i_b_ = Quat::Identity();
  v_i_mps_.setZero();
  s_i_m_.setZero();
  d_i_ms_.setZero();
}

void CoarseAlignment::add_cycle(const Vec3& dtheta_sum_rad, const Vec3& dv_sum_mps, double T_s) {
  if (!finite3(dtheta_sum_rad) || !finite3(dv_sum_mps) || !(T_s > 0.0) || !(T_s < 10.0)) {
    ++rejected_;
    return;
  }
  dtheta_acc_rad_ += dtheta_sum_rad;
  dv_acc_mps_ += dv_sum_mps;
  T_acc_s_ += T_s;
  // Inertial frame: the cycle's velocity increment with its rotation term at the cycle-start attitude,
  // then the attitude; s and d by the trapezoid rule (about 250 flops per cycle).
  const Vec3 v0 = v_i_mps_, s0 = s_i_m_;
  v_i_mps_ += q_i_b_ * (dv_sum_mps + 0.5 * dtheta_sum_rad.cross(dv_sum_mps));
  q_i_b_ = normalized(q_i_b_ * quat_from_rotvec(dtheta_sum_rad));
  s_i_m_ += 0.5 * T_s * (v0 + v_i_mps_);
  d_i_ms_ += 0.5 * T_s * (s0 + s_i_m_);
}

Vec3 CoarseAlignment::mean_omega_ib_b_radps() const {
  return T_acc_s_ > 0.0 ? Vec3(dtheta_acc_rad_ / T_acc_s_) : Vec3(Vec3::Zero());
}

Vec3 CoarseAlignment::mean_f_b_mps2() const {
  return T_acc_s_ > 0.0 ? Vec3(dv_acc_mps_ / T_acc_s_) : Vec3(Vec3::Zero());
}

CoarseStatus CoarseAlignment::solve(double lat_rad, double h_m, Quat* q_b_n) const {
  if (!(T_acc_s_ > 0.0)) return CoarseStatus::kNoData;
  return cfg_.method == CoarseMethod::kAnalytic ? solve_analytic(lat_rad, h_m, q_b_n)
                                                : solve_inertial(lat_rad, h_m, q_b_n);
}

// The still-base specific force (0, 0, g) of n, seen in the inertial frame n0 (n at the window start)
// that the Earth turns by a = W t about u = (0, cos L, sin L): f(t) = g [e_U cos a + e_E cos L sin a +
// u sin L (1 - cos a)]. Integrated once, twice, three times in closed form, these are the models of
// v, s and d; the double vector (s primary, d) gives C_n0_i, and C_n_b(T) = R_u(-W T) C_n0_i C_i_b(T).
CoarseStatus CoarseAlignment::solve_inertial(double lat_rad, double h_m, Quat* q_b_n) const {
  const double g = normal_gravity_mps2(lat_rad, h_m);
  const double W = wgs84::kOmegaIe_radps, T = T_acc_s_, a = W * T;
  const double cL = std::cos(lat_rad), sL = std::sin(lat_rad);
  const Vec3 eU(0.0, 0.0, 1.0), eE(1.0, 0.0, 0.0), u(0.0, cL, sL);
  const double W2 = W * W, W3 = W2 * W;
  const Vec3 s_m = g * (eU * (c1(a) / W2) + eE * (cL * s3(a) / W2) + u * (sL * c2(a) / W2));
  const Vec3 d_m = g * (eU * (s3(a) / W3) + eE * (cL * c2(a) / W3) + u * (sL * c3(a) / W3));
  if (!finite3(s_i_m_) || !finite3(d_i_ms_)) return CoarseStatus::kDegenerate;
  if (std::fabs(s_i_m_.norm() / s_m.norm() - 1.0) > cfg_.gravity_tol_rel) return CoarseStatus::kBadGravity;
  // The pair's angle is about W T cos L / 12; refuse below a tenth of it at |L| = 89.4 deg.
  const double min_sin = 1e-3 * a / 12.0;
  Mat3 Mm, Mi;
  if (!triad(s_m, d_m, min_sin, &Mm) || !triad(s_i_m_, d_i_ms_, min_sin, &Mi)) return CoarseStatus::kDegenerate;
  const Mat3 C_n0_i = Mm * Mi.transpose();
  const Mat3 C_n_n0 = Eigen::AngleAxisd(-a, u).toRotationMatrix();
  const Mat3 C_b_n = C_n_n0 * C_n0_i * q_i_b_.toRotationMatrix();
  if (q_b_n != nullptr) *q_b_n = normalized(quat_from_dcm(C_b_n));
  return CoarseStatus::kOk;
}

CoarseStatus CoarseAlignment::solve_analytic(double lat_rad, double h_m, Quat* q_b_n) const {
  const Vec3 f_b = mean_f_b_mps2();
  const Vec3 w_b = mean_omega_ib_b_radps();
  const double g = normal_gravity_mps2(lat_rad, h_m);
  const double fn = f_b.norm();
  if (!std::isfinite(fn) || !std::isfinite(w_b.norm())) return CoarseStatus::kDegenerate;
  if (std::fabs(fn / g - 1.0) > cfg_.gravity_tol_rel) return CoarseStatus::kBadGravity;
  if (std::fabs(w_b.norm() - wgs84::kOmegaIe_radps) > cfg_.earth_rate_tol_radps)
    return CoarseStatus::kBadEarthRate;
  // n axes in body coordinates: Up = f/|f|, East = (omega x f)/|.|, North = Up x East.
  const Vec3 up_b = f_b / fn;
  Vec3 east_b = w_b.cross(f_b);
  const double en = east_b.norm();
  // |omega x f| = W cos L g for a perfect IMU; refuse near-parallel vectors (|L| > ~89.4 deg).
  if (!(en > 1e-2 * wgs84::kOmegaIe_radps * fn)) return CoarseStatus::kDegenerate;
  east_b /= en;
  const Vec3 north_b = up_b.cross(east_b);
  Mat3 C_n_b;
  C_n_b.col(0) = east_b;
  C_n_b.col(1) = north_b;
  C_n_b.col(2) = up_b;
  if (q_b_n != nullptr) *q_b_n = quat_from_dcm(C_n_b.transpose());
  return CoarseStatus::kOk;
}

// ------------------------------------------------------------------------------------ fine
void FineAlignment::start(const Quat& q_b_n, double lat_rad, double h_m, double t_s) {
  if (cfg_.decimation < 1) cfg_.decimation = 1;
  if (cfg_.decimation > 200) cfg_.decimation = 200;
  q_b_n_ = normalized(q_b_n);
  v_n_mps_.setZero();
  w_nb_b_radps_.setZero();
  bg_radps_.setZero();
  ba_mps2_.setZero();
  lat_rad_ = lat_rad;
  h_m_ = h_m;
  earth_ = earth_state(lat_rad, h_m, Vec3::Zero());
  P_.setZero();
  const double tilt2 = cfg_.init_tilt_sigma_rad * cfg_.init_tilt_sigma_rad;
  P_(FineIdx::kPhi + 0, FineIdx::kPhi + 0) = tilt2;
  P_(FineIdx::kPhi + 1, FineIdx::kPhi + 1) = tilt2;
  P_(FineIdx::kPhi + 2, FineIdx::kPhi + 2) = cfg_.init_heading_sigma_rad * cfg_.init_heading_sigma_rad;
  for (int i = 0; i < 3; ++i) {
    P_(FineIdx::kDv + i, FineIdx::kDv + i) = cfg_.init_vel_sigma_mps * cfg_.init_vel_sigma_mps;
    P_(FineIdx::kBg + i, FineIdx::kBg + i) = cfg_.gyro_bias_sigma_radps * cfg_.gyro_bias_sigma_radps;
    P_(FineIdx::kBa + i, FineIdx::kBa + i) = cfg_.accel_bias_sigma_mps2 * cfg_.accel_bias_sigma_mps2;
  }
  if (cfg_.start_after_coarse) {
    // phi0 = J b + independent part, b = [b_g; b_a] (body), see FineConfig.
    const Mat3 C = q_b_n_.toRotationMatrix();
    const double g = earth_.g_mps2;
    const double Wc = wgs84::kOmegaIe_radps * std::cos(lat_rad);
    const double tl = std::tan(lat_rad);
    Mat3 Ja_n = Mat3::Zero();  // phi from the accel bias in n
    Ja_n(0, 1) = -1.0 / g;
    Ja_n(1, 0) = 1.0 / g;
    Ja_n(2, 0) = tl / g;
    Mat3 Jg_n = Mat3::Zero();  // phi from the gyro bias in n
    Jg_n(2, 0) = -1.0 / Wc;
    MatRC<3, 6> J;
    J.block<3, 3>(0, 0) = Jg_n * C;
    J.block<3, 3>(0, 3) = Ja_n * C;
    const MatRC<6, 6> Pb = P_.block<6, 6>(FineIdx::kBg, FineIdx::kBg);
    const MatRC<3, 6> JPb = J * Pb;
    P_.block<3, 3>(FineIdx::kPhi, FineIdx::kPhi) += JPb * J.transpose();
    P_.block<3, 6>(FineIdx::kPhi, FineIdx::kBg) = JPb;
    P_.block<6, 3>(FineIdx::kBg, FineIdx::kPhi) = JPb.transpose();
  }
  t_s_ = t_s;
  t0_s_ = t_s;
  T_since_kf_s_ = 0.0;
  cycles_since_kf_ = 0;
  steps_ = 0;
  rejected_ = 0;
  started_ = true;
}

FineStatus FineAlignment::step(const Vec3& dphi_rad, const Vec3& dv_b_mps, double T_s) {
  if (!started_ || !finite3(dphi_rad) || !finite3(dv_b_mps) || !(T_s > 0.0) || !(T_s < 1.0)) {
    ++rejected_;
    return FineStatus::kRejected;
  }
  // Mechanization on the static base with the current bias estimates compensated.
  const Vec3 dphi = dphi_rad - bg_radps_ * T_s;
  const Vec3 dv_b = dv_b_mps - ba_mps2_ * T_s;
  const Vec3 zeta = earth_.omega_ie_n_radps * T_s;
  const Vec3 dv_b_n = q_b_n_ * dv_b;
  const Vec3 dv_sf_n = dv_b_n - 0.5 * zeta.cross(dv_b_n);
  v_n_mps_ += dv_sf_n + (earth_.g_n_mps2 - 2.0 * earth_.omega_ie_n_radps.cross(v_n_mps_)) * T_s;
  w_nb_b_radps_ = dphi / T_s - q_b_n_.conjugate() * earth_.omega_ie_n_radps;
  q_b_n_ = normalized(quat_from_rotvec(-zeta) * q_b_n_ * quat_from_rotvec(dphi));
  t_s_ += T_s;
  T_since_kf_s_ += T_s;
  ++cycles_since_kf_;
  if (cycles_since_kf_ >= cfg_.decimation) {
    kalman_step(T_since_kf_s_);
    T_since_kf_s_ = 0.0;
    cycles_since_kf_ = 0;
    return FineStatus::kUpdated;
  }
  return FineStatus::kOk;
}

void FineAlignment::kalman_step(double T) {
  using I = FineIdx;
  const Mat3 C = q_b_n_.toRotationMatrix();
  const Vec3 f_n(0.0, 0.0, earth_.g_mps2);  // static base: f_n = -g_n
  FineMat F = FineMat::Zero();
  F.block<3, 3>(I::kPhi, I::kPhi) = -skew(earth_.omega_ie_n_radps);
  F.block<3, 3>(I::kPhi, I::kBg) = -C;
  F.block<3, 3>(I::kDv, I::kPhi) = skew(f_n);
  F.block<3, 3>(I::kDv, I::kDv) = -2.0 * skew(earth_.omega_ie_n_radps);
  F.block<3, 3>(I::kDv, I::kBa) = C;
  const FineMat FT = F * T;
  const FineMat Phi = FineMat::Identity() + FT + 0.5 * FT * FT;
  FineMat Qc = FineMat::Zero();  // white noise, isotropic so C w C^T = sigma^2 I in n
  const double qg = cfg_.gyro_arw_rad_per_sqrt_s * cfg_.gyro_arw_rad_per_sqrt_s;
  const double qa = cfg_.accel_vrw_mps_per_sqrt_s * cfg_.accel_vrw_mps_per_sqrt_s;
  for (int i = 0; i < 3; ++i) {
    Qc(I::kPhi + i, I::kPhi + i) = qg;
    Qc(I::kDv + i, I::kDv + i) = qa;
  }
  const FineMat Qd = 0.5 * T * (Phi * Qc * Phi.transpose() + Qc);
  FineMat P = Phi * P_ * Phi.transpose() + Qd;

  // Zero-velocity measurement, three sequential scalar updates (Joseph form).
  FineVec x = FineVec::Zero();
  const double r = cfg_.zero_velocity_sigma_mps * cfg_.zero_velocity_sigma_mps;
  const Vec3 v_lever_n = q_b_n_ * w_nb_b_radps_.cross(cfg_.lever_b_m);
  for (int j = 0; j < 3; ++j) {
    const int m = I::kDv + j;
    const FineVec Ph = P.col(m);
    const double s = Ph(m) + r;
    if (!(s > 0.0)) continue;
    const FineVec K = Ph / s;
    const double innov = v_n_mps_(j) - v_lever_n(j) - x(m);
    x += K * innov;
    P = P - K * Ph.transpose() - Ph * K.transpose() + (K * s) * K.transpose();
  }
  P_ = 0.5 * (P + P.transpose());

  // Closed-loop feedback; the error state is zero afterwards.
  q_b_n_ = correct_attitude(q_b_n_, x.segment<3>(I::kPhi));
  v_n_mps_ -= x.segment<3>(I::kDv);
  bg_radps_ += x.segment<3>(I::kBg);
  ba_mps2_ += x.segment<3>(I::kBa);
  ++steps_;
}

}  // namespace nav
}  // namespace rins
