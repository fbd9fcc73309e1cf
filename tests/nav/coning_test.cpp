// Coning / sculling: the coefficient table against its defining equations, exactness for linearly
// varying rates, and simulated classic coning and sculling (exact increments, 4 kHz) against the
// algorithm's theoretical residual (docs/nav.md 3.2).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/units.h"
#include "nav/attitude.h"
#include "nav/strapdown.h"
#include "truth.h"

using namespace rins;
using namespace rins::nav;
using namespace rins::navtest;

TEST(ConingCoefficients, KnownValuesAndLinearRateCondition) {
  // Literature values (Ignagni / PSINS) for n = 2..4.
  EXPECT_NEAR(coning_coefficient(2, 1), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(coning_coefficient(3, 1), 27.0 / 20.0, 1e-15);
  EXPECT_NEAR(coning_coefficient(3, 2), 9.0 / 20.0, 1e-15);
  EXPECT_NEAR(coning_coefficient(4, 1), 214.0 / 105.0, 1e-15);
  EXPECT_NEAR(coning_coefficient(4, 2), 92.0 / 105.0, 1e-15);
  EXPECT_NEAR(coning_coefficient(4, 3), 54.0 / 105.0, 1e-15);
  EXPECT_EQ(coning_coefficient(1, 1), 0.0);
  EXPECT_EQ(coning_coefficient(33, 1), 0.0);
  // k = 1 and k = 2 rows of the defining system (well conditioned enough for doubles):
  //   sum_s K_s s = n^3 / 12 (n >= 2),   sum_s K_s (2 s^5 - (s+1)^5 - (s-1)^5) = -n^5 / 2 (n >= 3).
  for (int n = 2; n <= kMaxSubsamples; ++n) {
    double a = 0.0, b = 0.0;
    for (int s = 1; s < n; ++s) {
      const double K = coning_coefficient(n, s);
      a += K * s;
      b += K * (2 * std::pow(s, 5) - std::pow(s + 1, 5) - std::pow(s - 1, 5));
    }
    EXPECT_NEAR(a / (n * n * n / 12.0), 1.0, 1e-12) << n;
    if (n >= 3) {
      EXPECT_NEAR(b / (-0.5 * std::pow(n, 5)), 1.0, 1e-9) << n;
    }
  }
  // Leading residual terms c_n lambda^(2n+1) (exact rationals 1/30, 3/280, 1/315).
  EXPECT_NEAR(coning_residual_per_cycle(2, 0.01, true) / std::pow(0.01, 5), 1.0 / 30.0, 1e-5);
  EXPECT_NEAR(coning_residual_per_cycle(3, 0.05, true) / std::pow(0.05, 7), 3.0 / 280.0, 2e-4);
  EXPECT_NEAR(coning_residual_per_cycle(1, 0.01, true) / std::pow(0.01, 5), 1.0 / 60.0, 1e-5);
}

TEST(ConingCoefficients, ExactForLinearlyVaryingRate) {
  // omega(t) = a + b t: the second-order rotation vector term is (1/12) (a x b) T^3 exactly; every
  // n (and n = 1 with the previous sample) must reproduce it.
  const Vec3 a(0.3, -0.2, 0.5), b(2.0, 1.0, -3.0);
  const double h = 2.5e-4;
  for (int n = 1; n <= kMaxSubsamples; ++n) {
    Vec3 th[kMaxSubsamples + 1], dv[kMaxSubsamples + 1];
    // sample index -1 (previous) .. n-1; the cycle starts at t = 0.
    for (int k = -1; k < n; ++k) {
      const double t0 = k * h, t1 = t0 + h;
      th[k + 1] = a * h + b * 0.5 * (t1 * t1 - t0 * t0);
      dv[k + 1] = Vec3::Zero();
    }
    CompensatedIncrements ci;
    compensate_increments(th + 1, dv + 1, n, &th[0], &dv[0], CompensationOptions(), &ci);
    const double T = n * h;
    const Vec3 expect = ci.dtheta_sum_rad + a.cross(b) * T * T * T / 12.0;
    EXPECT_LT((ci.dphi_rad - expect).norm(), 1e-13 * (a.cross(b) * T * T * T / 12.0).norm() + 1e-20)
        << n;
  }
}

namespace {

// Least-squares slope of y(t).
double slope(const std::vector<double>& t, const std::vector<double>& y) {
  double st = 0, sy = 0, stt = 0, sty = 0;
  const double N = static_cast<double>(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    st += t[i];
    sy += y[i];
    stt += t[i] * t[i];
    sty += t[i] * y[i];
  }
  return (N * sty - st * sy) / (N * stt - st * st);
}

// Inertial-frame attitude integration of classic coning (half-angle alpha, frequency f_hz) with n
// samples of h per cycle over `duration`; returns the drift rate (rad/s) about the cone axis (b-x).
double coning_drift(int n, double f_hz, double alpha, double duration, bool coning) {
  ConingMotion m;
  m.alpha_rad = alpha;
  m.Omega_radps = 2.0 * units::kPi * f_hz;
  const double h = 2.5e-4, T = n * h;
  const int cycles = static_cast<int>(duration / T + 0.5);
  Quat q = m.q(0.0);
  CompensationOptions opt;
  opt.coning = coning;
  Vec3 th[kMaxSubsamples], dv[kMaxSubsamples];
  Vec3 prev_th = Vec3::Zero(), prev_dv = Vec3::Zero();
  bool have_prev = false;
  std::vector<double> tt, ex;
  for (int c = 1; c <= cycles; ++c) {
    const double t_end = c * T;
    for (int k = 0; k < n; ++k) {
      const double a = static_cast<double>((c - 1) * n + k) * h;  // edges from the sample index
      const double b = static_cast<double>((c - 1) * n + k + 1) * h;
      th[k] = integrate([&](double t) { return m.w(t); }, a, b);
      dv[k].setZero();
    }
    CompensatedIncrements ci;
    compensate_increments(th, dv, n, have_prev ? &prev_th : nullptr, have_prev ? &prev_dv : nullptr, opt, &ci);
    q = nav::normalized(q * quat_from_rotvec(ci.dphi_rad));
    prev_th = th[n - 1];
    have_prev = true;
    // error in the body frame: q_true^-1 q_computed
    const Vec3 err = rotvec_from_quat(m.q(t_end).conjugate() * q);
    tt.push_back(t_end);
    ex.push_back(err.x());
  }
  return slope(tt, ex);
}

// Relative size bound of the higher-order (alpha^4 for coning, A^3 B for sculling) drift that the
// second-order residual formula leaves out, in units of amplitude^2 * |uncorrected drift|.
constexpr double kHigherOrder = 0.5;

}  // namespace

class ConingSim : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(ConingSim, DriftMatchesTheoreticalResidual) {
  const int n = std::get<0>(GetParam());
  const double f_hz = std::get<1>(GetParam());
  const double alpha = 1.0 * units::kDeg_rad, h = 2.5e-4, T = n * h;
  const double lambda = 2.0 * units::kPi * f_hz * h;
  const double duration = 4.0;
  const double d_off = coning_drift(n, f_hz, alpha, duration, false);
  const double d_on = coning_drift(n, f_hz, alpha, duration, true);
  const double s2 = std::sin(alpha) * std::sin(alpha);
  const double th_off = s2 * coning_residual_per_cycle(n, lambda, false) / T;
  const double th_on = s2 * coning_residual_per_cycle(n, lambda, true) / T;
  // The uncorrected drift is the classic 1/2 sin^2(a) (W T - sin W T) / T (error = computed - true
  // is minus the missed coning term).
  EXPECT_NEAR(-d_off / th_off, 1.0, 0.01) << "uncorrected drift " << d_off;
  EXPECT_GT(std::fabs(d_off), 100.0 * std::fabs(d_on)) << d_off << " vs " << d_on;
  // Corrected drift equals the theoretical residual e(lambda) (second order in the cone angle) plus a
  // fourth-order term: bounded by kHigherOrder * sin^2(alpha) * |uncorrected| (its alpha^4 scaling
  // is asserted in ConingFloorScalesAsAlpha4).
  const double tol = 0.03 * std::fabs(th_on) + kHigherOrder * s2 * std::fabs(th_off);
  EXPECT_NEAR(d_on, -th_on, tol) << "corrected " << d_on << " theory " << -th_on;
  RecordProperty("drift_uncorrected_dph", std::to_string(d_off / units::kDph_radps));
  RecordProperty("drift_corrected_dph", std::to_string(d_on / units::kDph_radps));
  std::printf("coning n=%d f=%g Hz: uncorrected %.6e deg/h (theory %.6e), corrected %.6e deg/h (theory %.6e)\n",
              n, f_hz, d_off / units::kDph_radps, -th_off / units::kDph_radps, d_on / units::kDph_radps,
              -th_on / units::kDph_radps);
}

INSTANTIATE_TEST_SUITE_P(Nav, ConingSim,
                         ::testing::Combine(::testing::Values(1, 2, 3, 4, 20),
                                            ::testing::Values(10.0, 50.0)));

namespace {
// Classic sculling in the inertial frame: rotation A sin(Wt) about b-x, specific force
// B sin(Wt) along b-y. Returns the velocity drift rate (m/s^2) along the inertial z axis.
double sculling_drift(int n, double f_hz, double A, double B, double duration, bool sculling) {
  const double W = 2.0 * units::kPi * f_hz;
  const double h = 2.5e-4, T = n * h;
  const int cycles = static_cast<int>(duration / T + 0.5);
  auto C = [&](double t) { return rot_x(A * std::sin(W * t)); };
  auto w = [&](double t) { return Vec3(A * W * std::cos(W * t), 0.0, 0.0); };
  auto f = [&](double t) { return Vec3(0.0, B * std::sin(W * t), 0.0); };
  Quat q = Quat::Identity();
  Vec3 v = Vec3::Zero(), v_true = Vec3::Zero();
  CompensationOptions opt;
  opt.sculling = sculling;
  Vec3 th[kMaxSubsamples], dv[kMaxSubsamples];
  Vec3 prev_th = Vec3::Zero(), prev_dv = Vec3::Zero();
  bool have_prev = false;
  std::vector<double> tt, ez;
  for (int c = 1; c <= cycles; ++c) {
    const double t_end = c * T;
    for (int k = 0; k < n; ++k) {
      const double a = static_cast<double>((c - 1) * n + k) * h;  // edges from the sample index
      const double b = static_cast<double>((c - 1) * n + k + 1) * h;
      th[k] = integrate(w, a, b);
      dv[k] = integrate(f, a, b);
      v_true += integrate([&](double t) { return Vec3(C(t) * f(t)); }, a, b, 2);
    }
    CompensatedIncrements ci;
    compensate_increments(th, dv, n, have_prev ? &prev_th : nullptr, have_prev ? &prev_dv : nullptr, opt, &ci);
    v += q * ci.dv_b_mps;
    q = nav::normalized(q * quat_from_rotvec(ci.dphi_rad));
    prev_th = th[n - 1];
    prev_dv = dv[n - 1];
    have_prev = true;
    tt.push_back(t_end);
    ez.push_back((v - v_true).z());
  }
  return slope(tt, ez);
}
}  // namespace

class ScullingSim : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(ScullingSim, VelocityDriftMatchesTheoreticalResidual) {
  const int n = std::get<0>(GetParam());
  const double f_hz = std::get<1>(GetParam());
  const double A = 1.0 * units::kDeg_rad, B = 1.0, h = 2.5e-4, T = n * h;
  const double W = 2.0 * units::kPi * f_hz, lambda = W * h;
  const double duration = 4.0;
  const double d_off = sculling_drift(n, f_hz, A, B, duration, false);
  const double d_on = sculling_drift(n, f_hz, A, B, duration, true);
  const double k = A * B / W;
  const double th_off = k * coning_residual_per_cycle(n, lambda, false) / T;
  const double th_on = k * coning_residual_per_cycle(n, lambda, true) / T;
  EXPECT_NEAR(-d_off / th_off, 1.0, 0.01) << d_off;
  EXPECT_GT(std::fabs(d_off), 100.0 * std::fabs(d_on)) << d_off << " vs " << d_on;
  const double tol = 0.03 * std::fabs(th_on) + kHigherOrder * A * A * std::fabs(th_off);
  EXPECT_NEAR(d_on, -th_on, tol) << "corrected " << d_on << " theory " << -th_on;
  std::printf("sculling n=%d f=%g Hz: uncorrected %.6e ug (theory %.6e), corrected %.6e ug (theory %.6e)\n",
              n, f_hz, d_off / units::kUg_mps2, -th_off / units::kUg_mps2, d_on / units::kUg_mps2,
              -th_on / units::kUg_mps2);
}

INSTANTIATE_TEST_SUITE_P(Nav, ScullingSim,
                         ::testing::Combine(::testing::Values(1, 2, 3, 4, 20),
                                            ::testing::Values(10.0, 50.0)));

TEST(ConingFloor, ScalesAsAlpha4AndSculllingAsA3B) {
  // n = 20 at 50 Hz: the second-order residual is ~0, the measured drift is the higher-order term.
  // Doubling the cone angle multiplies it by (sin 2a / sin a)^4 ~ 16; doubling the sculling angle
  // amplitude multiplies the velocity drift floor by 8 (A^3 B).
  const double a1 = 1.0 * units::kDeg_rad, a2 = 2.0 * units::kDeg_rad;
  const double c1 = coning_drift(20, 50.0, a1, 4.0, true), c2 = coning_drift(20, 50.0, a2, 4.0, true);
  const double r_c = std::pow(std::sin(a2) / std::sin(a1), 4);
  EXPECT_NEAR(c2 / c1, r_c, 0.05 * r_c) << c1 << " " << c2;
  const double s1 = sculling_drift(20, 50.0, a1, 1.0, 4.0, true);
  const double s2 = sculling_drift(20, 50.0, a2, 1.0, 4.0, true);
  EXPECT_NEAR(s2 / s1, 8.0, 0.4) << s1 << " " << s2;
  std::printf("higher-order floor n=20 50 Hz: coning %.4e / %.4e deg/h (ratio %.3f), sculling %.4e / %.4e ug (ratio %.3f)\n",
              c1 / units::kDph_radps, c2 / units::kDph_radps, c2 / c1, s1 / units::kUg_mps2,
              s2 / units::kUg_mps2, s2 / s1);
}
