// Sensor models: RNG, the FOG delay filter, FOG/PIGA error models through the pulse outputs,
// counter wrap-around, encoders.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>

#include "common/units.h"
#include "emu/sensors.h"

using namespace rins;
using namespace rins::emu;

namespace {
Scenario quiet_scenario() {
  Scenario s = default_scenario();
  s.noise = Noise{0.0, 0.0, 0.0, 0.0};
  return s;
}
std::complex<double> freq_response(const std::vector<double>& h, double f_per_sample) {
  std::complex<double> H = 0;
  for (std::size_t j = 0; j < h.size(); ++j)
    H += h[j] * std::exp(std::complex<double>(0, -2.0 * units::kPi * f_per_sample * static_cast<double>(j)));
  return H;
}
}  // namespace

TEST(Sensors, RngIsDeterministicAndNormal) {
  Rng a(42, 1), b(42, 1), c(42, 2), d(43, 1);
  int same_c = 0, same_d = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    same_c += x == c.next_u64();
    same_d += x == d.next_u64();
  }
  EXPECT_EQ(same_c, 0);
  EXPECT_EQ(same_d, 0);
  const int N = 1000000;
  double s1 = 0, s2 = 0, s4 = 0;
  Rng r(7);
  for (int i = 0; i < N; ++i) {
    const double x = r.normal();
    s1 += x;
    s2 += x * x;
    s4 += x * x * x * x;
  }
  EXPECT_NEAR(s1 / N, 0.0, 5.0 / std::sqrt(N));
  EXPECT_NEAR(s2 / N, 1.0, 5.0 * std::sqrt(2.0 / N));
  EXPECT_NEAR(s4 / N, 3.0, 5.0 * std::sqrt(96.0 / N));  // Gaussian kurtosis
}

// normal_fill(n) is n calls of normal(): the same values (compared bit for bit) and the same state
// after (the spare value, the next draws), for odd and even n, from a state with a spare or not.
TEST(Sensors, NormalFillEqualsSequentialNormals) {
  Rng a(5, 3), b(5, 3);
  std::vector<double> x(1001), y(1001);
  for (std::size_t n : {1u, 2u, 3u, 7u, 31u, 32u, 33u, 96u, 97u, 1001u, 0u, 5u}) {
    for (std::size_t i = 0; i < n; ++i) x[i] = a.normal();
    b.normal_fill(y.data(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(std::memcmp(&x[i], &y[i], sizeof(double)), 0) << "n " << n << " i " << i;
    const double p = a.normal(), q = b.normal();  // the spare, or the next pair's first
    ASSERT_EQ(std::memcmp(&p, &q, sizeof p), 0) << "n " << n;
  }
  EXPECT_EQ(a.next_u64(), b.next_u64());
}

// The in-place white noise restored from a saved state goes on with the values that followed it,
// saved inside a batch, at its end and before the first.
TEST(Sensors, WhiteNoiseStateRestoresTheSequence) {
  const std::size_t B = WhiteNoise::kBatch;
  for (std::size_t skip : {std::size_t{0}, std::size_t{1}, B - 1, B, B + 1, 2 * B, 2 * B + 7}) {
    WhiteNoise w(Rng(9, 1), false), ref(Rng(9, 1), false);
    for (std::size_t i = 0; i < skip; ++i) w.next();
    const WhiteNoise::State st = w.state();
    std::vector<double> first(300), again(300), seq(skip + 300);
    for (double& v : first) v = w.next();
    w.set_state(st);
    for (double& v : again) v = w.next();
    for (double& v : seq) v = ref.next();
    ASSERT_EQ(std::memcmp(first.data(), again.data(), 300 * sizeof(double)), 0) << "skip " << skip;
    ASSERT_EQ(std::memcmp(first.data(), seq.data() + skip, 300 * sizeof(double)), 0) << "skip " << skip;
  }
}

TEST(Sensors, DelayFilterIsALowPassWithExactGroupDelay) {
  // Default: 4 ms at 4 kHz = 16 samples, 33 taps, linear phase.
  const DelayFir f(16.0, 200.0 / 4000.0);
  const auto& h = f.taps();
  ASSERT_EQ(h.size(), 33u);
  double sum = 0;
  for (double x : h) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-14);
  EXPECT_NEAR(f.group_delay_samples(), 16.0, 1e-12);
  for (std::size_t j = 0; j < h.size(); ++j) EXPECT_NEAR(h[j], h[32 - j], 1e-15);
  // Pass band flat, stop band attenuated: a real low-pass, not a pure delay line.
  EXPECT_NEAR(std::abs(freq_response(h, 10.0 / 4000.0)), 1.0, 2e-3);
  EXPECT_LT(std::abs(freq_response(h, 1000.0 / 4000.0)), 0.01);
  EXPECT_LT(std::abs(freq_response(h, 0.5)), 0.01);
  // Phase delay at 20 Hz equals 16 samples (linear phase).
  const auto H = freq_response(h, 20.0 / 4000.0);
  EXPECT_NEAR(-std::arg(H) / (2 * units::kPi * 20.0 / 4000.0), 16.0, 1e-9);
  // Fractional delay (5.2 samples): DC-exact group delay, ramp delayed exactly.
  const DelayFir g(5.2, 0.05);
  EXPECT_NEAR(g.group_delay_samples(), 5.2, 1e-12);
  double y = 0;
  const int k = 100;
  for (std::size_t j = 0; j < g.taps().size(); ++j) y += g.taps()[j] * (0.37 * (k - static_cast<int>(j)) + 2.0);
  EXPECT_NEAR(y, 0.37 * (k - 5.2) + 2.0, 1e-12);
}

TEST(Sensors, FogAppliesLowerTriangularErrorsAndPulseWeight) {
  Scenario s = quiet_scenario();
  s.truth.S_g << 600e-6, 99.0, 99.0,  // upper triangle does not exist: must be ignored
      2e-4, -300e-6, 99.0,
      -1e-4, 3e-4, 500e-6;
  s.truth.b_g_radps = Vec3(0.01, -0.02, 0.03) * units::kDph_radps;
  FogTriad fog(s, 1);
  const Vec3 dth(1.1e-5, -2.3e-5, 8.7e-5);
  fog.prime(dth);
  const int N = 40000;
  std::int64_t sum[3] = {0, 0, 0};
  for (int k = 0; k < N; ++k) {
    std::int32_t c[3];
    fog.step(dth, c);
    for (int a = 0; a < 3; ++a) sum[a] += c[a];
  }
  Mat3 M = Mat3::Identity();
  M << 1 + 600e-6, 0, 0, 2e-4, 1 - 300e-6, 0, -1e-4, 3e-4, 1 + 500e-6;
  const Vec3 expect = N * (M * dth + s.truth.b_g_radps * s.sample_period_s());
  for (int a = 0; a < 3; ++a) EXPECT_LE(std::abs(sum[a] * s.board.fog_lsb_rad - expect[a]), s.board.fog_lsb_rad) << a;
}

TEST(Sensors, PigaAppliesFullErrorModelAndCountersWrap) {
  Scenario s = quiet_scenario();
  s.board.piga_counter_bits = 10;  // wraps every ~4.5 samples at 9.1 m/s^2 (227 pulses per sample < 512)
  s.truth.S_a << 126e-6, 5e-4, -2e-4, 1e-4, 158e-6, 3e-4, -4e-4, 2e-4, 646e-6;
  s.truth.b_a_mps2 = Vec3(423.71, -808.47, 687.36) * units::kUg_mps2;
  s.truth.K2_mps2 = Vec3(20, 15, 25) * units::kUg_mps2;
  s.truth.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112);
  PigaTriad p(s, 3);
  const double Ts = s.sample_period_s();
  const Vec3 f(1.2, -3.4, 9.1);  // m/s^2
  const Vec3 dv = f * Ts, f2 = f.cwiseProduct(f) * Ts, dth(0.1 * Ts, -0.2 * Ts, 0.35 * Ts);
  const int N = 20000;
  std::uint32_t prev[3], cur[3];
  p.step(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), prev);
  std::int64_t sum[3] = {0, 0, 0}, psum[3] = {0, 0, 0};
  for (int k = 0; k < N; ++k) {
    p.step(dv, f2, dth, cur);
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(cur[a], 1023u);
      // Firmware-style difference of a 10-bit up/down counter (sign-extended modulo 1024).
      const std::uint32_t d = (cur[a] - prev[a]) & 0x3FFu;
      sum[a] += d >= 512u ? static_cast<std::int64_t>(d) - 1024 : static_cast<std::int64_t>(d);
      psum[a] += p.last_pulses()[a];
      prev[a] = cur[a];
    }
  }
  const Vec3 per = (Mat3::Identity() + s.truth.S_a) * dv + s.truth.b_a_mps2 * Ts +
                   s.truth.K2_mps2.cwiseProduct(f2) / (units::kG0_mps2 * units::kG0_mps2) +
                   s.truth.Kw_mps2_per_radps.cwiseProduct(dth);
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(sum[a], psum[a]);
    EXPECT_LE(std::abs(sum[a] * s.board.piga_lsb_mps - N * per[a]), s.board.piga_lsb_mps) << a;
  }
  // The Kw term alone is 0.35 * 3.112 * 5 s = 5.4 m/s here: the check above resolves it.
  EXPECT_GT(std::abs(N * s.truth.Kw_mps2_per_radps.z() * dth.z()), 1.0);
}

