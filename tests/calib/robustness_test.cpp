// Bad input ends with a clear error, not a wrong result (issue 5 "must show" 5, input side):
// IMU CSV files that are corrupted (bad columns, non-finite values, irregular time steps) or too
// short for the scenario's timeline are rejected with the file and line named. Also the filter's
// divergence guard: a non-finite input cycle is counted and skipped, the state stays finite.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "common/units.h"
#include "emu/harness.h"

using namespace rins;
using namespace rins::emu;

namespace {

std::string write_csv(const std::string& name, const std::string& body) {
  const std::string path = std::string("/tmp/rins_calib_test_") + name + ".csv";
  std::ofstream f(path);
  f << body;
  return path;
}

// Static IMU at rest (body = ENU) at rate_hz for dur_s: increments of earth rate and gravity.
std::string static_rows(double rate_hz, double dur_s) {
  const double dt = 1.0 / rate_hz, L = 28.2 * units::kDeg_rad, W = 7.292115e-5, g = 9.7915;
  std::string s = "t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps\n";
  char b[256];
  const long n = static_cast<long>(dur_s * rate_hz);
  for (long k = 1; k <= n; ++k) {
    std::snprintf(b, sizeof b, "%.6f,0,%.12e,%.12e,0,0,%.12e\n", k * dt, W * std::cos(L) * dt,
                  W * std::sin(L) * dt, g * dt);
    s += b;
  }
  return s;
}

std::string error_of(const std::string& csv) {
  Scenario s = default_scenario();
  s.site.lat_deg = 28.2;
  HarnessOptions o;
  o.imu_csv = csv;
  try {
    run_calibration(s, o);
  } catch (const HarnessInputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(CalibRobustness, CsvWithBadColumnNamesTheLine) {
  const std::string p = write_csv("badcol", "t_s,a,b,c,d,e,f\n0.01,0,0,0,0,0,0.098\n0.02,0,0,0,0,0.098\n");
  const std::string e = error_of(p);
  EXPECT_NE(e.find(p + ":3:"), std::string::npos) << e;
  EXPECT_NE(e.find("7 numeric columns"), std::string::npos) << e;
}

TEST(CalibRobustness, CsvWithNonFiniteValueIsRejected) {
  const std::string p = write_csv("nan", "0.01,0,0,0,0,0,0.098\n0.02,0,nan,0,0,0,0.098\n");
  const std::string e = error_of(p);
  EXPECT_NE(e.find(":2:"), std::string::npos) << e;
}

TEST(CalibRobustness, CsvWithIrregularTimeStepIsRejected) {
  const std::string p =
      write_csv("gap", "0.01,0,0,0,0,0,0.098\n0.02,0,0,0,0,0,0.098\n0.04,0,0,0,0,0,0.098\n");
  const std::string e = error_of(p);
  EXPECT_NE(e.find(":3: time step"), std::string::npos) << e;
}

TEST(CalibRobustness, TooShortCsvIsAnErrorNotAResult) {
  // 100 Hz, 200 s of a static IMU: coarse + fine alignment (300 s) are not even complete.
  const std::string p = write_csv("short", static_rows(100.0, 200.0));
  const std::string e = error_of(p);
  EXPECT_NE(e.find("the log ends at t = 200.000 s, before the end of fine alignment at 300.000 s"), std::string::npos) << e;
  EXPECT_NE(e.find("[timeline]"), std::string::npos) << e;
}

TEST(CalibRobustness, NonFiniteCycleIsCountedAndSkipped) {
  calib::CalibrationFilter f;
  calib::CalibConfig cfg = calib::default_calib_config(2.9e-8, 1.96e-5, 0.0, 0.0);
  calib::BaseSite site;
  f.init(cfg, ImuParams(), site);
  calib::ErrorModelPoint pt;
  pt.f_b_mps2 = pt.f1_b_mps2 = Vec3(0, 0, 9.8);
  calib::MeasurementPoint mp;
  pt.w_ib_b_radps.x() = std::nan("");
  EXPECT_FALSE(f.cycle(pt, mp, 0.005));
  EXPECT_EQ(f.diagnostics().bad_inputs, 1u);
  EXPECT_TRUE(f.covariance().allFinite());
}
