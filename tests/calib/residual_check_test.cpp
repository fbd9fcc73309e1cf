// calib::ResidualCheck (docs/calibration-model.md section 12) on synthetic inputs with known
// statistics: white N(0,1) innovations (mean NIS 1, lag-1 autocorrelation 0 within their sampling
// spread), scaled ones, an AR(1) sequence (the effective-dof bound), and the at-rest base rate of a
// still base (white noise at the gyro level) against a sine sway of known period.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calib/residual_check.h"

namespace rins {
namespace {

using calib::ResidualCheck;
using calib::ResidualSummary;
using calib::ResidualVerdict;

const bool kPosRows[6] = {false, false, false, true, true, true};

ResidualSummary innovations(double scale, double rho, int n, unsigned seed) {
  ResidualCheck c;
  c.reset();
  std::mt19937_64 g(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  double x[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < n; ++k) {
    double nu[6];
    for (int i = 0; i < 6; ++i) {  // AR(1) with unit variance
      x[i] = rho * x[i] + std::sqrt(1.0 - rho * rho) * N(g);
      nu[i] = scale * x[i];
    }
    c.add_innovations(nu, kPosRows);
  }
  return c.summary();
}

TEST(ResidualCheck, WhiteInnovationsAreConsistent) {
  const int n = 20000;
  const ResidualSummary s = innovations(1.0, 0.0, n, 1);
  for (int i = 3; i < 6; ++i) {
    EXPECT_EQ(s.nis_n[i], static_cast<std::uint32_t>(n));
    EXPECT_NEAR(s.nis_mean[i], 1.0, 5.0 * std::sqrt(2.0 / n));  // chi-square(n) / n
    EXPECT_NEAR(s.lag1_corr[i], 0.0, 5.0 / std::sqrt(n));
  }
  EXPECT_EQ(s.nis_n[0], 0u);  // velocity rows not used
  EXPECT_FALSE(s.nis_rejected);
  EXPECT_FALSE(s.rate_available);
  EXPECT_FALSE(s.rejected);
  EXPECT_EQ(s.verdict, ResidualVerdict::kConsistent);
}

TEST(ResidualCheck, InnovationsLargerThanTheCovarianceAllowsAreRejected) {
  const ResidualSummary s = innovations(1.5, 0.0, 20000, 2);  // NIS mean 2.25
  EXPECT_NEAR(s.nis_max, 2.25, 0.1);
  EXPECT_TRUE(s.nis_rejected);
  EXPECT_EQ(s.verdict, ResidualVerdict::kInnovations);
}

TEST(ResidualCheck, CorrelatedInnovationsWidenTheBound) {
  // rho = 0.99: effective dof N (1 - rho) / (1 + rho) ~ 100 of 20000 (the estimate scatters), so
  // the bound widens from ~1.03 (white, 20000 dof) to that of ~100 dof, and a consistent AR(1)
  // sequence is not rejected.
  const ResidualSummary w = innovations(1.0, 0.0, 20000, 3);
  const ResidualSummary c = innovations(1.0, 0.99, 20000, 3);
  EXPECT_NEAR(c.lag1_corr[3], 0.99, 0.01);
  EXPECT_GT(c.nis_dof[3], 20.0);
  EXPECT_LT(c.nis_dof[3], 400.0);
  EXPECT_GT(c.nis_bound_row[3], w.nis_bound_row[3]);
  EXPECT_LT(w.nis_bound_row[3], 1.05);
  EXPECT_FALSE(c.nis_rejected);
}

// A gimbal at rest for 100 s, 200 Hz cycles, the base turning by rate(t) (n frame).
template <class Rate>
ResidualSummary at_rest(Rate rate, double bound) {
  ResidualCheck c;
  calib::ResidualCheckConfig cfg;
  cfg.rate_bound_radps = bound;
  c.configure(cfg);
  c.reset();
  const double T = 0.005;
  for (int k = 0; k < 20000; ++k) c.add_cycle(true, rate(k * T) * T, T);
  return c.summary();
}

TEST(ResidualCheck, StillBaseRateIsGyroNoiseAndIsNotRejected) {
  std::mt19937_64 g(4);
  std::normal_distribution<double> N(0.0, 1.0);
  // ARW 1e-4 deg/sqrt(h) = 2.9e-8 rad/sqrt(s): per 5 ms cycle a rate noise of 2.9e-8 / sqrt(T); a
  // residual bias of 0.01 deg/h on the x axis.
  const double arw = 2.908882e-8, T = 0.005, bias = 4.85e-8;
  const double bound = 10.0 * std::sqrt(4.85e-7 * 4.85e-7 + arw * arw / ResidualCheck::kRateWindow_s);
  const ResidualSummary s = at_rest([&](double) { return Vec3(bias + arw / std::sqrt(T) * N(g), arw / std::sqrt(T) * N(g), arw / std::sqrt(T) * N(g)); }, bound);
  EXPECT_TRUE(s.rate_available);
  // (100 s - 1 s settling) / 0.1 s windows
  EXPECT_NEAR(static_cast<double>(s.rate_windows), 990.0, 1.0);
  // RMS = sqrt(bias^2 + arw^2 / window) per axis
  EXPECT_NEAR(s.rate_rms_radps[1], arw / std::sqrt(0.1), 0.1 * arw / std::sqrt(0.1));
  EXPECT_NEAR(s.rate_rms_radps[0], std::sqrt(bias * bias + arw * arw / 0.1), 0.1 * bias);
  EXPECT_FALSE(s.rate_rejected);
  EXPECT_FALSE(s.rejected);
}

TEST(ResidualCheck, SwayAtRestIsRejectedWithItsPeriod) {
  const double kPi = 3.14159265358979;
  // 0.5 deg at 7 s about E, 0.3 deg at 9 s about N, 0.2 deg at 13 s about U: rate amplitudes A 2 pi / P.
  const double A[3] = {0.5, 0.3, 0.2}, P[3] = {7.0, 9.0, 13.0};
  const ResidualSummary s = at_rest(
      [&](double t) {
        Vec3 w;
        for (int k = 0; k < 3; ++k) w[k] = A[k] * kPi / 180.0 * 2.0 * kPi / P[k] * std::cos(2.0 * kPi * t / P[k] + 0.3);
        return w;
      },
      5e-6);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(s.rate_rms_radps[k], A[k] * kPi / 180.0 * 2.0 * kPi / P[k] / std::sqrt(2.0), 0.05 * s.rate_rms_radps[k]) << k;
    EXPECT_NEAR(s.rate_period_s[k], P[k], 0.1 * P[k]) << k;  // 99 s of data: +-1 sign change
  }
  EXPECT_TRUE(s.rate_rejected);
  EXPECT_TRUE(s.rejected);
  EXPECT_EQ(s.verdict, ResidualVerdict::kBaseMotion);
  EXPECT_EQ(s.dominant_axis, 0);
}

TEST(ResidualCheck, MotionEndsTheRestIntervalAndItsSettling) {
  ResidualCheck c;
  c.reset();
  const double T = 0.005;
  // 0.5 s at rest, 0.5 s moving, 0.9 s at rest: never settled (1 s), no window.
  for (int k = 0; k < 100; ++k) c.add_cycle(true, Vec3(1e-3, 0, 0) * T, T);
  for (int k = 0; k < 100; ++k) c.add_cycle(false, Vec3(1.0, 0, 0) * T, T);
  for (int k = 0; k < 180; ++k) c.add_cycle(true, Vec3(1e-3, 0, 0) * T, T);
  EXPECT_EQ(c.summary().rate_windows, 0u);
  for (int k = 0; k < 60; ++k) c.add_cycle(true, Vec3(1e-3, 0, 0) * T, T);  // 1.2 s at rest: 0.2 s settled
  EXPECT_EQ(c.summary().rate_windows, 2u);
  EXPECT_NEAR(c.summary().rate_rms_radps[0], 1e-3, 1e-12);
}

}  // namespace
}  // namespace rins
