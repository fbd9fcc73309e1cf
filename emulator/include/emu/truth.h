// Truth model: a stationary turntable base at the site on the rotating Earth (orientation C_t_n from
// [board] base_*_deg, default level with x East) carrying a dual-axis gimbal (outer axis fixed to the base, inner axis = IMU z)
// and, for multi-position calibrations, an ideal three-axis turntable (rotations about the body axes). Everything is analytic: each gimbal
// angle is a piecewise quadratic of time (trapezoidal rate profiles with finite angular
// acceleration), so attitude, rates and specific force are known in closed form at any instant.
//
// Increments over any interval (a, b] are the exact integrals of omega_ib_b and f_b:
//  - static pieces: closed form (constant integrand),
//  - moving pieces: 3-point Gauss-Legendre on each smooth sub-interval (the interval is split at every
//    piece boundary, where the angular acceleration jumps). The integrand is an entire function of
//    time with |d^6/dt^6| tiny over 250 us, so the quadrature error is < 1e-20 rad / m/s per interval;
//    what remains is double rounding (~1e-17). tests/emulator/truth_test.cpp checks < 1e-12.
// Specific force is that of the accelerometer-triad centre, r_b = lever_outer + lever_inner (both fixed
// in the body) from the rotation centre:
//     f_b = C_n_b * (0, 0, g) + wdot x r + w x (w x r) + 2 (C_n_b omega_ie_n) x (w x r),   w = omega_tb_b
// (gravity gradient and centrifugal change over r, < 1e-9 m/s^2, are neglected; documented).
// With [imu] accel_offsets_m, accelerometer i senses component i of the same force at its own point
// r + d_i (d_i its offset from the triad centre): Increment::dv_mps and f2_m2ps3 carry that per-axis
// force; TruthState::f_b_mps2 stays the triad-centre force.
//
// Base motion ([base_motion], off by default): the base frame sways, C_b_n = C_t_n S(t) C_b_t, with
// the sway rate and acceleration in closed form, and the rotation centre moves by p_n(t) (ENU); then
//     f_b = C_n_b ((0, 0, g) + a_n + 2 omega_ie_n x v_n) + wdot x r + w x (w x r) + 2 (C_n_b omega_ie_n) x (w x r)
// with w = omega_nb_b (sway + gimbal). Every piece is then integrated by Gauss-Legendre.
//
// Motion sources: by default the scenario path (Table 1) drives the gimbal. With
// MotionSource::kCommands the gimbal is static at zero until command_move() schedules rotations
// (hardware-in-the-loop: the firmware's emulated motion controller calls it).
#pragma once

#include <cstdint>
#include <vector>

#include "common/types.h"
#include "emu/scenario.h"

namespace rins::emu {

enum class MotionSource : std::uint8_t { kScenarioPath, kCommands };

// Integrals over an interval (a, b].
struct Increment {
  Vec3 dtheta_rad = Vec3::Zero();  // integral of omega_ib_b dt
  Vec3 dv_mps = Vec3::Zero();      // integral of f_b dt (component i: at accelerometer i's point)
  Vec3 f2_m2ps3 = Vec3::Zero();    // integral of f_b.^2 dt (for the PIGA quadratic term)
};

// Gimbal state of one axis at an instant.
struct AxisState {
  double angle_rad = 0.0;    // unwrapped
  double rate_radps = 0.0;
  double accel_radps2 = 0.0;
};

struct TruthState {
  double t_s = 0.0;
  AxisState outer, inner;
  Mat3 C_b_n = Mat3::Identity();
  Vec3 omega_ib_b_radps = Vec3::Zero();
  Vec3 omega_tb_b_radps = Vec3::Zero();      // gimbal rate (body w.r.t. base), body frame
  Vec3 f_b_mps2 = Vec3::Zero();              // specific force at the accelerometer-triad centre
  Vec3 imu_offset_n_m = Vec3::Zero();        // IMU centre minus rotation centre, ENU
  Vec3 imu_velocity_n_mps = Vec3::Zero();    // IMU centre velocity w.r.t. the Earth, ENU
};

// One scheduled rotation of one axis (trapezoidal rate profile).
struct Move {
  GimbalAxis axis = GimbalAxis::kOuter;
  double t_start_s = 0.0;
  double angle_rad = 0.0;   // signed increment
  double rate_radps = 0.0;  // cruise rate magnitude (> 0)
  double accel_radps2 = 0.0;
  double t_end_s = 0.0;     // computed
};

// One component of the base motion: amp sin(w t + ph).
struct MotionSine {
  double amp, w, ph;
};

class TruthModel {
 public:
  explicit TruthModel(const Scenario& s, MotionSource source = MotionSource::kScenarioPath);

  // Exact integrals over (a_s, b_s], a_s < b_s (any times, also negative: static before the path).
  Increment interval(double a_s, double b_s) const;
  // The same with the interval length given exactly (b = a + len_s; avoids rounding of b - a).
  Increment interval_len(double a_s, double len_s) const;
  TruthState state(double t_s) const;
  Mat3 C_b_n(double t_s) const;
  void gimbal_angles(double t_s, double* outer_rad, double* inner_rad) const;
  Vec3 omega_ib_b(double t_s) const;