TEST(Sensors, EncoderQuantizationAndLatency) {
  EncoderModel e;
  e.bits = 23;
  EXPECT_EQ(e.quantize(0.0), 0u);
  EXPECT_EQ(e.quantize(units::kPi), 0x80000000u);
  EXPECT_EQ(e.quantize(-0.5 * units::kPi), 0xC0000000u);
  EXPECT_EQ(e.quantize(2.5 * units::kPi), 0x40000000u);
  const double lsb = 2 * units::kPi / (1 << 23);
  EXPECT_EQ(e.quantize(0.999 * lsb), 0u);                 // floor
  EXPECT_EQ(e.quantize(1.001 * lsb), 1u << 9);            // one count = 2^9 register LSB
  EXPECT_EQ(e.quantize(1.3) & 0x1FFu, 0u);
  e.bits = 32;
  EXPECT_EQ(e.quantize(2 * units::kPi - 1e-12), 0xFFFFFFFFu);
  e.rate_hz = 2000.0;
  e.latency_s = 200e-6;
  EXPECT_NEAR(e.visible_sample_time(1.00025), 1.0, 1e-12);
  EXPECT_NEAR(e.visible_sample_time(1.0002), 1.0, 1e-12);
  EXPECT_NEAR(e.visible_sample_time(1.00019), 0.9995, 1e-12);
}

TEST(Sensors, FlickerModelHasTheConfiguredAllanFloor) {
  // Analytic Allan deviation of the Gauss-Markov sum is 0.664 B, flat within 10 % over 3..1000 s.
  const double B = 1.0;
  const FlickerBias3 f(B, 0.005, Rng(1));
  const double floor = B * std::sqrt(2.0 * std::log(2.0) / units::kPi);
  EXPECT_NEAR(std::sqrt(f.allan_var(100.0)), floor, 1e-12);
  for (double tau : {3.0, 10.0, 30.0, 300.0, 1000.0}) EXPECT_NEAR(std::sqrt(f.allan_var(tau)) / floor, 1.0, 0.10) << tau;
}
