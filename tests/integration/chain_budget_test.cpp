// Whole-chain error budget on the Table 1 path with zero sensor errors and zero noise
// (chain_budget.h; findings in docs/calibration-model.md).
#include <gtest/gtest.h>

#include <cstdio>

#include "chain_budget.h"

namespace rins::itest {
namespace {

constexpr double kArcsec = units::kArcsec_rad;

void print_nav(const char* what, const NavBudget& b) {
  std::printf("[%s] cycles %ld  max |v_h| %.3e m/s  max |v_u| %.3e m/s  max tilt %.4f arcsec  "
              "max heading %.4f arcsec  max pos %.3e m\n", what, b.cycles, b.max_v_err_h_mps,
              b.max_v_err_u_mps, b.max_phi_h_rad / kArcsec, b.max_phi_u_rad / kArcsec, b.max_pos_err_h_m);
  for (std::size_t i = 0; i < b.stages.size(); ++i) {
    const StageRecord& r = b.stages[i];
    const Vec3 dphi = (r.phi_after_rad - r.phi_before_rad) / kArcsec;
    const Vec3 ddv = (r.dv_after_mps - r.dv_before_mps) * 1e3;
    std::printf("  stage %2zu t=%.1f ang=%+.0f deg  dphi=(%+.4f %+.4f %+.4f) arcsec = %.4f ppm of angle"
                "  dv=(%+.4f %+.4f %+.4f) mm/s  max during %.4f mm/s\n", i, r.t_start_s,
                r.angle_rad / units::kDeg_rad, dphi.x(), dphi.y(), dphi.z(),
                dphi.norm() * kArcsec / std::fabs(r.angle_rad) * 1e6, ddv.x(), ddv.y(), ddv.z(),
                r.max_dv_during_mps * 1e3);
  }
}

TEST(ChainBudget, Stage1ExactIncrementsNav) {
  const emu::Scenario s = quiet_scenario();
  emu::TruthModel truth(s);
  const NavBudget b = run_nav(truth, truth_source(truth, s.total_duration_s()), 0.0);
  print_nav("stage1 exact", b);
  // Measured 2.1e-7 m/s, 2.2e-8 m/s, < 5e-5 arcsec (docs: docs/calibration-model.md).
  EXPECT_EQ(b.stages.size(), 18u);
  EXPECT_LT(b.max_v_err_h_mps, 1e-6);
  EXPECT_LT(b.max_v_err_u_mps, 1e-6);
  EXPECT_LT(b.max_phi_h_rad, 1e-3 * kArcsec);
  EXPECT_LT(b.max_phi_u_rad, 1e-3 * kArcsec);
  EXPECT_LT(b.max_pos_err_h_m, 1e-3);
  for (const StageRecord& r : b.stages) {
    EXPECT_LT((r.phi_after_rad - r.phi_before_rad).norm(), 1e-4 * kArcsec) << r.t_start_s;
    EXPECT_LT(r.max_dv_during_mps, 1e-6) << r.t_start_s;
  }
}

TEST(ChainBudget, Stage2FramesFrontEndNav) {
  const emu::Scenario s = quiet_scenario();
  FrameChain ch(s, 0.0);
  const NavBudget b = run_nav(ch.gen->truth(),
                              [&ch](Vec3* a, Vec3* v, double* t) { return ch.next(a, v, t); }, 1.0);
  print_nav("stage2 frames", b);
  // Measured: 1.8e-5 m/s (PIGA pulse 1e-5 m/s, bounded), tilt 0.025 arcsec, per-stage attitude jump
  // <= 0.001 arcsec (<= 0.004 ppm of the angle), per-stage velocity jump <= 0.008 mm/s.
  EXPECT_EQ(b.stages.size(), 18u);
  EXPECT_LT(b.max_v_err_h_mps, 3e-5);
  EXPECT_LT(b.max_v_err_u_mps, 3e-5);
  EXPECT_LT(b.max_phi_h_rad, 0.05 * kArcsec);
  EXPECT_LT(b.max_phi_u_rad, 0.01 * kArcsec);
  for (const StageRecord& r : b.stages) {
    EXPECT_LT((r.phi_after_rad - r.phi_before_rad).norm(), 0.005 * kArcsec) << r.t_start_s;
    EXPECT_LT((r.phi_after_rad - r.phi_before_rad).norm() / std::fabs(r.angle_rad), 0.02e-6) << r.t_start_s;
    EXPECT_LT((r.dv_after_mps - r.dv_before_mps).norm(), 2e-5) << r.t_start_s;
    EXPECT_LT(r.max_dv_during_mps, 3e-5) << r.t_start_s;
  }
}

TEST(ChainBudget, Stage3AlignedVsTruth) {
  const emu::Scenario s = quiet_scenario();
  const AlignmentBudget a = run_alignment(s, 0.0);
  std::printf("[stage3] samples %ld moving %ld time_us mismatches %ld\n", a.samples, a.moving_samples,
              a.time_us_mismatch);
  std::printf("  fog rms static %.3e rad moving (%.3e %.3e %.3e) rad; tau %.4e s\n",
              a.fog_rms_static_rad.norm(), a.fog_rms_moving_rad.x(), a.fog_rms_moving_rad.y(),
              a.fog_rms_moving_rad.z(), a.fog_tau_s);
  std::printf("  piga rms static %.3e m/s moving (%.3e %.3e %.3e) m/s; tau %.4e s\n",
              a.piga_rms_static_mps.norm(), a.piga_rms_moving_mps.x(), a.piga_rms_moving_mps.y(),
              a.piga_rms_moving_mps.z(), a.piga_tau_s);
  std::printf("  fog max running angle %.4f arcsec, max stage angle %.4f arcsec = %.4f ppm\n",
              a.fog_max_running_angle_rad / kArcsec, a.fog_max_stage_angle_rad / kArcsec,
              a.fog_max_stage_scale * 1e6);
  std::printf("  piga max running dv %.3e m/s\n", a.piga_max_running_dv_mps);
  std::printf("  runner regressors, noise-free (quantization only): cycle-mean rate rms %.3e rad/s, "
              "half-cycle wdot rms %.3e rad/s^2 per axis\n", a.w_cycle_rms_radps, a.wdot_half_rms_radps2);
  std::printf("  encoder max err %.3e rad, age %.1f..%.1f us\n", a.enc_max_err_rad, a.enc_age_min_s * 1e6,
              a.enc_age_max_s * 1e6);
  // Alignment of FOG vs PIGA exact to < 1e-8 s (measured 9e-10 s and 2e-14 s); FIR transients and
  // quantization leave < 0.05 arcsec running angle error (measured 0.026) and < 0.1 ppm per stage.
  EXPECT_EQ(a.samples, 8399980);
  EXPECT_EQ(a.time_us_mismatch, 0);
  EXPECT_GT(a.moving_samples, 400000);
  EXPECT_LT(std::fabs(a.fog_tau_s), 1e-8);
  EXPECT_LT(std::fabs(a.piga_tau_s), 1e-9);
  EXPECT_LT(a.fog_max_running_angle_rad, 0.05 * kArcsec);
  EXPECT_LT(a.fog_max_stage_scale, 0.1e-6);
  EXPECT_LT(a.piga_max_running_dv_mps, 2.0 * s.board.piga_lsb_mps);
  // FOG residual per sample: quantization with carried remainder (< 1 lsb rms per axis).
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(a.fog_rms_moving_rad[i], s.board.fog_lsb_rad);
    EXPECT_LT(a.piga_rms_moving_mps[i], s.board.piga_lsb_mps);
  }
  // Encoder age = link latency + sampling grid (+ one frame): [latency, latency + 1/rate + Ts].
  EXPECT_GE(a.enc_age_min_s, s.board.encoder_latency_s - 1e-6);
  EXPECT_LE(a.enc_age_max_s, s.board.encoder_latency_s + 1.0 / s.board.encoder_rate_hz + s.sample_period_s() + 1e-6);
}

TEST(ChainBudget, Stage3NoiseDelivered) {
  emu::Scenario s = quiet_scenario();
  s.noise.gyro_arw_dpsh = 1e-4;
  s.noise.accel_vrw_ugpsHz = 1.0;
  const AlignmentBudget a = run_alignment(s, s.path_start_s() + 1.0);
  std::printf("[stage3 noise] ARW delivered %.4e rad/sqrt(s) (configured %.4e), VRW delivered %.4e m/s/sqrt(s) "
              "(configured %.4e)\n", a.fog_arw_rad_per_sqrt_s, 1e-4 * units::kDpsh_radps,
              a.piga_vrw_mps_per_sqrt_s, 1.0 * units::kUgpsHz_mps2);
  // 299 one-second windows x 3 axes: sd estimate good to ~2.4 % (1 sigma). The 1 s PIGA sums also
  // carry the quantization of the two window ends (2 lsb^2/12).
  std::printf("  runner regressors from noisy gyro data: cycle-mean rate rms %.3e rad/s, half-cycle wdot rms "
              "%.3e rad/s^2 per axis\n", a.w_cycle_rms_radps, a.wdot_half_rms_radps2);
  // FOG pulse quantization alone gives lsb / (sqrt(2) Th^2) = 5.5e-4 rad/s^2 (uniform remainders,
  // Th = 2.5 ms); measured 5.4e-4 with noise (the FIR attenuates the ARW part near 200 Hz).
  const double Th = 0.5 * kN * s.sample_period_s();
  const double wdot_q = s.board.fog_lsb_rad / (std::sqrt(2.0) * Th * Th);
  EXPECT_NEAR(a.wdot_half_rms_radps2 / wdot_q, 1.0, 0.25);
  const double arw = 1e-4 * units::kDpsh_radps;
  const double lsb = s.board.piga_lsb_mps;
  const double vrw_eff = std::sqrt(std::pow(units::kUgpsHz_mps2, 2) + 2.0 * lsb * lsb / 12.0);
  EXPECT_NEAR(a.fog_arw_rad_per_sqrt_s / arw, 1.0, 0.1);
  EXPECT_NEAR(a.piga_vrw_mps_per_sqrt_s / vrw_eff, 1.0, 0.1);
}

}  // namespace
}  // namespace rins::itest
