// The whole online procedure on the Table 2 scenario through the emulation harness (app::Firmware
// with its self-calibration on the emulated board), seed 1, two boots as the demo.
// Asserted against truth: Kw within 0.006 (m/s^2)/(rad/s), gyro and accel scale within 3 ppm, gyro
// misalignment within 15 arcsec, accel misalignment within 9 arcsec, accel lag within 0.05 ms,
// lever-arm sum within 2 mm, no gated update, and every error within 3 of its own sigma (the
// Monte Carlo consistency is in docs/calibration-results.md). The biases (limited by the scenario's
// bias instability) and the individual lever arms (only their sum is observable) are reported
// there, not asserted against the targets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <unistd.h>

#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/harness.h"
#include "table2_scenario.h"

using namespace rins;
using namespace rins::emu;

using rins::emu::testing::table2_scenario;

TEST(CalibEndToEnd, Table2ScenarioKwMisalignmentLag) {
  const Scenario s = table2_scenario();
  HarnessOptions o;
  o.convergence = false;
  o.passes = 2;
  const RunResult r = run_calibration(s, o);
  EXPECT_EQ(r.diag.gated, 0u);
  EXPECT_EQ(r.diag.recoveries, 0u);
  EXPECT_EQ(r.passes, 2);
  EXPECT_EQ(r.reference_attitude_from_pass, 2);
  auto err = [&](const char* name) {
    const int i = imu_param_index(name);
    return std::fabs(imu_param_si(r.estimate, i) - imu_param_si(r.truth, i)) /
           imu_param_info(i).si_per_unit;
  };
  for (const char* n : {"accel.kw.x", "accel.kw.y", "accel.kw.z"}) EXPECT_LT(err(n), 0.006) << n;
  for (const char* n : {"gyro.misalign.yx", "gyro.misalign.zx", "gyro.misalign.zy"})
    EXPECT_LT(err(n), 15.0) << n;
  for (const char* n : {"accel.misalign.xy", "accel.misalign.xz", "accel.misalign.yx",
                        "accel.misalign.yz", "accel.misalign.zx", "accel.misalign.zy"})
    EXPECT_LT(err(n), 9.0) << n;
  EXPECT_LT(err("timing.accel_lag"), 0.05);
  for (const char* n : {"gyro.scale.x", "gyro.scale.y", "gyro.scale.z", "accel.scale.x", "accel.scale.y",
                        "accel.scale.z"})
    EXPECT_LT(err(n), 3.0) << n;
  for (int i = 0; i < kNumImuParams; ++i) {
    const double e = std::fabs(imu_param_si(r.estimate, i) - imu_param_si(r.truth, i));
    EXPECT_LT(e, 3.0 * r.sigma_si[i]) << imu_param_info(i).name;
  }
  const Vec3 sum_true = s.truth.lever_outer_m + s.truth.lever_inner_m;
  EXPECT_LT((r.lever_sum_m - sum_true).cwiseAbs().maxCoeff(), 2e-3);
}

// The model against exact truth: the same Table 2 scenario with noise-free sensors (the PIGA pulse
// remainder and the FOG/encoder quantisation stay), the filter with paper-grade ARW/VRW, 2 passes.
// With the position rows (default) every parameter ends within 0.5 of its sigma (measured max 0.07);
// with the velocity rows the pulse remainder alone gave 11 sigma (the git history of docs/calibration-results.md).
TEST(CalibEndToEnd, NoiseFreeTable2TruthIsRecoveredWithinHalfSigma) {
  Scenario s = table2_scenario();
  s.noise.gyro_arw_dpsh = 0.0;
  s.noise.gyro_bias_instability_dph = 0.0;
  s.noise.accel_vrw_ugpsHz = 0.0;
  s.noise.accel_bias_instability_ug = 0.0;
  s.filter.gyro_arw_dpsh = 1e-4;  // the filter keeps a paper-grade noise model
  s.filter.accel_vrw_ugpsHz = 2.0;
  HarnessOptions o;
  o.convergence = false;
  o.passes = 2;
  const RunResult r = run_calibration(s, o);
  EXPECT_EQ(r.diag.gated, 0u);
  double worst = 0.0;
  for (int i = 0; i < kNumImuParams; ++i) {
    const double z = (imu_param_si(r.estimate, i) - imu_param_si(r.truth, i)) / r.sigma_si[i];
    if (std::string(imu_param_info(i).name).rfind("lever.", 0) == 0) continue;  // the split: prior
    EXPECT_LT(std::fabs(z), 0.5) << imu_param_info(i).name;
    worst = std::max(worst, std::fabs(z));
  }
  const Vec3 sum_true = s.truth.lever_outer_m + s.truth.lever_inner_m;
  for (int a = 0; a < 3; ++a)
    EXPECT_LT(std::fabs(r.lever_sum_m[a] - sum_true[a]), 0.5 * r.lever_sum_sigma_m[a]) << a;
  std::printf("noise-free Table 2: worst |error/sigma| %.3f\n", worst);
}

