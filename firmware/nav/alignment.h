// Self-alignment on a static or swaying base (docs/nav.md section 4).
// Coarse (default kInertial): attitude integrated in the body-inertial frame, specific force
//   integrated twice in it, double vector against gravity's apparent rotation in the earth-fixed
//   inertial frame: insensitive to angular sway and linear vibration. kAnalytic: the double vector
//   (gravity + earth rate) on averaged increments (a still base only). Fine: a 12-state Kalman filter with zero-velocity measurements, cycle by cycle, over
//   <= 180 s; gives attitude and its 3x3 phi covariance.
// Firmware code: fixed-size Eigen only, no heap, bounded loops, C++14.
#pragma once

#include <cstdint>

#include "common/types.h"
#include "nav/earth.h"

namespace rins {
namespace nav {

// ---------------------------------------------------------------------------------------------
// Coarse alignment.
enum class CoarseStatus : uint8_t {
  kOk = 0,
  kNoData = 1,          // nothing accumulated
  kBadGravity = 2,      // |mean f_b| differs from normal gravity by more than the tolerance (motion?)
  kBadEarthRate = 3,    // mean omega_ib_b magnitude differs from the earth rate beyond tolerance
  kDegenerate = 4,      // f and omega (nearly) parallel (at a pole) or non-finite input
};

enum class CoarseMethod : uint8_t {
  kInertial = 0,   // inertial-frame method (default; docs/nav.md 4.1)
  kAnalytic = 1,   // double vector on the window means (still base only)
};

struct CoarseConfig {
  CoarseMethod method = CoarseMethod::kInertial;
  double gravity_tol_rel = 1e-3;        // |f| / g - 1 limit (kInertial: |integrated force| / model)
  double earth_rate_tol_radps = 3e-5;   // kAnalytic: | |omega| - W | limit (rad/s); bias + noise margin
};

class CoarseAlignment {
 public:
  void reset();
  // Add one navigation cycle: sums of its increments and its length T_s (>0). Non-finite or
  // bad input is ignored and counted.
  void add_cycle(const Vec3& dtheta_sum_rad, const Vec3& dv_sum_mps, double T_s);
  // Attitude at the end of the accumulated window (config().method).
  CoarseStatus solve(double lat_rad, double h_m, Quat* q_b_n) const;
  double duration_s() const { return T_acc_s_; }
  uint32_t rejected() const { return rejected_; }
  Vec3 mean_omega_ib_b_radps() const;
  Vec3 mean_f_b_mps2() const;
  void set_config(const CoarseConfig& c) { cfg_ = c; }
  const CoarseConfig& config() const { return cfg_; }

 private:
  CoarseStatus solve_analytic(double lat_rad, double h_m, Quat* q_b_n) const;
  CoarseStatus solve_inertial(double lat_rad, double h_m, Quat* q_b_n) const;

