// Coarse and fine alignment on a static base at 40 deg N with exact increments plus paper-grade
// noise (gyro ARW 1e-4 deg/sqrt(h), accel VRW 1 ug/sqrt(Hz)): errors against the theoretical
// limits (tilt = accel bias / g, heading = -east gyro bias / (W cos L) + tan L * east accel bias / g)
// and the filter's sigma against the Monte Carlo error over 24 seeds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <cstdlib>
#include <random>

#include "common/units.h"
#include "nav/alignment.h"
#include "nav/attitude.h"
#include "truth.h"

using namespace rins;
using namespace rins::nav;
using namespace rins::navtest;
using units::kArcsec_rad;
using units::kDeg_rad;

namespace {
constexpr double kLat = 40.0 * kDeg_rad, kH = 50.0;
constexpr double kT = 0.005;  // 200 Hz cycle (sums of 20 x 4 kHz samples)
constexpr double kCoarseS = 120.0, kFineS = 180.0;

struct AlignResult {
  Vec3 phi_coarse_rad, phi_fine_rad;
  Mat3 P_fine;
  Vec3 bg_est, ba_est;
};

// One coarse + fine alignment. The IMU is static with attitude C_b_n; per 200 Hz cycle the exact
// increments of the constant true rate/specific force (rate * T is exact for a constant rate),
// plus biases and white noise with the cycle's exact variance (ARW^2 T, VRW^2 T).
AlignResult align_once(const Mat3& C_b_n, const Vec3& bg, const Vec3& ba, uint64_t seed,
                       const FineConfig& fc) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const Vec3 w_b = C_b_n.transpose() * es.omega_ie_n_radps;
  const Vec3 f_b = -(C_b_n.transpose() * es.g_n_mps2);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  const double sg = fc.gyro_arw_rad_per_sqrt_s * std::sqrt(kT);
  const double sa = fc.accel_vrw_mps_per_sqrt_s * std::sqrt(kT);
  auto cycle = [&](Vec3* dth, Vec3* dv) {
    *dth = (w_b + bg) * kT + sg * Vec3(N01(rng), N01(rng), N01(rng));
    *dv = (f_b + ba) * kT + sa * Vec3(N01(rng), N01(rng), N01(rng));
  };
  const Quat q_true = quat_from_dcm(C_b_n);
  AlignResult r;
  CoarseAlignment ca;
  ca.reset();
  Vec3 dth, dv;
  const int nc = static_cast<int>(kCoarseS / kT + 0.5);
  for (int i = 0; i < nc; ++i) {
    cycle(&dth, &dv);
    ca.add_cycle(dth, dv, kT);
  }
  Quat q0;
  EXPECT_EQ(ca.solve(kLat, kH, &q0), CoarseStatus::kOk);
  r.phi_coarse_rad = attitude_error_phi(q0, q_true);
  FineAlignment fa;
  fa.set_config(fc);
  fa.start(q0, kLat, kH, kCoarseS);
  const int nf = static_cast<int>(kFineS / kT + 0.5);
  for (int i = 0; i < nf; ++i) {
    cycle(&dth, &dv);
    fa.step(dth, dv, kT);
  }
  r.phi_fine_rad = attitude_error_phi(fa.q_b_n(), q_true);
  r.P_fine = fa.attitude_covariance();
  r.bg_est = fa.gyro_bias_radps();
  r.ba_est = fa.accel_bias_mps2();
  return r;
}

Mat3 random_attitude(std::mt19937_64& rng, double tilt_max_rad) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Euler e;
  e.heading_rad = (u(rng) + 1.0) * units::kPi;
  e.pitch_rad = tilt_max_rad * u(rng);
  e.roll_rad = tilt_max_rad * u(rng);
  return dcm_from_euler(e);
}
}  // namespace

CoarseConfig coarse_cfg(CoarseMethod m) {
  CoarseConfig c;
  c.method = m;
  return c;
}

