// Long runs (label slow): 30-min increment sums against exact attitude/velocity, 1-h pulse sums
// against the true integrals, Allan deviations of the generated FOG and PIGA noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "common/fpga_frame.h"
#include "common/units.h"
#include "emu/frame_generator.h"

using namespace rins;
using namespace rins::emu;
using units::kDeg_rad;

namespace {

struct Kahan3 {
  Vec3 s = Vec3::Zero(), c = Vec3::Zero();
  void add(const Vec3& x) {
    const Vec3 y = x - c;
    const Vec3 t = s + y;
    c = (t - s) - y;
    s = t;
  }
};

Mat3 expm_skew(const Vec3& phi) {  // exp([phi x]) (Rodrigues)
  const double a = phi.norm();
  if (a < 1e-300) return Mat3::Identity();
  const Mat3 K = skew(phi / a);
  return Mat3::Identity() + std::sin(a) * K + (1.0 - std::cos(a)) * K * K;
}

Vec3 rot_error(const Mat3& A, const Mat3& B) {  // small rotation from B to A
  const Mat3 E = A * B.transpose();
  return 0.5 * Vec3(E(2, 1) - E(1, 2), E(0, 2) - E(2, 0), E(1, 0) - E(0, 1));
}

Scenario path_only_with_levers() {
  Scenario s = default_scenario();
  s.timeline.coarse_alignment_s = 0.0;
  s.timeline.fine_alignment_s = 0.0;  // the path starts at t = 0, 1800 s
  s.truth.lever_outer_m = Vec3(0.030, -0.020, 0.040);
  s.truth.lever_inner_m = Vec3(0.004, -0.003, 0.0025);
  s.noise = Noise{0, 0, 0, 0};
  return s;
}

// Overlapping Allan variance of a rate whose running integral is sampled every tau0 (cum[k]).
double allan_var(const std::vector<double>& cum, double tau0, int m) {
  const double tau = m * tau0;
  double s = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k + 2 * m < cum.size(); ++k) {
    const double d = cum[k + 2 * m] - 2 * cum[k + m] + cum[k];
    s += d * d;
    ++n;
  }
  return s / (2.0 * tau * tau * static_cast<double>(n));
}

}  // namespace

TEST(Long, StaticThirtyMinuteSumsEqualEarthRateAndGravity) {
  Scenario s = path_only_with_levers();
  TruthModel t(s, MotionSource::kCommands);  // no commands: static for ever
  const double Ts = s.sample_period_s();
  const long N = 1800L * 4000L;
  Kahan3 th, dv;
  for (long n = 0; n < N; ++n) {
    const Increment inc = t.interval_len(n * Ts, Ts);
    th.add(inc.dtheta_rad);
    dv.add(inc.dv_mps);
  }
  const Vec3 w_b = t.omega_ie_n();  // b = n at zero angles
  EXPECT_LT((th.s - w_b * 1800.0).norm(), 1e-11);
  EXPECT_LT((dv.s - Vec3(0, 0, t.gravity_mps2()) * 1800.0).norm(), 1e-9);
}

// The Table 1 path with lever arms: integrating the increments reproduces the exact inertial attitude
// C_b_i(T) = exp([w_ie_n x] T) C_b_n(T), and the transformed velocity increments reproduce
// int C_b_n f_b dt = (0, 0, g) T + 2 w_ie_n x (p(T) - p(0)) (base at rest at both ends).
TEST(Long, ThirtyMinutePathSumsConsistentWithExactAttitudeAndVelocity) {
  const Scenario s = path_only_with_levers();
  const TruthModel t(s);
  const double Ts = s.sample_period_s();
  const double T = 1700.0;  // parked after stage 17 (X E, Y D, Z N)
  const long N = static_cast<long>(T * 4000.0 + 0.5);
  Mat3 C_b_i = t.C_b_n(0.0);
  Kahan3 vn;
  Vec3 dth_prev = Vec3::Zero(), dv_prev = Vec3::Zero(), dnb_prev = Vec3::Zero();
  for (long n = 0; n < N; ++n) {
    const double ta = n * Ts;
    const Increment inc = t.interval_len(ta, Ts);
    const Vec3& dth = inc.dtheta_rad;
    // Attitude w.r.t. inertial space: rotation vector with the two-sample coning correction.
    const Vec3 phi = dth + dth_prev.cross(dth) / 12.0;
    C_b_i = C_b_i * expm_skew(phi);
    // Velocity in n: rotation (to second order) and two-sample sculling corrections, n-relative rate.
    const Mat3 C0 = t.C_b_n(ta);
    const Vec3 dnb = dth - C0.transpose() * t.omega_ie_n() * Ts;
    const Vec3& dv = inc.dv_mps;
    const Vec3 dvr = dv + 0.5 * dnb.cross(dv) + dnb.cross(dnb.cross(dv)) / 6.0 +
                     (dnb_prev.cross(dv) + dv_prev.cross(dnb)) / 12.0;
    vn.add(C0 * dvr);
    dth_prev = dth;
    dv_prev = dv;
    dnb_prev = dnb;
  }
  const Mat3 C_true = expm_skew(t.omega_ie_n() * T) * t.C_b_n(T);
  EXPECT_LT(rot_error(C_b_i, C_true).norm(), 1e-8);
  const Vec3 rb = t.lever_total_b_m();
  const Vec3 dp = t.C_b_n(T) * rb - t.C_b_n(0.0) * rb;
  const Vec3 expect = Vec3(0, 0, t.gravity_mps2()) * T + 2.0 * t.omega_ie_n().cross(dp);
  EXPECT_LT((vn.s - expect).norm(), 1e-7) << (vn.s - expect).transpose();
  // The lever-arm Coriolis term is resolved (it is 1e-5 m/s here).
  EXPECT_GT((2.0 * t.omega_ie_n().cross(dp)).norm(), 5e-6);
}

