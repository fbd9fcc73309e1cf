// Whole-chain error budget (tests/integration): the Table 1 path (20 deg/s, 20 deg/s^2), zero
// sensor errors, zero noise, measured at each stage of the chain against the exact truth.
//   stage 1: TruthModel exact increments -> nav::Strapdown
//   stage 2: FrameGenerator (quantization, FIR FOG delay, counters) -> decode -> io::FrontEnd ->
//            nav::Strapdown (no compensation: zero errors, so compensation is the identity)
//   stage 3: io::FrontEnd aligned samples vs the exact truth increments of the same interval
// Findings and figures: docs/calibration-model.md. Host code (C++17).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "common/fpga_frame.h"
#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/scenario.h"
#include "emu/truth.h"
#include "io/front_end.h"
#include "nav/attitude.h"
#include "nav/earth.h"
#include "nav/strapdown.h"

namespace rins::itest {

constexpr int kN = io::kSamplesPerCycle;  // 20 samples per 5 ms cycle

// Default scenario (Table 1 path), zero truth errors, zero noise; optional lever arms (m).
inline emu::Scenario quiet_scenario(const Vec3& lever_outer_m = Vec3::Zero(),
                                    const Vec3& lever_inner_m = Vec3::Zero()) {
  emu::Scenario s = emu::default_scenario();
  s.noise.gyro_arw_dpsh = 0.0;
  s.noise.gyro_bias_instability_dph = 0.0;
  s.noise.accel_vrw_ugpsHz = 0.0;
  s.noise.accel_bias_instability_ug = 0.0;
  s.truth.lever_outer_m = lever_outer_m;
  s.truth.lever_inner_m = lever_inner_m;
  return s;
}

// phi (n frame, rad) of C_comp = (I - [phi x]) C_true.
inline Vec3 attitude_error(const Mat3& C_comp, const Mat3& C_true) {
  const Mat3 E = C_comp * C_true.transpose();
  const Mat3 A = E - E.transpose();  // = -2 [phi x]
  return -0.5 * Vec3(A(2, 1), A(0, 2), A(1, 0));
}

// A source of navigation cycles: fills 20 increments (sample j ends at t_end - (19 - j) Ts) and the
// cycle end time on the scenario axis; false at the end.
using CycleSource = std::function<bool(Vec3* dth, Vec3* dv, double* t_end_s)>;

struct StageRecord {   // one rotation stage of the path
  double t_start_s = 0, t_end_rot_s = 0, angle_rad = 0;
  Vec3 phi_before_rad = Vec3::Zero(), phi_after_rad = Vec3::Zero();  // attitude error around it
  Vec3 dv_before_mps = Vec3::Zero(), dv_after_mps = Vec3::Zero();    // velocity error around it
  double max_dv_during_mps = 0;  // max |velocity error change| within the rotation (horizontal)
};

struct NavBudget {
  double max_v_err_h_mps = 0;     // max horizontal velocity error over the run
  double max_v_err_u_mps = 0;     // max vertical velocity error
  double max_phi_h_rad = 0;       // max tilt error
  double max_phi_u_rad = 0;       // max heading error
  Vec3 final_v_err_mps = Vec3::Zero(), final_phi_rad = Vec3::Zero();
  double max_pos_err_h_m = 0;
  std::vector<StageRecord> stages;
  long cycles = 0;
};

// Runs Strapdown from truth at t0_s (cycle boundary) over the source; records errors against truth
// (velocity = TruthModel IMU-centre velocity, attitude = C_b_n, position = site + C l_outer).
inline NavBudget run_nav(const emu::TruthModel& truth, const CycleSource& src, double t0_s) {
  const emu::Scenario& s = truth.scenario();
  const double lat0 = s.site.lat_deg * units::kDeg_rad, lon0 = s.site.lon_deg * units::kDeg_rad;
  const double h0 = s.site.height_m;
  nav::StrapdownConfig sc;
  sc.height_mode = nav::HeightMode::kHeldHeight;
  sc.h_ref_m = h0;
  nav::Strapdown nav(sc);
  const emu::TruthState st0 = truth.state(t0_s);
  nav::NavState ns;
  ns.q_b_n = nav::quat_from_dcm(st0.C_b_n);
  ns.v_n_mps = st0.imu_velocity_n_mps;
  const double RMh = nav::meridian_radius_m(lat0) + h0, RNh = nav::prime_vertical_radius_m(lat0) + h0;
  ns.lat_rad = lat0 + st0.imu_offset_n_m.y() / RMh;
  ns.lon_rad = lon0 + st0.imu_offset_n_m.x() / (RNh * std::cos(lat0));
  ns.h_m = h0;
  nav.init(ns, t0_s);

  // Stage windows from the moves (scenario path).
  NavBudget b;
  for (const emu::Move& m : truth.moves()) {
    StageRecord r;
    r.t_start_s = m.t_start_s;
    r.t_end_rot_s = m.t_end_s;
    r.angle_rad = m.angle_rad;
    b.stages.push_back(r);
  }
  std::size_t si = 0;
  bool in_rot = false;
  Vec3 dth[kN], dv[kN];
  double t_end = 0;
  while (src(dth, dv, &t_end)) {
    if (t_end <= t0_s + 1e-9) continue;
    nav.update(dth, dv, kN, 1.0 / s.board.frame_rate_hz);
    ++b.cycles;
    const emu::TruthState st = truth.state(t_end);
    const Vec3 dvel = nav.state().v_n_mps - st.imu_velocity_n_mps;
    const Vec3 phi = attitude_error(nav::dcm_from_quat(nav.state().q_b_n), st.C_b_n);
    const double dN = (nav.state().lat_rad - lat0) * RMh - st.imu_offset_n_m.y();
    const double dE = (nav.state().lon_rad - lon0) * RNh * std::cos(lat0) - st.imu_offset_n_m.x();
    b.max_v_err_h_mps = std::max(b.max_v_err_h_mps, dvel.head<2>().norm());
    b.max_v_err_u_mps = std::max(b.max_v_err_u_mps, std::fabs(dvel.z()));
    b.max_phi_h_rad = std::max(b.max_phi_h_rad, phi.head<2>().norm());
    b.max_phi_u_rad = std::max(b.max_phi_u_rad, std::fabs(phi.z()));
    b.max_pos_err_h_m = std::max(b.max_pos_err_h_m, std::hypot(dN, dE));
    b.final_v_err_mps = dvel;
    b.final_phi_rad = phi;
    if (si < b.stages.size()) {
      StageRecord& r = b.stages[si];
      if (!in_rot && t_end > r.t_start_s - 1e-9) {
        in_rot = true;
      }
      if (!in_rot) {
        r.phi_before_rad = phi;
        r.dv_before_mps = dvel;
      } else {
        r.max_dv_during_mps = std::max(r.max_dv_during_mps, (dvel - r.dv_before_mps).head<2>().norm());
        if (t_end >= r.t_end_rot_s - 1e-9) {
          r.phi_after_rad = phi;
          r.dv_after_mps = dvel;
          in_rot = false;
          ++si;
        }
      }
    }
  }
  return b;
}

// Stage 1 source: exact truth increments, cycles ending at k * 5 ms.
inline CycleSource truth_source(const emu::TruthModel& truth, double t_stop_s) {
  const double Ts = truth.scenario().sample_period_s();
  auto k = std::make_shared<long>(0);
  return [&truth, Ts, t_stop_s, k](Vec3* dth, Vec3* dv, double* t_end) {
    const long c = ++*k;
    *t_end = static_cast<double>(c * kN) * Ts;
    if (*t_end > t_stop_s + 1e-9) return false;
    for (int j = 0; j < kN; ++j) {
      const emu::Increment inc = truth.interval_len(static_cast<double>(c * kN - kN + j) * Ts, Ts);
      dth[j] = inc.dtheta_rad;
      dv[j] = inc.dv_mps;
    }
    return true;
  };
}

// Stage 2 chain: frames -> decode -> FrontEnd (the firmware front end wiring), aligned samples.
struct FrameChain {
  std::unique_ptr<emu::FrameGenerator> gen;
  io::FrontEnd fe;
  io::FrontEndConfig fc;
  io::AlignedCycle ac;
  long cyc = 0;
  explicit FrameChain(const emu::Scenario& s, double duration_s) {
    emu::GeneratorOptions go;
    go.fill_truth_state = false;
    go.duration_s = duration_s;
    gen = std::make_unique<emu::FrameGenerator>(s, 1, go);
    fc.piga_counter_bits = s.board.piga_counter_bits;
    fc.fog_lsb_rad = s.board.fog_lsb_rad;
    for (int i = 0; i < 3; ++i) fc.piga_lsb_mps[i] = s.board.piga_lsb_mps;
    fc.fog_delay_samples = static_cast<int>(std::lround(s.board.fog_delay_s * s.board.frame_rate_hz));
    fe.configure(fc);
  }
  // Next non-priming aligned cycle; t_end = (20 cyc - delay) Ts.
  bool next(Vec3* dth, Vec3* dv, double* t_end) {
    for (;;) {
      io::Slot slots[kN];
      std::uint8_t bytes[kFrameBytes];
      for (int k = 0; k < kN; ++k) {
        if (!gen->next(bytes)) return false;
        FpgaFrame f;
        slots[k].present = decode_frame(bytes, &f) == FrameDecode::kOk;
        slots[k].seq = f.seq;
        slots[k].frame = f;
      }
      fe.process(slots, 0, &ac);
      ++cyc;
      if ((ac.flags & io::kCyclePriming) != 0u) continue;
      for (int j = 0; j < kN; ++j) io::to_increments(ac.s[j], fc, &dth[j], &dv[j]);
      *t_end = (static_cast<double>(cyc) * kN - fc.fog_delay_samples) * gen->sample_period_s();
      return true;
    }
  }
};

// Stage 3: aligned samples vs exact truth increments of the same interval.
struct AlignmentBudget {
  // Static samples (base at rest): rms residuals (quantization only).
  Vec3 fog_rms_static_rad = Vec3::Zero(), piga_rms_static_mps = Vec3::Zero();
  // Rotating samples: rms residuals, and the least-squares time offset tau (s) of the channel
  // (residual = -tau * d(increment)/dt: tau > 0 means the channel refers to an earlier time).
  Vec3 fog_rms_moving_rad = Vec3::Zero(), piga_rms_moving_mps = Vec3::Zero();
  double fog_tau_s = 0, piga_tau_s = 0;
  // Largest |running sum of FOG residuals| (= angle error of the aligned stream), and the largest
  // |sum over a whole stage| (rotation + park), as the equivalent scale error of that stage.
  double fog_max_running_angle_rad = 0, fog_max_stage_angle_rad = 0, fog_max_stage_scale = 0;
  double piga_max_running_dv_mps = 0;
  // Encoder: |angle - truth at the sample's end time| max (rad), and the implied age range (s).
  double enc_max_err_rad = 0, enc_age_min_s = 1e9, enc_age_max_s = -1e9;
  // Noise actually delivered (static part before the path, residuals summed over 1 s windows):
  // sd of the 1 s sums = ARW (rad/sqrt(s)) and VRW (m/s/sqrt(s)) when the noise is white.
  double fog_arw_rad_per_sqrt_s = 0, piga_vrw_mps_per_sqrt_s = 0;
  // The calibrate runner's per-cycle regressors from the aligned gyro data (static part, residual vs
  // truth, rms per axis): cycle-mean rate (rad/s) and the half-cycle angular acceleration (rad/s^2).
  double w_cycle_rms_radps = 0, wdot_half_rms_radps2 = 0;
  long samples = 0, moving_samples = 0;
  long time_us_mismatch = 0;  // aligned sample time_us != round(t_sample * 1e6)
};

inline AlignmentBudget run_alignment(const emu::Scenario& s, double duration_s) {
  FrameChain ch(s, duration_s);
  const emu::TruthModel& truth = ch.gen->truth();
  const double Ts = s.sample_period_s();
  AlignmentBudget a;
  Vec3 s2f_st = Vec3::Zero(), s2p_st = Vec3::Zero(), s2f_mv = Vec3::Zero(), s2p_mv = Vec3::Zero();
  long n_st = 0;
  double fog_num = 0, fog_den = 0, piga_num = 0, piga_den = 0;
  Vec3 run_fog = Vec3::Zero(), run_piga = Vec3::Zero(), stage_fog = Vec3::Zero();
  std::size_t stage = 0;
  Vec3 win_f = Vec3::Zero(), win_p = Vec3::Zero();
  double ss_f = 0, ss_p = 0;
  long n_win = 0, in_win = 0;
  const long per_win = std::lround(1.0 / Ts);
  const std::vector<emu::Move>& mv = truth.moves();
  Vec3 dth[kN], dv[kN];
  double t_end = 0;
  double ss_w = 0, ss_wd = 0;
  long n_cyc_st = 0;
  while (ch.next(dth, dv, &t_end)) {
    if (t_end < mv.front().t_start_s && t_end > 1.0) {
      Vec3 h1 = Vec3::Zero(), h2 = Vec3::Zero();
      for (int j = 0; j < kN / 2; ++j) h1 += dth[j];
      for (int j = kN / 2; j < kN; ++j) h2 += dth[j];
      const double Th = 0.5 * kN * Ts;
      const emu::Increment t1 = truth.interval_len(t_end - 2 * Th, Th), t2 = truth.interval_len(t_end - Th, Th);
      const Vec3 ew1 = (h1 - t1.dtheta_rad) / Th, ew2 = (h2 - t2.dtheta_rad) / Th;
      ss_w += (0.5 * (ew1 + ew2)).squaredNorm();
      ss_wd += ((ew2 - ew1) / Th).squaredNorm();
      ++n_cyc_st;
    }
    for (int j = 0; j < kN; ++j) {
      const double tj = t_end - static_cast<double>(kN - 1 - j) * Ts;
      const emu::Increment inc = truth.interval_len(tj - Ts, Ts);
      const Vec3 ef = dth[j] - inc.dtheta_rad, ep = dv[j] - inc.dv_mps;
      run_fog += ef;
      run_piga += ep;
      stage_fog += ef;
      a.fog_max_running_angle_rad = std::max(a.fog_max_running_angle_rad, run_fog.norm());
      a.piga_max_running_dv_mps = std::max(a.piga_max_running_dv_mps, run_piga.norm());
      ++a.samples;
      const io::AlignedSample& as = ch.ac.s[j];
      if (as.time_us != static_cast<std::uint32_t>(std::llround(tj * 1e6))) ++a.time_us_mismatch;
      // Encoders: the reading against truth, and its age.
      double o = 0, in = 0;
      truth.gimbal_angles(tj, &o, &in);
      const double eo = std::remainder(io::encoder_to_rad(as.enc_outer) - o, 2 * M_PI);
      const double ei = std::remainder(io::encoder_to_rad(as.enc_inner) - in, 2 * M_PI);
      a.enc_max_err_rad = std::max(a.enc_max_err_rad, std::max(std::fabs(eo), std::fabs(ei)));
      // Moving: local derivative of the increments (central difference of neighbouring truth samples).
      const bool moving = truth.state(tj - 0.5 * Ts).omega_tb_b_radps.norm() > 1e-9;
      if (moving) {
        const emu::Increment ip = truth.interval_len(tj - 2 * Ts, Ts);
        const emu::Increment in1 = truth.interval_len(tj, Ts);
        const Vec3 dfog = (in1.dtheta_rad - ip.dtheta_rad) / (2 * Ts);
        const Vec3 dpiga = (in1.dv_mps - ip.dv_mps) / (2 * Ts);
        fog_num += -ef.dot(dfog);
        fog_den += dfog.squaredNorm();
        piga_num += -ep.dot(dpiga);
        piga_den += dpiga.squaredNorm();
        s2f_mv += ef.cwiseAbs2();
        s2p_mv += ep.cwiseAbs2();
        ++a.moving_samples;
        // Encoder age: angle error / rate on the moving axis.
        const emu::TruthState ts = truth.state(tj);
        if (std::fabs(ts.outer.rate_radps) > 0.3)
          { const double age = -eo / ts.outer.rate_radps; a.enc_age_min_s = std::min(a.enc_age_min_s, age);
            a.enc_age_max_s = std::max(a.enc_age_max_s, age); }
      } else if (tj < mv.front().t_start_s) {
        s2f_st += ef.cwiseAbs2();
        s2p_st += ep.cwiseAbs2();
        ++n_st;
        win_f += ef;
        win_p += ep;
        if (++in_win == per_win) {
          ss_f += win_f.squaredNorm();
          ss_p += win_p.squaredNorm();
          ++n_win;
          in_win = 0;
          win_f.setZero();
          win_p.setZero();
        }
      }
      // Stage bookkeeping: a stage runs from its move start to the next move start.
      if (stage + 1 < mv.size() && tj >= mv[stage + 1].t_start_s - 1e-9) {
        const double ang = stage_fog.norm();
        a.fog_max_stage_angle_rad = std::max(a.fog_max_stage_angle_rad, ang);
        a.fog_max_stage_scale = std::max(a.fog_max_stage_scale, ang / std::fabs(mv[stage].angle_rad));
        stage_fog.setZero();
        ++stage;
      } else if (stage == 0 && tj < mv.front().t_start_s) {
        stage_fog.setZero();
      }
    }
  }
  if (n_st > 0) {
    a.fog_rms_static_rad = (s2f_st / static_cast<double>(n_st)).cwiseSqrt();
    a.piga_rms_static_mps = (s2p_st / static_cast<double>(n_st)).cwiseSqrt();
  }
  if (a.moving_samples > 0) {
    a.fog_rms_moving_rad = (s2f_mv / static_cast<double>(a.moving_samples)).cwiseSqrt();
    a.piga_rms_moving_mps = (s2p_mv / static_cast<double>(a.moving_samples)).cwiseSqrt();
  }
  if (n_win > 0) {
    a.fog_arw_rad_per_sqrt_s = std::sqrt(ss_f / (3.0 * static_cast<double>(n_win)));
    a.piga_vrw_mps_per_sqrt_s = std::sqrt(ss_p / (3.0 * static_cast<double>(n_win)));
  }
  if (n_cyc_st > 0) {
    a.w_cycle_rms_radps = std::sqrt(ss_w / (3.0 * static_cast<double>(n_cyc_st)));
    a.wdot_half_rms_radps2 = std::sqrt(ss_wd / (3.0 * static_cast<double>(n_cyc_st)));
  }
  a.fog_tau_s = fog_den > 0 ? fog_num / fog_den : 0;
  a.piga_tau_s = piga_den > 0 ? piga_num / piga_den : 0;
  return a;
}

}  // namespace rins::itest
