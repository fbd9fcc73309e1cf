// Frame generator: frame fields, FOG delay measured from the frames, encoders with age, PIGA
// counters against truth, determinism, hardware-in-the-loop commands, the generator's saved state and
// the synthesis thread (SynthesisPipeline) against the generator in place.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include "common/fpga_frame.h"
#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/recording.h"
#include "emu/synthesis_pipeline.h"

using namespace rins;
using namespace rins::emu;
using units::kDeg_rad;

namespace {
Scenario ideal_scenario() {
  Scenario s = default_scenario();
  s.noise = Noise{0.0, 0.0, 0.0, 0.0};
  return s;
}
// The path without the alignment phases and with 1 s initial static: stage 0 (O+90) runs 1..6.5 s
// (accelerate 1..2 s, cruise 2..5.5 s, decelerate 5.5..6.5 s).
Scenario fast_path(Scenario s) {
  s.timeline.coarse_alignment_s = 0.0;
  s.timeline.fine_alignment_s = 0.0;
  s.path.initial_static_s = 1.0;
  return s;
}
std::vector<std::uint8_t> file_bytes(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), {});
}
}  // namespace

TEST(Generator, FrameFieldsSequenceAndTime) {
  Scenario s = default_scenario();
  GeneratorOptions o;
  o.duration_s = 20.0;
  FrameGenerator g(s, 1, o);
  EXPECT_EQ(g.total_frames(), 80000u);
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  std::uint64_t n = 0;
  while (g.next(b)) {
    ASSERT_EQ(decode_frame(b, &f), FrameDecode::kOk);
    ASSERT_EQ(f.seq, static_cast<std::uint16_t>(n & 0xFFFF));  // wraps after 65536 frames
    ASSERT_EQ(f.time_us, static_cast<std::uint32_t>((n + 1) * 250));
    ASSERT_EQ(f.fog_status[0] & 1u, 1u);
    ASSERT_EQ(f.flags, 0u);
    ASSERT_LT(f.piga_count[2], 1u << 24);
    ++n;
  }
  EXPECT_EQ(n, 80000u);
  EXPECT_DOUBLE_EQ(g.time_s(), 20.0);
  EXPECT_FALSE(g.next(b));
}

// The FOG output delay measured from the frames: during a constant-rate rotation the cumulative
// output angle lags the cumulative true angle by rate * delay.
double measure_fog_delay_s(double delay_s) {
  Scenario s = fast_path(ideal_scenario());
  s.board.fog_delay_s = delay_s;
  GeneratorOptions o;
  o.duration_s = 5.4;
  FrameGenerator g(s, 1, o);
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  std::int64_t cum_counts = 0;
  double cum_true = 0.0, sum_d = 0.0;
  int n = 0;
  while (g.next(b)) {
    decode_frame(b, &f);
    cum_counts += f.fog_counts[0];
    cum_true += g.last_truth().dtheta_rad.x();
    const double t = g.last_truth().t_s;
    if (t > 2.1 && t < 5.4) {
      const double lag_angle = cum_true - cum_counts * s.board.fog_lsb_rad;
      sum_d += lag_angle / g.last_truth().omega_ib_b_radps.x();
      ++n;
    }
  }
  std::printf("  FOG delay configured %.1f us, measured %.4f us\n", delay_s * 1e6, sum_d / n * 1e6);
  return sum_d / n;
}

TEST(Generator, FogDelayMeasuredFromFramesIs4msWithin1us) {
  const double d = measure_fog_delay_s(0.004);
  EXPECT_NEAR(d, 0.004, 1e-6);
  // Configurable, also a fractional number of samples (1.3 ms = 5.2 samples).
  EXPECT_NEAR(measure_fog_delay_s(0.0013), 0.0013, 1e-6);
  EXPECT_NEAR(measure_fog_delay_s(0.0), 0.0, 1e-6);
}