  // Online command (hardware-in-the-loop): rotate `axis` by angle_rad (signed, relative) with cruise
  // rate |rate_radps| and the scenario's angular acceleration, starting at t_start_s or, if that axis
  // is still moving then, right after its current move ends. Returns the end time of the rotation.
  // Throws std::invalid_argument for non-finite or non-positive rate, and std::logic_error when
  // t_start_s lies before commit_time_s() (the past cannot change).
  double command_move(GimbalAxis axis, double angle_rad, double rate_radps, double t_start_s);
  // The generator marks the latest time it has evaluated; commands must start at or after it.
  void commit_until(double t_s) { if (t_s > commit_s_) commit_s_ = t_s; }
  double commit_time_s() const { return commit_s_; }
  // A generator going back to a saved state (FrameGenerator::restore_state) sets the commit time back
  // to that state's; the moves stay (commands are applied after the restore).
  void rewind_commit(double t_s) { commit_s_ = t_s; }
  // True while `axis` has a rotation in progress or scheduled after t_s.
  bool axis_busy(GimbalAxis axis, double t_s) const;
  const std::vector<Move>& moves() const { return moves_; }
  MotionSource motion_source() const { return source_; }

  double gravity_mps2() const { return g_mps2_; }
  const Vec3& omega_ie_n() const { return omega_ie_n_; }
  const Vec3& lever_total_b_m() const { return r_b_; }
  // Offset of accelerometer i (0..2 = x, y, z) from the triad centre, body frame (m).
  const Vec3& accel_offset_b_m(int i) const { return d_b_[i]; }
  const Mat3& C_t_n() const { return C_t_n_; }  // base (turntable) frame to ENU
  const Scenario& scenario() const { return scn_; }

  // Somigliana normal gravity with the WGS-84 height correction (m/s^2).
  static double normal_gravity(double lat_rad, double height_m);
  static constexpr double kEarthRate_radps = 7.292115e-5;

 private:
  struct Piece {  // [t0, t1): both axes follow quadratics in (t - t0)
    double t0, t1;
    double o0, ro, ao;  // outer angle, rate, accel at t0
    double i0, ri, ai;  // inner
    // Three-axis turntable: C_b_m = C_pre * R_e(theta_b), m = the frame the gimbal turns (body
    // without turntable stages), e = body axis bax of the current turntable move.
    double b0, rb, ab;
    int bax;
    bool body;          // C_b_m != I or a turntable move in progress
    Mat3 C_pre;
    bool moving;
    Vec3 w_static, f_static, f2_static;  // integrands when not moving
  };
  Mat3 body_C(const Piece& p, double t, double* rb, double* ab) const;  // C_b_m at t
  void rebuild_pieces();
  const Piece& find_piece(double t) const;
  // f: triad-centre force; f_acc (optional): component i at accelerometer i's point.
  void eval(const Piece& p, double t, Vec3* w, Vec3* f, Vec3* f_acc = nullptr) const;
  void eval_state(const Piece& p, double t, TruthState* st) const;
  void add_gl(const Piece& p, double a, double len, Increment* inc) const;
  // Base motion at t: sway S (swaying base -> nominal base), its rate and acceleration (swaying base
  // frame, rad/s, rad/s^2), rotation-centre displacement, velocity and acceleration (ENU).
  struct BaseState {
    Mat3 S = Mat3::Identity();
    Vec3 w_t = Vec3::Zero(), wdot_t = Vec3::Zero();
    Vec3 p_n = Vec3::Zero(), v_n = Vec3::Zero(), a_n = Vec3::Zero();
  };
  void base_state(double t, BaseState* b) const;
  // f_acc (optional): component i at accelerometer i's point (the [imu] offsets), as eval().
  void eval_moving_base(double t, const Mat3& Cbt, const Vec3& wtb, const Vec3& wdot, Vec3* w, Vec3* f,
                        Vec3* f_acc = nullptr) const;
  void accel_point_forces(const Vec3& w_rel, const Vec3& wdot_rel, const Vec3& wie_b, const Vec3& f, Vec3* f_acc) const;

  Scenario scn_;
  MotionSource source_;
  Vec3 omega_ie_n_;
  Mat3 C_t_n_ = Mat3::Identity();
  bool base_level_ = true;  // C_t_n = I
  double g_mps2_;
  Vec3 r_b_;      // lever_outer + lever_inner
  Vec3 l_outer_b_;
  Vec3 d_b_[3];              // accelerometer offsets from the triad centre
  bool have_offsets_ = false;
  int outer_axis_;
  double accel_radps2_;
  std::vector<Move> moves_;
  std::vector<Piece> pieces_;
  mutable std::size_t hint_ = 0;
  bool moving_base_ = false;
  std::vector<MotionSine> ang_[3], lin_[3];  // sway angles (rad) about base x, y, z; displacement E, N, U (m)
  double commit_s_ = -1e300;
};

}  // namespace rins::emu