// Both methods on 5 s of exact still-base increments. The inertial method's second vector is only
// W T / 12 = 3e-5 rad from the first after 5 s, so its rounding floor is 10x the analytic one.
TEST(CoarseAlignment, PerfectSensorsAnyAttitude) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  for (CoarseMethod m : {CoarseMethod::kAnalytic, CoarseMethod::kInertial}) {
    std::mt19937_64 rng(3);
    for (int i = 0; i < 50; ++i) {
      const Mat3 C = random_attitude(rng, 1.5);  // up to +-86 deg tilt
      CoarseAlignment ca;
      ca.set_config(coarse_cfg(m));
      for (int k = 0; k < 1000; ++k) {
        ca.add_cycle(C.transpose() * es.omega_ie_n_radps * kT, -(C.transpose() * es.g_n_mps2) * kT, kT);
      }
      Quat q;
      ASSERT_EQ(ca.solve(kLat, kH, &q), CoarseStatus::kOk);
      EXPECT_LT(attitude_error_phi(q, quat_from_dcm(C)).norm(), m == CoarseMethod::kAnalytic ? 1e-10 : 1e-9) << i;
    }
  }
}

TEST(CoarseAlignment, BiasLimitsAndBadInput) {
  // Level, heading 0 (b = n): tilt phi_E = -ba_N/g, phi_N = ba_E/g; heading phi_U = -bg_E/(W cos L)
  // + tan L * ba_E / g for both methods (gravity, or its integral, as the primary vector).
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const Vec3 bg(0.01 * units::kDph_radps, 0, 0), ba(30 * units::kUg_mps2, -20 * units::kUg_mps2, 0);
  Quat q;
  for (CoarseMethod m : {CoarseMethod::kAnalytic, CoarseMethod::kInertial}) {
    CoarseAlignment ca;
    ca.set_config(coarse_cfg(m));
    for (int k = 0; k < 1000; ++k) ca.add_cycle((es.omega_ie_n_radps + bg) * kT, (-es.g_n_mps2 + ba) * kT, kT);
    ASSERT_EQ(ca.solve(kLat, kH, &q), CoarseStatus::kOk);
    const Vec3 phi = attitude_error_phi(q, Quat::Identity());
    const double g = es.g_mps2, Wc = wgs84::kOmegaIe_radps * std::cos(kLat);
    EXPECT_NEAR(phi.x(), -ba.y() / g, 1e-3 * std::fabs(ba.y() / g));
    EXPECT_NEAR(phi.y(), ba.x() / g, 1e-3 * std::fabs(ba.x() / g));
    const double head_lim = -bg.x() / Wc + std::tan(kLat) * ba.x() / g;
    EXPECT_NEAR(phi.z(), head_lim, 2e-3 * std::fabs(head_lim));
    // Bad input.
    CoarseAlignment empty;
    empty.set_config(coarse_cfg(m));
    EXPECT_EQ(empty.solve(kLat, kH, &q), CoarseStatus::kNoData);
    CoarseAlignment moving;
    moving.set_config(coarse_cfg(m));
    moving.add_cycle(es.omega_ie_n_radps * kT, Vec3(0, 1.0, 9.8) * kT, kT);
    EXPECT_EQ(moving.solve(kLat, kH, &q), CoarseStatus::kBadGravity);
    CoarseAlignment pole;
    pole.set_config(coarse_cfg(m));
    for (int k = 0; k < 1000; ++k)
      pole.add_cycle(Vec3(0, 0, wgs84::kOmegaIe_radps) * kT, Vec3(0, 0, normal_gravity_mps2(kLat, kH)) * kT, kT);
    EXPECT_EQ(pole.solve(kLat, kH, &q), CoarseStatus::kDegenerate);
  }
  CoarseAlignment rotating;  // the analytic method's earth-rate check
  rotating.set_config(coarse_cfg(CoarseMethod::kAnalytic));
  rotating.add_cycle(Vec3(0, 0, 0.01) * kT, -es.g_n_mps2 * kT, kT);
  EXPECT_EQ(rotating.solve(kLat, kH, &q), CoarseStatus::kBadEarthRate);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  rotating.add_cycle(Vec3(nan, 0, 0), Vec3::Zero(), kT);
  rotating.add_cycle(Vec3::Zero(), Vec3::Zero(), -1.0);
  EXPECT_EQ(rotating.rejected(), 2u);
}