TEST(Generator, EncodersCarryTheAngleAtTheirAge) {
  Scenario s = fast_path(ideal_scenario());
  GeneratorOptions o;
  o.duration_s = 7.0;  // through stage 0 (O+90, 1..6.5 s)
  FrameGenerator g(s, 1, o);
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  const double lsb = 2.0 * units::kPi / std::ldexp(1.0, 23);
  int checked = 0;
  while (g.next(b)) {
    const double t = g.last_truth().t_s;
    decode_frame(b, &f);
    const double age = f.enc_outer_age_us * 1e-6;
    ASSERT_GE(age, 200e-6 - 1e-9);
    ASSERT_LE(age, 200e-6 + 500e-6 + 1e-9);
    double o_true, i_true;
    g.truth().gimbal_angles(t - age, &o_true, &i_true);
    double wrapped = std::fmod(o_true, 2 * units::kPi);
    if (wrapped < 0) wrapped += 2 * units::kPi;
    const double enc = f.enc_outer * (2.0 * units::kPi / 4294967296.0);
    ASSERT_GE(wrapped - enc, -1e-12) << t;  // floor quantization
    ASSERT_LT(wrapped - enc, lsb) << t;
    ASSERT_EQ(f.enc_inner, 0u);
    ++checked;
  }
  EXPECT_EQ(checked, 28000);
}

TEST(Generator, PigaCountersMatchTrueVelocityIncrementsWithLag) {
  Scenario s = fast_path(ideal_scenario());
  s.truth.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  s.truth.accel_lag_s = 0.3e-3;
  GeneratorOptions o;
  o.duration_s = 8.0;
  FrameGenerator g(s, 1, o);
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  std::uint32_t prev[3];
  bool first = true;
  std::int64_t pulses[3] = {0, 0, 0};
  Vec3 true_sum = Vec3::Zero();
  while (g.next(b)) {
    decode_frame(b, &f);
    const double ta = g.last_truth().t_s - g.sample_period_s();
    if (!first) {
      for (int a = 0; a < 3; ++a) {
        const std::uint32_t d = (f.piga_count[a] - prev[a]) & 0xFFFFFFu;
        pulses[a] += d >= 0x800000u ? static_cast<std::int64_t>(d) - 0x1000000 : d;
      }
      true_sum += g.truth().interval_len(ta - 0.3e-3, g.sample_period_s()).dv_mps;
    }
    first = false;
    for (int a = 0; a < 3; ++a) prev[a] = f.piga_count[a];
  }
  for (int a = 0; a < 3; ++a) EXPECT_LE(std::abs(pulses[a] * 1e-5 - true_sum[a]), 1e-5) << a;
}

TEST(Generator, SameSeedSameBytesOtherSeedDifferent) {
  const Scenario s = fast_path(load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/paper-table2.toml"));
  auto record = [&](std::uint64_t seed, const std::string& path) {
    GeneratorOptions o;
    o.duration_s = 8.0;  // includes the first rotation
    FrameGenerator g(s, seed, o);
    RecordingWriter w(path, make_header(s, seed));
    std::uint8_t b[kFrameBytes];
    while (g.next(b)) w.write(b);
    w.close();
    return file_bytes(path);
  };
  const std::string base = ::testing::TempDir() + "emu_det_" + std::to_string(::getpid());
  const auto a = record(1, base + "_a.rec"), b = record(1, base + "_b.rec"), c = record(2, base + "_c.rec");
  std::remove((base + "_a.rec").c_str());
  std::remove((base + "_b.rec").c_str());
  std::remove((base + "_c.rec").c_str());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
  ASSERT_EQ(a.size(), c.size());
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff += a[i] != c[i];
  EXPECT_GT(diff, a.size() / 10);  // noise differs nearly everywhere
}

// The two lever arms reach the data only as their sum (docs/calibration-model.md section 4): the
// accelerometers sense the specific force of the triad centre, l_outer + l_inner from the rotation
// centre, the gyros sense the rate, which is the same everywhere on the rigid body. Three splits of
// one sum give the same frames, byte for byte, through a rotation with sensor noise on; a sum 1 mm
// different does not. So no estimator can recover the split from these data: only the sum
// (calibration.json derived.lever.total) can be compared with truth. Dyadic values: the sums are exact.
TEST(Generator, LeverArmsReachTheFramesOnlyAsTheirSum) {
  Scenario s = fast_path(load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/paper-table2.toml"));
  auto frames = [&](const Vec3& outer_m, const Vec3& inner_m) {
    s.truth.lever_outer_m = outer_m;
    s.truth.lever_inner_m = inner_m;
    GeneratorOptions o;
    o.duration_s = 8.0;  // the first rotation (O+90, 1..6.5 s) and its ramps
    FrameGenerator g(s, 3, o);
    std::vector<std::uint8_t> all;
    std::uint8_t b[kFrameBytes];
    while (g.next(b)) all.insert(all.end(), b, b + kFrameBytes);
    return all;
  };
  const Vec3 outer(0.03125, -0.015625, 0.0390625), inner(0.00390625, -0.0029296875, 0.00244140625);
  const Vec3 sum = outer + inner;
  const auto a = frames(outer, inner);
  const auto b = frames(sum, Vec3::Zero());
  const auto c = frames(Vec3::Zero(), sum);
  const auto d = frames(outer + Vec3(0.0, 0.0, 0.0009765625), inner);  // sum + ~1 mm along z
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), c.size());
  ASSERT_EQ(a.size(), d.size());
  EXPECT_TRUE(a == b);
  EXPECT_TRUE(a == c);
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff += a[i] != d[i];
  EXPECT_GT(diff, 100u);  // the sum is in the data: 1 mm changes the PIGA counts during the rotation
}