  CoarseConfig cfg_{};
  // Inertial method: body attitude in the body-inertial frame (body at the window start), the
  // specific force integrated once (velocity), twice (s) and three times (d) in that frame.
  Quat q_i_b_ = Quat::Identity();
  Vec3 v_i_mps_ = Vec3::Zero();
  Vec3 s_i_m_ = Vec3::Zero();
  Vec3 d_i_ms_ = Vec3::Zero();
  Vec3 dtheta_acc_rad_ = Vec3::Zero();
  Vec3 dv_acc_mps_ = Vec3::Zero();
  double T_acc_s_ = 0.0;
  uint32_t rejected_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Fine alignment: error-state Kalman filter, closed loop (estimates fed back every update).
// States (named indices): phi (3, n frame, phi-angle model), dv (3, n), gyro bias (3, body),
// accel bias (3, body). Continuous model on the static base (v = 0, position known):
//   phi_dot = phi x omega_ie_n - C_b_n (b_g + w_g)
//   dv_dot  = f_n x phi + C_b_n (b_a + w_a) - 2 omega_ie_n x dv
//   b_g_dot = 0, b_a_dot = 0
// Measurement: z = v_computed - C_b_n (omega_nb_b x lever) = dv + r (lever-arm velocity of sway).
struct FineIdx {
  enum : int { kPhi = 0, kDv = 3, kBg = 6, kBa = 9, kN = 12 };
};
using FineVec = Eigen::Matrix<double, FineIdx::kN, 1>;
using FineMat = Eigen::Matrix<double, FineIdx::kN, FineIdx::kN>;

struct FineConfig {
  int decimation = 20;                  // cycles per Kalman step (20 at 200 Hz -> 10 Hz), 1..200
  double gyro_arw_rad_per_sqrt_s = 2.908882086657216e-8;   // 1e-4 deg/sqrt(h)
  double accel_vrw_mps_per_sqrt_s = 9.80665e-6;             // 1 ug/sqrt(Hz)
  double zero_velocity_sigma_mps = 1e-5;  // measurement noise (base vibration, quantisation)
  // Rotation centre -> accelerometer-triad centre (body, m): on a swaying base that point moves by
  // C_b_n (omega_nb_b x lever); the zero-velocity measurement takes it out.
  Vec3 lever_b_m = Vec3::Zero();
  // Initial attitude uncertainty. With start_after_coarse (default) the initial phi is modelled
  // as the coarse alignment's error on the same static base: the bias-induced part
  // (tilt = accel bias / g, heading = -east gyro bias / (W cos L) + tan L east accel bias / g) is
  // correlated with the bias states, and these sigmas are the independent (noise) part on top.
  // Without it they are the whole, uncorrelated, initial sigma (e.g. 1 arcmin / 1 deg).
  bool start_after_coarse = true;
  double init_tilt_sigma_rad = 9.69627362e-6;          // 2 arcsec
  double init_heading_sigma_rad = 2.908882086657216e-4;  // 1 arcmin
  double init_vel_sigma_mps = 1e-3;
  double gyro_bias_sigma_radps = 4.84813681109536e-8;  // 0.01 deg/h prior (1 sigma)
  double accel_bias_sigma_mps2 = 4.903325e-4;          // 50 ug prior (1 sigma)
};

enum class FineStatus : uint8_t {
  kOk = 0,              // cycle consumed, no Kalman step this cycle
  kUpdated = 1,         // cycle consumed and a Kalman step (predict + update + feedback) done
  kRejected = 2,        // bad input (non-finite, T <= 0, not started): ignored and counted
};

class FineAlignment {
 public:
  void set_config(const FineConfig& c) { cfg_ = c; }
  const FineConfig& config() const { return cfg_; }
  // Start from a (coarse) attitude at a known position, velocity 0, bias estimates zero (or the
  // given initial estimates, already compensated in the inputs by the caller otherwise).
  void start(const Quat& q_b_n, double lat_rad, double h_m, double t_s);
  // One navigation cycle: compensated cycle rotation vector and velocity increment (body, e.g.
  // Strapdown's CycleData::dphi_rad / dv_b_mps, or the raw sums on a static base) and its length.
  FineStatus step(const Vec3& dphi_rad, const Vec3& dv_b_mps, double T_s);

  bool started() const { return started_; }
  const Quat& q_b_n() const { return q_b_n_; }
  const Vec3& v_n_mps() const { return v_n_mps_; }
  // Attitude covariance (phi, n frame, rad^2) and the full covariance.
  Mat3 attitude_covariance() const { return P_.block<3, 3>(FineIdx::kPhi, FineIdx::kPhi); }
  const FineMat& covariance() const { return P_; }
  // Accumulated bias estimates (body frame; forward sense: measured = true + bias).
  const Vec3& gyro_bias_radps() const { return bg_radps_; }
  const Vec3& accel_bias_mps2() const { return ba_mps2_; }
  double elapsed_s() const { return t_s_ - t0_s_; }
  double time_s() const { return t_s_; }
  uint32_t kalman_steps() const { return steps_; }
  uint32_t rejected() const { return rejected_; }

 private:
  void kalman_step(double T_kf_s);

  FineConfig cfg_{};
  bool started_ = false;
  Quat q_b_n_ = Quat::Identity();
  Vec3 v_n_mps_ = Vec3::Zero();
  Vec3 bg_radps_ = Vec3::Zero();
  Vec3 ba_mps2_ = Vec3::Zero();
  Vec3 w_nb_b_radps_ = Vec3::Zero();  // last cycle's body rate w.r.t. n (lever-arm velocity)
  double lat_rad_ = 0.0;
  double h_m_ = 0.0;
  EarthState earth_{};
  FineMat P_ = FineMat::Zero();
  double t_s_ = 0.0;
  double t0_s_ = 0.0;
  double T_since_kf_s_ = 0.0;
  int cycles_since_kf_ = 0;
  uint32_t steps_ = 0;
  uint32_t rejected_ = 0;
};

}  // namespace nav
}  // namespace rins