// Swaying base (1/0.7/0.5 deg at 5/7/11 s about x/y/z, IMU at the sway centre), perfect sensors, 120 s:
// exact per-cycle rotation vectors of the inertial-frame attitude and Gauss-Legendre integrals of the
// specific force. The analytic method's window means are biased by the sway; the inertial one is not.
TEST(CoarseAlignment, InertialMethodIgnoresSway) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const double W = wgs84::kOmegaIe_radps, g = es.g_mps2;
  const Vec3 u(0.0, std::cos(kLat), std::sin(kLat));
  Euler e0;
  e0.heading_rad = 0.7;
  e0.pitch_rad = 0.01;
  e0.roll_rad = -0.02;
  const Mat3 C0 = dcm_from_euler(e0);
  const double amp[3] = {1.0 * kDeg_rad, 0.7 * kDeg_rad, 0.5 * kDeg_rad}, per[3] = {5.0, 7.0, 11.0};
  auto C_b_n = [&](double t) {
    Vec3 th;
    for (int k = 0; k < 3; ++k) th(k) = amp[k] * std::sin(2.0 * units::kPi * t / per[k] + k);
    return Mat3(C0 * quat_from_rotvec(th).toRotationMatrix());
  };
  auto C_i_b = [&](double t) { return Mat3(Eigen::AngleAxisd(W * t, u).toRotationMatrix() * C_b_n(t)); };
  const double x3 = std::sqrt(0.6), wq[3] = {5.0 / 18, 8.0 / 18, 5.0 / 18};
  for (CoarseMethod m : {CoarseMethod::kAnalytic, CoarseMethod::kInertial}) {
    CoarseAlignment ca;
    ca.set_config(coarse_cfg(m));
    const int nc = static_cast<int>(kCoarseS / kT + 0.5);
    for (int i = 0; i < nc; ++i) {
      const double a = i * kT, b = (i + 1) * kT;
      const Vec3 dth = rotvec_from_quat(Quat(C_i_b(a).transpose() * C_i_b(b)));
      Vec3 dv = Vec3::Zero();
      for (int k = 0; k < 3; ++k) {
        const double t = 0.5 * (a + b) + 0.5 * kT * (k - 1) * x3;
        dv += wq[k] * kT * (C_b_n(t).transpose() * Vec3(0, 0, g));
      }
      ca.add_cycle(dth, dv, kT);
    }
    Quat q;
    ASSERT_EQ(ca.solve(kLat, kH, &q), CoarseStatus::kOk);
    const Vec3 phi = attitude_error_phi(q, quat_from_dcm(C_b_n(nc * kT)));
    if (m == CoarseMethod::kInertial) {
      std::printf("inertial coarse on the swaying base: phi %.4f %.4f %.4f arcsec\n", phi.x() / kArcsec_rad,
                  phi.y() / kArcsec_rad, phi.z() / kArcsec_rad);
      EXPECT_LT(phi.norm(), 0.5 * kArcsec_rad);  // per-cycle rotation term is first order (0.13 here)
    } else {
      std::printf("analytic coarse on the swaying base: phi %.1f %.1f %.1f arcsec\n", phi.x() / kArcsec_rad,
                  phi.y() / kArcsec_rad, phi.z() / kArcsec_rad);
      EXPECT_GT(phi.norm(), 60.0 * kArcsec_rad);
    }
  }
}

TEST(FineAlignment, RejectsBadInput) {
  FineAlignment fa;
  EXPECT_EQ(fa.step(Vec3::Zero(), Vec3::Zero(), kT), FineStatus::kRejected);  // not started
  fa.start(Quat::Identity(), kLat, kH, 0.0);  // start() resets the counters
  EXPECT_EQ(fa.step(Vec3(std::numeric_limits<double>::infinity(), 0, 0), Vec3::Zero(), kT), FineStatus::kRejected);
  EXPECT_EQ(fa.step(Vec3::Zero(), Vec3::Zero(), 0.0), FineStatus::kRejected);
  EXPECT_EQ(fa.rejected(), 2u);
  EXPECT_EQ(fa.elapsed_s(), 0.0);
}