TEST(Generator, HardwareInTheLoopCommandsMoveTheGimbal) {
  Scenario s = ideal_scenario();
  GeneratorOptions o;
  o.motion = MotionSource::kCommands;
  o.duration_s = 20.0;
  FrameGenerator g(s, 1, o);
  std::uint8_t b[kFrameBytes];
  FpgaFrame f;
  for (int k = 0; k < 4000; ++k) g.next(b);  // 1 s static
  EXPECT_THROW(g.truth().command_move(GimbalAxis::kInner, 1.0, 0.3, 0.5), std::logic_error);
  const double end = g.truth().command_move(GimbalAxis::kInner, 90.0 * kDeg_rad, 20.0 * kDeg_rad, 2.0);
  EXPECT_NEAR(end, 7.5, 1e-12);
  std::int64_t cum = 0;
  double cum_true = 0;
  while (g.next(b)) {
    decode_frame(b, &f);
    cum += f.fog_counts[2];
    cum_true += g.last_truth().dtheta_rad.z();
  }
  decode_frame(b, &f);
  EXPECT_EQ(f.enc_inner, 0x40000000u);  // 90 deg
  // Integrated FOG z equals 90 deg plus the earth-rate share (within one pulse after 4 ms).
  EXPECT_NEAR(cum * s.board.fog_lsb_rad, cum_true, 2 * s.board.fog_lsb_rad);
  EXPECT_NEAR(cum_true, 90.0 * kDeg_rad + 19.0 * g.truth().omega_ie_n().z(), 1e-9);
}

TEST(Generator, TruthStreamEqualsGeneratorTruth) {
  Scenario s = fast_path(default_scenario());
  s.truth.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  GeneratorOptions o;
  o.duration_s = 4.0;
  FrameGenerator g(s, 1, o);
  TruthIncrementStream ts(s);
  std::uint8_t b[kFrameBytes];
  TruthSample t;
  while (g.next(b)) {
    ASSERT_TRUE(ts.next(&t));
    ASSERT_EQ(t.index, g.last_truth().index);
    ASSERT_EQ(t.dtheta_rad, g.last_truth().dtheta_rad);
    ASSERT_EQ(t.dv_mps, g.last_truth().dv_mps);
    ASSERT_EQ(t.C_b_n, g.last_truth().C_b_n);
  }
}