// Pulse outputs over one hour (the Table 1 path after a long static phase, lever arms, accel lag,
// no noise, no errors): sum of FOG counts and of unwrapped PIGA counter differences times the pulse
// weight equal the true integrals within one pulse.
TEST(Long, OneHourPulseSumsEqualTrueIntegralsWithinOnePulse) {
  Scenario s = path_only_with_levers();
  s.timeline.coarse_alignment_s = 120.0;
  s.timeline.fine_alignment_s = 180.0;
  s.path.initial_static_s = 1680.0;  // 300 + 1680 + 18 * 90 = 3600 s
  s.truth.accel_lag_s = 0.3e-3;
  ASSERT_DOUBLE_EQ(s.total_duration_s(), 3600.0);
  GeneratorOptions o;
  o.fill_truth_state = false;
  FrameGenerator g(s, 1, o);
  const double Ts = g.sample_period_s();
  const std::uint32_t mask = (1u << 24) - 1u;
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  std::int64_t fog[3] = {0, 0, 0}, piga[3] = {0, 0, 0};
  std::uint32_t prev[3] = {0, 0, 0};
  Kahan3 th_true, dv_true;
  std::vector<Vec3> th_hist;  // true increments, for the 16-sample FOG delay
  const std::size_t D = 16;
  bool first = true;
  Kahan3 th_true_delayed;
  while (g.next(b)) {
    ASSERT_EQ(decode_frame(b, &f), FrameDecode::kOk);
    for (int a = 0; a < 3; ++a) fog[a] += f.fog_counts[a];
    th_hist.push_back(g.last_truth().dtheta_rad);
    const std::size_t n = th_hist.size() - 1;
    // FOG output n refers to the true sample n - 16 (for n < 16: the static samples before t = 0).
    th_true_delayed.add(n >= D ? th_hist[n - D] : th_hist[0]);
    if (!first) {
      for (int a = 0; a < 3; ++a) {
        const std::uint32_t d = (f.piga_count[a] - prev[a]) & mask;
        piga[a] += d >= (1u << 23) ? static_cast<std::int64_t>(d) - (1 << 24) : static_cast<std::int64_t>(d);
      }
      dv_true.add(g.truth().interval_len(static_cast<double>(n) * Ts - s.truth.accel_lag_s, Ts).dv_mps);
    }
    first = false;
    for (int a = 0; a < 3; ++a) prev[a] = f.piga_count[a];
  }
  EXPECT_EQ(th_hist.size(), 14400000u);
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(std::abs(fog[a] * s.board.fog_lsb_rad - th_true_delayed.s[a]), s.board.fog_lsb_rad) << a;
    EXPECT_LE(std::abs(piga[a] * s.board.piga_lsb_mps - dv_true.s[a]), s.board.piga_lsb_mps) << a;
  }
  EXPECT_GT(dv_true.s.norm(), 1e4);  // > 1e9 pulses: the 24-bit counters wrapped > 60 times
}