TEST(FineAlignment, KnownBiasesGiveTheTheoreticalLimits) {
  // Level IMU, heading 0 (b = n), known biases; 24 seeds of noise. The mean final error equals the
  // unobservable-bias limit; the scatter is the noise part.
  FineConfig fc;
  const Vec3 bg(0.005 * units::kDph_radps, -0.004 * units::kDph_radps, 0.003 * units::kDph_radps);
  const Vec3 ba(30 * units::kUg_mps2, -20 * units::kUg_mps2, 10 * units::kUg_mps2);
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const double g = es.g_mps2, Wc = wgs84::kOmegaIe_radps * std::cos(kLat);
  const Vec3 lim(-ba.y() / g, ba.x() / g, -bg.x() / Wc + std::tan(kLat) * ba.x() / g);
  const int N = 24;
  Vec3 mean = Vec3::Zero(), m2 = Vec3::Zero();
  for (int s = 0; s < N; ++s) {
    const AlignResult r = align_once(Mat3::Identity(), bg, ba, 1000 + s, fc);
    mean += r.phi_fine_rad / N;
    m2 += r.phi_fine_rad.cwiseProduct(r.phi_fine_rad) / N;
  }
  const Vec3 sd = (m2 - mean.cwiseProduct(mean)).cwiseMax(0.0).cwiseSqrt() * std::sqrt(N / (N - 1.0));
  for (int j = 0; j < 3; ++j) {
    // Limit reached within the noise of the mean (3 sigma) plus 10 % of the limit: the filter, by its
    // priors, assigns a small share of each unobservable combination to the bias state (measured
    // 3-6 %).
    EXPECT_NEAR(mean(j), lim(j), 3.0 * sd(j) / std::sqrt(N) + 0.1 * std::fabs(lim(j))) << j;
  }
  // Noise part: tilt below 1 arcsec (the noisy tilt / accel-bias split through the earth-rate
  // coupling), heading below 20 arcsec (gyrocompass limit ARW / (W cos L sqrt(T)) = 8 arcsec for
  // T = 180 s).
  EXPECT_LT(sd.x(), 1.0 * kArcsec_rad);
  EXPECT_LT(sd.y(), 1.0 * kArcsec_rad);
  EXPECT_LT(sd.z(), 20.0 * kArcsec_rad);
  std::printf("fine alignment, known biases: mean error E/N/U %.4f/%.4f/%.2f arcsec (limits %.4f/%.4f/%.2f), "
              "noise sd %.4f/%.4f/%.2f arcsec\n",
              mean.x() / kArcsec_rad, mean.y() / kArcsec_rad, mean.z() / kArcsec_rad, lim.x() / kArcsec_rad,
              lim.y() / kArcsec_rad, lim.z() / kArcsec_rad, sd.x() / kArcsec_rad, sd.y() / kArcsec_rad,
              sd.z() / kArcsec_rad);
}

TEST(FineAlignment, SigmaConsistentWithErrorOverSeeds) {
  // Biases drawn from the filter's prior, random headings and small tilts, 24 seeds: the normalised
  // squared errors err_j^2 / P_jj average to 1 (chi-square bounds, 24 dof per axis, 72 jointly).
  FineConfig fc;
  std::mt19937_64 rng(99);
  std::normal_distribution<double> N01(0.0, 1.0);
  const int N = std::getenv("NAV_MC_N") ? std::atoi(std::getenv("NAV_MC_N")) : 24;
  Vec3 nees = Vec3::Zero();
  Vec3 sig_mean = Vec3::Zero(), err_rms = Vec3::Zero();
  for (int s = 0; s < N; ++s) {
    const Mat3 C = random_attitude(rng, 1.0 * kDeg_rad);
    const Vec3 bg = fc.gyro_bias_sigma_radps * Vec3(N01(rng), N01(rng), N01(rng));
    const Vec3 ba = fc.accel_bias_sigma_mps2 * Vec3(N01(rng), N01(rng), N01(rng));
    const AlignResult r = align_once(C, bg, ba, 5000 + s, fc);
    for (int j = 0; j < 3; ++j) {
      nees(j) += r.phi_fine_rad(j) * r.phi_fine_rad(j) / r.P_fine(j, j) / N;
      sig_mean(j) += std::sqrt(r.P_fine(j, j)) / N;
      err_rms(j) += r.phi_fine_rad(j) * r.phi_fine_rad(j) / N;
    }
    // Coarse errors are the bias limits (checked in CoarseAlignment.BiasLimitsAndBadInput) plus
    // noise; here just a sanity bound: heading within 0.5 deg, tilt within 1 arcmin.
    EXPECT_LT(std::fabs(r.phi_coarse_rad.z()), 0.5 * kDeg_rad);
    EXPECT_LT(r.phi_coarse_rad.head<2>().norm(), 60.0 * kArcsec_rad);
  }
  err_rms = err_rms.cwiseSqrt();
  for (int j = 0; j < 3; ++j) {
    EXPECT_GT(nees(j), 0.35) << j;  // chi2(24) 0.1 % / 99.9 % quantiles over 24: 0.34 .. 2.13
    EXPECT_LT(nees(j), 2.1) << j;
  }
  const double joint = nees.sum() / 3.0;
  EXPECT_GT(joint, 0.6);  // chi2(72)/72 at 0.1 % / 99.9 %: 0.59 .. 1.52
  EXPECT_LT(joint, 1.5);
  // The heading sigma is dominated by the unobservable east gyro bias: sigma_bg / (W cos L).
  const double head_lim = fc.gyro_bias_sigma_radps / (wgs84::kOmegaIe_radps * std::cos(kLat));
  EXPECT_NEAR(sig_mean.z() / head_lim, 1.0, 0.1);
  std::printf("fine alignment MC (24 seeds): NEES E/N/U %.2f/%.2f/%.2f (joint %.2f); mean sigma %.3f/%.3f/%.1f arcsec, "
              "rms error %.3f/%.3f/%.1f arcsec; heading limit sigma_bg/(W cos L) = %.1f arcsec\n",
              nees.x(), nees.y(), nees.z(), joint, sig_mean.x() / kArcsec_rad, sig_mean.y() / kArcsec_rad,
              sig_mean.z() / kArcsec_rad, err_rms.x() / kArcsec_rad, err_rms.y() / kArcsec_rad,
              err_rms.z() / kArcsec_rad, head_lim / kArcsec_rad);
}