// An increment log through the firmware's cycle processor (rins-emu calibrate --imu-csv): the exact
// increments of the Table 2 path (emu::TruthIncrementStream, 4 kHz summed to 200 Hz rows) with
// sensor errors applied in the forward sense of interfaces.md section 3 (bias, scale, misalignment
// of both triads; no Kw, K2, lever arms or lag), no noise. The scenario's [path] is not used: the
// end of the data closes the rotation path. 2 boots; every error within 3 sigma, scale factors
// within 1 ppm, misalignments within 2 arcsec.
TEST(CalibEndToEnd, IncrementLogThroughTheCycleProcessorRecoversTheSensorErrors) {
  Scenario s = table2_scenario();
  ImuParams truth;
  truth.S_g = s.truth.S_g;
  truth.b_g_radps = s.truth.b_g_radps;
  truth.S_a = s.truth.S_a;
  truth.b_a_mps2 = s.truth.b_a_mps2;
  s.truth = ImuParams();  // the log is made from exact increments; the errors are applied below
  s.truth.lever_outer_m.setZero();
  const std::string csv = ::testing::TempDir() + "rins_imu_log_" + std::to_string(::getpid()) + ".csv";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f, "t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps\n");
    TruthIncrementStream src(s);
    TruthSample ts;
    Vec3 th = Vec3::Zero(), dv = Vec3::Zero();
    int k = 0;
    const double T = 20.0 / s.board.frame_rate_hz;  // 200 Hz rows
    Mat3 Mg = Mat3::Identity() + truth.S_g;
    Mg(0, 1) = Mg(0, 2) = Mg(1, 2) = 0.0;  // the gyro S is lower triangular
    const Mat3 Ma = Mat3::Identity() + truth.S_a;
    while (src.next(&ts)) {
      th += ts.dtheta_rad;
      dv += ts.dv_mps;
      if (++k < 20) continue;
      const Vec3 a = Mg * th + truth.b_g_radps * T, b = Ma * dv + truth.b_a_mps2 * T;
      std::fprintf(f, "%.6f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", ts.t_s, a.x(), a.y(), a.z(), b.x(), b.y(), b.z());
      th.setZero();
      dv.setZero();
      k = 0;
    }
    ASSERT_EQ(std::fclose(f), 0);
  }
  s.path.given = false;  // no [path]: the data end the rotation path
  s.filter.gyro_arw_dpsh = 1e-4;
  s.filter.accel_vrw_ugpsHz = 2.0;
  HarnessOptions o;
  o.imu_csv = csv;
  o.passes = 2;
  o.convergence = false;
  const RunResult r = run_calibration(s, o);
  std::remove(csv.c_str());
  EXPECT_EQ(r.input, "imu-csv");
  EXPECT_EQ(r.passes, 2);
  EXPECT_NEAR(r.path_s, table2_scenario().path_duration_s(), 0.01);  // the data end the path
  EXPECT_EQ(r.diag.gated, 0u);
  double worst = 0.0;
  for (int i = 0; i < kNumImuParams; ++i) {
    const std::string n = imu_param_info(i).name;
    if (n.rfind("lever.", 0) == 0) continue;  // the split: prior-proportional
    const double e = imu_param_si(r.estimate, i) - imu_param_si(truth, i);
    EXPECT_LT(std::fabs(e), 3.0 * r.sigma_si[i]) << n;
    worst = std::max(worst, std::fabs(e) / r.sigma_si[i]);
    const double e_unit = std::fabs(e) / imu_param_info(i).si_per_unit;
    if (n.find(".scale.") != std::string::npos) {
      EXPECT_LT(e_unit, 1.0) << n;
    }
    if (n.find(".misalign.") != std::string::npos) {
      EXPECT_LT(e_unit, 2.0) << n;
    }
  }
  std::printf("increment log, 2 boots: worst |error/sigma| %.3f\n", worst);
}