namespace {
// Runs a FOG or PIGA triad with zero true input; returns the running integral of each axis every
// 20 samples (5 ms), in SI (rad or m/s).
std::vector<std::vector<double>> run_noise(const Scenario& s, bool fog, double T_s) {
  const long N = static_cast<long>(T_s * s.board.frame_rate_hz);
  std::vector<std::vector<double>> cum(3);
  for (auto& c : cum) c.reserve(N / 20 + 1);
  FogTriad ft(s, s.seed);
  PigaTriad pt(s, s.seed);
  ft.prime(Vec3::Zero());
  std::int64_t acc[3] = {0, 0, 0};
  for (long k = 0; k < N; ++k) {
    if (fog) {
      std::int32_t c[3];
      ft.step(Vec3::Zero(), c);
      for (int a = 0; a < 3; ++a) acc[a] += c[a];
    } else {
      std::uint32_t c[3];
      pt.step(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), c);
      for (int a = 0; a < 3; ++a) acc[a] += pt.last_pulses()[a];
    }
    if ((k + 1) % 20 == 0) {
      fog ? ft.step_bias() : pt.step_bias();
      const double lsb = fog ? s.board.fog_lsb_rad : s.board.piga_lsb_mps;
      for (int a = 0; a < 3; ++a) cum[a].push_back(acc[a] * lsb);
    }
  }
  return cum;
}
double allan_dev_3axes(const std::vector<std::vector<double>>& cum, double tau_s) {
  const int m = static_cast<int>(tau_s / 0.005 + 0.5);
  double v = 0;
  for (const auto& c : cum) v += allan_var(c, 0.005, m);
  const double d = std::sqrt(v / 3.0);
  std::printf("  allan tau %7.2f s: %.6e\n", tau_s, d);  // figures for the closing note
  return d;
}
}  // namespace

TEST(Long, FogAllanDeviationMatchesArw) {
  Scenario s = default_scenario();
  s.noise = Noise{1.0e-4, 0.0, 0.0, 0.0};  // paper-grade ARW, deg/sqrt(h)
  const auto cum = run_noise(s, true, 2000.0);
  const double N = 1.0e-4 * units::kDpsh_radps;  // rad/sqrt(s)
  for (double tau : {0.5, 1.0, 2.0, 5.0}) {
    const double q = s.board.fog_lsb_rad / (2.0 * tau);  // quantization (carried remainder)
    const double model = std::sqrt(N * N / tau + q * q);
    const double meas = allan_dev_3axes(cum, tau);
    EXPECT_NEAR(meas / model, 1.0, 0.10) << "tau " << tau;
    EXPECT_NEAR(meas * std::sqrt(tau) / N, 1.0, 0.10) << "ARW from tau " << tau;
  }
}

TEST(Long, FogAllanDeviationMatchesBiasInstability) {
  Scenario s = default_scenario();
  const double B = 0.02;  // deg/h, large against the ARW so the floor shows within 8000 s
  s.noise = Noise{1.0e-4, B, 0.0, 0.0};
  const auto cum = run_noise(s, true, 8000.0);
  const FlickerBias3 fl(B * units::kDph_radps, 0.005, Rng(1));
  const double N = 1.0e-4 * units::kDpsh_radps;
  for (double tau : {10.0, 30.0, 100.0}) {
    const double model = std::sqrt(fl.allan_var(tau) + N * N / tau);
    EXPECT_NEAR(allan_dev_3axes(cum, tau) / model, 1.0, 0.10) << "tau " << tau;
  }
  // The flicker floor: 0.664 B.
  EXPECT_NEAR(allan_dev_3axes(cum, 100.0) / (0.6643 * B * units::kDph_radps), 1.0, 0.10);
}

TEST(Long, PigaAllanDeviationMatchesVrw) {
  Scenario s = default_scenario();
  s.noise = Noise{0.0, 0.0, 2.0, 0.0};  // ug/sqrt(Hz)
  const auto cum = run_noise(s, false, 2000.0);
  const double V = 2.0 * units::kUgpsHz_mps2;
  for (double tau : {1.0, 2.0, 5.0}) {
    const double q = s.board.piga_lsb_mps / (2.0 * tau);
    const double model = std::sqrt(V * V / tau + q * q);
    EXPECT_NEAR(allan_dev_3axes(cum, tau) / model, 1.0, 0.10) << "tau " << tau;
  }
  EXPECT_NEAR(allan_dev_3axes(cum, 5.0) * std::sqrt(5.0) / V, 1.0, 0.10);
}

TEST(Long, PigaAllanDeviationMatchesBiasInstability) {
  Scenario s = default_scenario();
  const double B = 5.0;  // ug
  s.noise = Noise{0.0, 0.0, 2.0, B};
  const auto cum = run_noise(s, false, 8000.0);
  const FlickerBias3 fl(B * units::kUg_mps2, 0.005, Rng(1));
  const double V = 2.0 * units::kUgpsHz_mps2;
  for (double tau : {10.0, 30.0, 100.0}) {
    const double model = std::sqrt(fl.allan_var(tau) + V * V / tau);
    EXPECT_NEAR(allan_dev_3axes(cum, tau) / model, 1.0, 0.10) << "tau " << tau;
  }
  EXPECT_NEAR(allan_dev_3axes(cum, 100.0) / (0.6643 * B * units::kUg_mps2), 1.0, 0.10);
}