// A degree-level heading error at the start (a coarse result from a bad window): with the initial
// sigma set to match (1 deg, no coarse correlation) the 180 s fine alignment pulls it in to the
// noise level of a start at the true attitude (same data), and the sigma covers the error.
TEST(FineAlignment, ConvergesFromADegreeLevelHeadingError) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  FineConfig fc;
  fc.start_after_coarse = false;
  fc.init_heading_sigma_rad = 1.0 * kDeg_rad;
  fc.init_tilt_sigma_rad = 60.0 * kArcsec_rad;
  fc.gyro_bias_sigma_radps = 1e-4 * units::kDph_radps;  // a calibrated IMU: the noise limit shows
  fc.accel_bias_sigma_mps2 = 1.0 * units::kUg_mps2;
  Euler e0;
  e0.heading_rad = 2.0;
  const Mat3 C = dcm_from_euler(e0);
  const Vec3 w_b = C.transpose() * es.omega_ie_n_radps, f_b = -(C.transpose() * es.g_n_mps2);
  const Quat q_true = quat_from_dcm(C);
  double err[3];
  for (int k = 0; k < 3; ++k) {
    const double dpsi = (k == 0 ? 0.0 : (k == 1 ? 1.0 : -2.0)) * kDeg_rad;
    std::mt19937_64 rng(77);  // the same noise in every start
    std::normal_distribution<double> N01(0.0, 1.0);
    const double sg = fc.gyro_arw_rad_per_sqrt_s * std::sqrt(kT), sa = fc.accel_vrw_mps_per_sqrt_s * std::sqrt(kT);
    FineAlignment fa;
    fa.set_config(fc);
    fa.start(quat_from_rotvec(Vec3(0, 0, dpsi)) * q_true, kLat, kH, 0.0);
    for (int i = 0; i < static_cast<int>(kFineS / kT + 0.5); ++i)
      fa.step(w_b * kT + sg * Vec3(N01(rng), N01(rng), N01(rng)), f_b * kT + sa * Vec3(N01(rng), N01(rng), N01(rng)), kT);
    const Vec3 phi = attitude_error_phi(fa.q_b_n(), q_true);
    const double sig = std::sqrt(fa.attitude_covariance()(2, 2));
    err[k] = phi.z();
    std::printf("fine from %+.0f deg heading error: %.2f arcsec (sigma %.2f)\n", dpsi / kDeg_rad, phi.z() / kArcsec_rad,
                sig / kArcsec_rad);
    EXPECT_LT(std::fabs(phi.z()), 3.0 * sig) << k;
  }
  EXPECT_NEAR(err[1], err[0], 1.0 * kArcsec_rad);  // the small-angle residual is gone after 180 s (0.03 here)
  EXPECT_NEAR(err[2], err[0], 1.0 * kArcsec_rad);
}
