// calib::ReferenceAttitude: the gimbal attitude carried by the low-passed base attitude of the
// strapdown. Checked against the truth of a rotating gimbal on a fixed base: exact without noise,
// the first-order low-pass statistics with white attitude jitter, the exp(-t/tau) step response,
// and a bad input that leaves it as it is.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "calib/reference_attitude.h"
#include "nav/attitude.h"

using namespace rins;
using namespace rins::calib;

namespace {

const Mat3 kBase = nav::dcm_from_rotvec(Vec3(0.01, -0.02, 1.2));  // true turntable base -> ENU

// Gimbal attitude (body -> base) of a two-axis motion at time t.
Mat3 gimbal(double t_s) { return nav::rot_x(0.35 * t_s) * nav::rot_z(0.1 * t_s); }

double angle_rad(const Mat3& A, const Mat3& B) { return nav::rotvec_from_dcm(A.transpose() * B).norm(); }

}  // namespace

TEST(ReferenceAttitude, EqualsTheStrapdownWithoutNoiseWhileTheGimbalTurns) {
  ReferenceAttitude r;
  EXPECT_FALSE(r.valid());
  const double T = 0.005, tau = 300.0;
  double worst = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * T;
    r.update(kBase * gimbal(t), gimbal(t), T, tau);
    worst = std::max(worst, angle_rad(r.at(gimbal(t)), kBase * gimbal(t)));
  }
  EXPECT_TRUE(r.valid());
  EXPECT_LT(worst, 1e-12);
}

TEST(ReferenceAttitude, StepOfTheStrapdownIsFollowedWithTheTimeConstant) {
  ReferenceAttitude r;
  const double T = 0.1, tau = 30.0;
  r.update(kBase * gimbal(0.0), gimbal(0.0), T, tau);
  const Vec3 step(0.0, 0.0, 1e-3);  // 1 mrad heading correction of the strapdown
  const Mat3 shifted = nav::dcm_from_rotvec(step) * kBase;
  const int n = static_cast<int>(std::lround(tau / T));
  for (int k = 1; k <= n; ++k) r.update(shifted * gimbal(k * T), gimbal(k * T), T, tau);
  // remaining error after tau: (1 - T/tau)^(tau/T) of the step (exp(-1) for T << tau)
  const double expect = 1e-3 * std::pow(1.0 - T / tau, n);
  EXPECT_NEAR(angle_rad(r.base_attitude(), shifted), expect, 1e-3 * 1e-6);
  EXPECT_NEAR(expect / 1e-3, std::exp(-1.0), 2e-3);
}

TEST(ReferenceAttitude, WhiteAttitudeJitterIsReducedAsAFirstOrderLowPass) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double T = 0.1, tau = 30.0, sd = 1e-5;  // rad per axis, independent every epoch
  ReferenceAttitude r;
  double s2 = 0.0;
  Vec3 mean = Vec3::Zero();
  int m = 0;
  for (int k = 0; k < 60000; ++k) {
    const double t = k * T;
    const Vec3 j(sd * n01(rng), sd * n01(rng), sd * n01(rng));
    r.update(nav::dcm_from_rotvec(j) * kBase * gimbal(t), gimbal(t), T, tau);
    if (t > 10.0 * tau) {
      const Vec3 e = nav::rotvec_from_dcm(kBase.transpose() * r.base_attitude());
      s2 += e.squaredNorm() / 3.0;
      mean += e;
      ++m;
    }
  }
  const double a = T / tau;
  const double expect_sd = sd * std::sqrt(a / (2.0 - a));  // stationary output of the low pass
  EXPECT_NEAR(std::sqrt(s2 / m) / expect_sd, 1.0, 0.1);
  EXPECT_LT((mean / m).norm(), 0.2 * expect_sd);
}

TEST(ReferenceAttitude, NonFiniteInputLeavesItAsItIs) {
  ReferenceAttitude r;
  r.update(kBase * gimbal(1.0), gimbal(1.0), 0.1, 30.0);
  const Mat3 before = r.base_attitude();
  Mat3 bad = kBase;
  bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  r.update(bad, gimbal(1.1), 0.1, 30.0);
  r.update(kBase * gimbal(1.2), gimbal(1.2), 0.0, 30.0);  // zero cycle length
  EXPECT_TRUE(r.base_attitude() == before);
}