TEST(Generator, InPlaceNoiseAndARestoredStateGiveTheSameFrames) {
  const Scenario s = default_scenario();  // all noise terms on
  GeneratorOptions o;
  o.duration_s = 6.0;
  FrameGenerator a(s, 7, o);
  o.noise_threads = false;
  FrameGenerator b(s, 7, o);
  std::uint8_t fa[kFrameBytes], fb[kFrameBytes];
  std::vector<std::array<std::uint8_t, kFrameBytes>> after;
  FrameGenerator::State st;
  for (int k = 0; k < 8000; ++k) {
    if (k == 5003) b.save_state(&st);
    ASSERT_TRUE(a.next(fa));
    ASSERT_TRUE(b.next(fb));
    ASSERT_EQ(0, std::memcmp(fa, fb, kFrameBytes)) << "frame " << k;
    if (k >= 5003) after.push_back({});
    if (k >= 5003) std::memcpy(after.back().data(), fb, kFrameBytes);
  }
  const Vec3 fl_end = b.fog().flicker().value();
  b.restore_state(st);
  EXPECT_EQ(b.frames_done(), 5003u);
  for (std::size_t k = 0; k < after.size(); ++k) {
    ASSERT_TRUE(b.next(fb));
    ASSERT_EQ(0, std::memcmp(after[k].data(), fb, kFrameBytes)) << "frame " << 5003 + k;
  }
  EXPECT_EQ(b.fog().flicker().value(), fl_end);
  EXPECT_THROW(a.save_state(&st), std::logic_error);  // noise on worker threads: no state to save
}

TEST(SynthesisPipeline, CommandsGiveTheFramesOfTheGeneratorInPlace) {
  const Scenario s = default_scenario();
  GeneratorOptions o;
  o.motion = MotionSource::kCommands;
  o.duration_s = 12.0;
  o.fill_truth_state = false;
  FrameGenerator g(s, 3, o);
  SynthesisPipeline p(s, 3, o);
  const double ts = s.sample_period_s();
  struct Cmd {
    std::uint64_t at;  // after this many frames
    GimbalAxis axis;
    double angle_deg, t_start_s;
  };
  // Inside a chunk and right after one, both axes, a queued move, one refused (start in the past).
  const Cmd cmds[] = {{4000, GimbalAxis::kOuter, 90.0, 4000 * ts + 2e-3},
                      {4010, GimbalAxis::kInner, -180.0, 4010 * ts + 2e-3},
                      {4400, GimbalAxis::kOuter, 90.0, 4400 * ts + 2e-3},
                      {12345, GimbalAxis::kInner, 90.0, 12345 * ts - 1e-3},
                      {36000, GimbalAxis::kInner, 90.0, 36000 * ts + 2e-3}};
  std::size_t next_cmd = 0;
  std::uint8_t fg[kFrameBytes], fp[kFrameBytes];
  std::uint64_t n = 0;
  for (;;) {
    if (next_cmd < std::size(cmds) && cmds[next_cmd].at == n) {
      const Cmd& c = cmds[next_cmd++];
      double eg = -1.0, ep = -1.0;
      bool tg = false, tp = false;
      try {
        eg = g.truth().command_move(c.axis, c.angle_deg * kDeg_rad, 20.0 * kDeg_rad, c.t_start_s);
      } catch (const std::logic_error&) {
        tg = true;
      }
      try {
        ep = p.command_move(c.axis, c.angle_deg * kDeg_rad, 20.0 * kDeg_rad, c.t_start_s);
      } catch (const std::logic_error&) {
        tp = true;
      }
      EXPECT_EQ(tg, tp) << "command at " << c.at;
      EXPECT_EQ(eg, ep) << "command at " << c.at;
    }
    const bool mg = g.next(fg), mp = p.next(fp);
    ASSERT_EQ(mg, mp) << "frame " << n;
    if (!mg) break;
    ASSERT_EQ(0, std::memcmp(fg, fp, kFrameBytes)) << "frame " << n;
    ASSERT_EQ(g.fog().flicker().value(), p.fog_flicker()) << "frame " << n;
    ASSERT_EQ(g.piga().flicker().value(), p.piga_flicker()) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, g.total_frames());
  EXPECT_EQ(next_cmd, std::size(cmds));
  EXPECT_EQ(p.truth().moves().size(), g.truth().moves().size());
  EXPECT_EQ(p.truth().C_b_n(11.0), g.truth().C_b_n(11.0));
  EXPECT_FALSE(p.next(fp));
}
