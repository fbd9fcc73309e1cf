// firmware/app on the emulated board: frames -> firmware -> navigation equals the navigation core fed
// with the exact increments (within pulse quantization); loop accounting and forced overruns; the
// mode machine with a calibration plug-in and the parameter store; base attitude; compensation.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "../io/synth_frames.h"
#include "app/firmware.h"
#include "nav_config.h"
#include "common/units.h"
#include "hal_emu/emu_board.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;
using test::SynthConfig;
using test::SynthFrames;

namespace {

constexpr double kLat = 0.4921;  // 28.2 deg
constexpr double kLon = 1.972;
constexpr double kH = 50.0;
constexpr double kTs = 250e-6;

// A moving IMU: body rates (coning-like sinusoids + a steady 5 deg/s yaw) and specific force
// (gravity plus sinusoids). Physically arbitrary, exactly known: both paths get the same increments.
void moving_imu(std::int64_t n, Vec3* dth, Vec3* dv) {
  const double t0 = static_cast<double>(n) * kTs, t1 = t0 + kTs;
  auto I_sin = [&](double A, double w) { return A / w * (std::cos(w * t0) - std::cos(w * t1)); };
  auto I_cos = [&](double A, double w) { return A / w * (std::sin(w * t1) - std::sin(w * t0)); };
  *dth = Vec3(I_sin(0.02, 6.0), I_cos(0.02, 6.0) - 0.02 / 6.0 * 0.0, 5.0 * units::kDeg_rad * kTs + I_sin(0.01, 2.0));
  *dv = Vec3(I_sin(0.3, 3.0), I_cos(0.2, 1.5), 9.79 * kTs + I_sin(0.1, 5.0));
}

app::FirmwareConfig nav_config(const SynthConfig& sc) { return test::nav_config(sc, kLat, kLon, kH); }

struct Rig {
  SynthConfig sc;
  std::unique_ptr<SynthFrames> src;
  hal_emu::EmuBoard board;
  std::unique_ptr<app::Firmware> fw;
  Rig(SynthFrames::IncFn inc, const app::FirmwareConfig* cfg_in = nullptr, SynthFrames::EncFn enc = nullptr,
      app::CalibrationPlugin* plugin = nullptr, hal_emu::BoardConfig bc = hal_emu::BoardConfig())
      : board(bc) {
    src = std::make_unique<SynthFrames>(sc, inc, enc);
    board.set_frame_source(src.get());
    const app::FirmwareConfig cfg = cfg_in ? *cfg_in : nav_config(sc);
    fw = std::make_unique<app::Firmware>(board.hal(), cfg, plugin);
  }
  void run_s(double seconds) {
    board.stop_at(static_cast<std::uint64_t>(seconds * 1e9));
    board.start();
    EXPECT_TRUE(fw->boot());
    fw->run();
  }
};

// Reference: the navigation core fed with the exact increments from the firmware's start time to its
// end time.
nav::NavState reference(const Rig& r, const nav::StrapdownConfig& scfg, const nav::NavState& init) {
  nav::Strapdown ref(scfg);
  const double t0 = r.fw->nav_start_time_s();
  const double t1 = r.fw->strapdown().time_s();
  ref.init(init, t0);
  std::int64_t n = std::llround(t0 / kTs);
  const std::int64_t n_end = std::llround(t1 / kTs);
  Vec3 th[20], dv[20];
  while (n + 20 <= n_end) {
    for (int i = 0; i < 20; ++i) r.src->exact(n + i, &th[i], &dv[i]);
    ref.update(th, dv, 20, kTs);
    n += 20;
  }
  EXPECT_NEAR(ref.time_s(), t1, 1e-9);
  return ref.state();
}

void expect_within_quantization(const nav::NavState& fw, const nav::NavState& ref, const SynthConfig& sc,
                                double duration_s, double rotation_rad) {
  // Attitude: the carried FOG remainder is < 0.5 LSB per axis at any time; the rotation couples the
  // residual of earlier samples at most by the rotation angle (first order).
  const Vec3 phi = nav::attitude_error_phi(fw.q_b_n, ref.q_b_n);
  EXPECT_LT(phi.norm(), 0.5 * std::sqrt(3.0) * sc.fog_lsb_rad * (2.0 + rotation_rad)) << phi.transpose();
  // Velocity: the carried PIGA remainder (< 0.5 LSB per axis) rotated into n, plus the attitude error
  // times the integrated specific force.
  const double dv_bound = 0.5 * std::sqrt(3.0) * sc.piga_lsb_mps * (2.0 + rotation_rad) + phi.norm() * 9.8 * duration_s;
  EXPECT_LT((fw.v_n_mps - ref.v_n_mps).norm(), dv_bound);
  const double R = 6.4e6;
  EXPECT_LT(std::fabs(fw.lat_rad - ref.lat_rad) * R, dv_bound * duration_s);
  EXPECT_LT(std::fabs(fw.lon_rad - ref.lon_rad) * R, dv_bound * duration_s);
  // And the comparison is not vacuous: the state moved far beyond the bound.
  EXPECT_GT((ref.v_n_mps).norm(), 1000.0 * dv_bound);
}

}  // namespace

TEST(Firmware, FramesToNavigationEqualsExactIncrementsWithinQuantization) {
  Rig r(moving_imu);
  const double T = 20.0;
  r.run_s(T + 0.01);
  const app::LoopCounters& c = r.fw->counters();
  EXPECT_GE(c.isr_runs, 2000u);
  EXPECT_EQ(c.overrun_late + c.overrun_long, 0u);
  EXPECT_EQ(c.priming_cycles, 1u);
  EXPECT_EQ(r.fw->reader().counters().missing, 0u);
  EXPECT_EQ(r.fw->strapdown().rejected_cycles(), 0u);
  const app::FirmwareConfig cfg = nav_config(r.sc);
  const nav::NavState ref = reference(r, cfg.strapdown, cfg.initial_state);
  expect_within_quantization(r.fw->strapdown().state(), ref, r.sc, T, 5.0 * units::kDeg_rad * T + 0.1);
  // Output records: one per 20 cycles, in navigation mode, no flags after the priming cycle.
  app::NavRecord rec;
  int n = 0, flagged = 0;
  while (r.fw->pop_output(&rec)) {
    ++n;
    EXPECT_EQ(rec.mode, app::Mode::kNavigation);
    if (n > 1 && rec.flags != 0) ++flagged;
  }
  EXPECT_GE(n, 199);
  EXPECT_EQ(flagged, 0);
}

TEST(Firmware, ForcedSlowCycleIsAnOverrunAndNavigationLosesNothing) {
  Rig r(moving_imu);
  r.board.faults().isr_stall_ns[400] = 6'000'000;   // ISR 400 takes > 6 ms (budget 4 ms)
  r.board.faults().isr_stall_ns[900] = 10'500'000;  // ISR 900 spans two more edges: one is lost
  // (62 frames in the 64-frame FIFO: nothing overflows; 12 ms would overflow it, see io tests)
  r.run_s(8.0);
  const app::LoopCounters& c = r.fw->counters();
  EXPECT_EQ(c.overrun_long, 2u);
  EXPECT_EQ(c.overrun_late, 1u);   // the entry after the 10.5 ms ISR comes > 7.5 ms after the last
  EXPECT_GE(c.catchup_cycles, 1u); // the backlog of two cycles was processed in one ISR
  EXPECT_EQ(r.board.counters().edges_lost_pending, 1u);
  EXPECT_GE(c.isr_cycles_max, static_cast<std::uint32_t>(0.0105 * 456e6));
  EXPECT_EQ(r.fw->reader().counters().missing, 0u);
  // Every cycle was processed: navigation equals the reference.
  const app::FirmwareConfig cfg = nav_config(r.sc);
  const nav::NavState ref = reference(r, cfg.strapdown, cfg.initial_state);
  expect_within_quantization(r.fw->strapdown().state(), ref, r.sc, 8.0, 5.0 * units::kDeg_rad * 8.0 + 0.1);
  bool overrun_flag = false;
  app::NavRecord rec;
  while (r.fw->pop_output(&rec)) overrun_flag = overrun_flag || (rec.flags & app::kOutOverrun);
  EXPECT_TRUE(overrun_flag);
}

TEST(Firmware, DroppedFramesAreBridgedAndFlaggedInTheOutput) {
  Rig r(moving_imu);
  r.board.fpga().faults().drop = {4001, 8000, 8001, 8002, 8003, 8004, 8005};
  r.board.fpga().faults().corrupt_check = {12000};
  r.board.fpga().faults().torn_once = {13000};
  r.board.fpga().faults().repeat = {14000};
  r.run_s(5.0);
  const io::ReaderCounters& rc = r.fw->reader().counters();
  EXPECT_EQ(rc.missing, 8u);
  EXPECT_EQ(rc.bad_check, 1u);
  EXPECT_EQ(rc.torn_recovered, 1u);
  EXPECT_EQ(rc.repeats, 1u);
  std::uint32_t all = 0;
  app::NavRecord rec;
  while (r.fw->pop_output(&rec)) all |= rec.flags;
  EXPECT_TRUE(all & app::kOutBridged);
  EXPECT_TRUE(all & app::kOutCycleInvalid);
  EXPECT_TRUE(all & app::kOutReadErrors);
  EXPECT_GE(r.fw->counters().invalid_cycles, 1u);
  // Pulses: every one counted (the totals match the source's quantized pulses).
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(r.fw->front_end().piga_total_out(i) + r.fw->front_end().piga_in_line(i), r.fw->front_end().piga_counted(i));
}

TEST(Firmware, BaseAttitudeInvertsTheGimbalAngles) {
  const Mat3 C_t_n = nav::dcm_from_euler(nav::Euler{0.7, 0.01, -0.02});
  for (double o : {0.0, 0.5, 1.5707963, -2.8})
    for (double i : {0.0, 1.0, -3.0}) {
      const Mat3 C_b_t = nav::rot_x(o) * nav::rot_z(i);
      const Mat3 got = app::Firmware::base_attitude(C_t_n * C_b_t, o, i);
      EXPECT_LT((got - C_t_n).norm(), 1e-12);
    }
}

TEST(Compensation, InvertsTheForwardModel) {
  ImuParams p;
  p.S_g << 600e-6, 0, 0, 3.6 * units::kArcmin_rad, 680e-6, 0, -2.7 * units::kArcmin_rad, 11.1 * units::kArcmin_rad, 530e-6;
  p.b_g_radps = Vec3(-0.0176, 0.0309, 0.0843) * units::kDph_radps;
  p.S_a << 126e-6, 9.1 * units::kArcmin_rad, 7.5 * units::kArcmin_rad, 1.5 * units::kArcmin_rad, 158e-6,
      -5.1 * units::kArcmin_rad, 3.1 * units::kArcmin_rad, 6.8 * units::kArcmin_rad, 646e-6;
  p.b_a_mps2 = Vec3(423.7, -808.5, 687.4) * units::kUg_mps2;
  p.K2_mps2 = Vec3(10, -20, 15) * units::kUg_mps2;
  p.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112) * 1e-3;
  app::Compensation c;
  ASSERT_TRUE(c.set(p));
  const Vec3 w(0.1, -0.2, 0.35), f(1.0, -2.0, 9.5);
  // Forward model (interfaces.md section 3), then compensation.
  const Vec3 wm = (Mat3::Identity() + p.S_g) * w + p.b_g_radps;
  const Vec3 q = (f / units::kG0_mps2).cwiseProduct(f / units::kG0_mps2);
  const Vec3 fm = (Mat3::Identity() + p.S_a) * f + p.b_a_mps2 + p.K2_mps2.cwiseProduct(q) + p.Kw_mps2_per_radps.cwiseProduct(w);
  Vec3 dth = wm * kTs, dv = fm * kTs;
  c.apply(&dth, &dv, kTs);
  EXPECT_LT((dth / kTs - w).norm(), 1e-15);
  // Two passes for the quadratic term: residual ~ (2 K2 f/g0^2)^2 |f_m - f| ~ 1e-11 m/s^2.
  EXPECT_LT((dv / kTs - f).norm(), 1e-10);
  // Zero parameters are an exact pass-through.
  app::Compensation z;
  Vec3 a(1e-5, 2e-5, 3e-5), b(1e-3, 2e-3, 2.4e-3);
  const Vec3 a0 = a, b0 = b;
  z.apply(&a, &b, kTs);
  EXPECT_EQ(a, a0);
  EXPECT_EQ(b, b0);
}

// --- mode machine with a calibration plug-in, rotation path and parameter store ---------------
namespace {

struct FakeCal final : app::CalibrationPlugin {
  int begins = 0, cycles = 0, slices = 0, ends = 0, invalid = 0;
  bool completed = false;
  double t_begin = 0.0;
  // A run that hands an intermediate set to the compensation and refuses its result at the end.
  bool push_intermediate = false, refuse = false;
  bool pushed = false;
  // begin()'s answer (false: the plug-in stays inactive on this path), and the firmware whose
  // strapdown height mode on_cycle() records (cycles with the vertical channel free).
  bool active = true;
  const app::Firmware* fw = nullptr;
  int free_height_cycles = 0;
  bool begin(const nav::NavState&, double t_s, const ImuParams&) override {
    ++begins;
    t_begin = t_s;
    return active;
  }
  void on_cycle(const app::CalCycle& c) override {
    ++cycles;
    invalid += c.valid ? 0 : 1;
    if (fw != nullptr && fw->strapdown().config().height_mode == nav::HeightMode::kFree) ++free_height_cycles;
  }
  bool take_nav_correction(app::NavCorrection*) override { return false; }
  bool take_params(ImuParams* p) override {
    if (!push_intermediate || pushed || cycles < 10) return false;
    pushed = true;
    p->b_g_radps = Vec3(1.0, 2.0, 3.0) * units::kDph_radps;
    return true;
  }
  bool background_slice(std::uint32_t) override {
    ++slices;
    return false;
  }
  bool end(bool path_completed, ImuParams* p) override {
    ++ends;
    completed = path_completed;
    if (refuse) return false;
    p->b_g_radps = Vec3(0.01, 0.02, 0.03) * units::kDph_radps;
    return true;
  }
};

// The emulated gimbal: trapezoidal moves commanded through the motion controller.
struct Gimbal final : hal_emu::MotionSink {
  struct M {
    int axis;
    double t0, angle, rate, acc;
  };
  std::vector<M> moves;
  double acc = 20.0 * units::kDeg_rad;
  double command_move(hal::motion::AxisId a, double angle, double rate, double t0) override {
    moves.push_back({static_cast<int>(a), t0, angle, rate, acc});
    const double ramp = rate / acc;
    return t0 + std::fabs(angle) / rate + ramp;
  }
  double angle(int axis, double t) const {
    double sum = 0.0;
    for (const M& m : moves) {
      if (m.axis != axis || t <= m.t0) continue;
      const double ramp = m.rate / m.acc, dur = std::fabs(m.angle) / m.rate + ramp;
      const double s = t - m.t0;
      double a;
      if (s >= dur) a = std::fabs(m.angle);
      else if (s < ramp) a = 0.5 * m.acc * s * s;
      else if (s < dur - ramp) a = 0.5 * m.acc * ramp * ramp + m.rate * (s - ramp);
      else a = std::fabs(m.angle) - 0.5 * m.acc * (dur - s) * (dur - s);
      sum += m.angle < 0 ? -a : a;
    }
    return sum;
  }
};

}  // namespace

// Coarse 3 s, fine 3 s, a two-stage path of 15 s with the plug-in, then navigation (23 s in all).
// The plug-in sees the firmware (FakeCal::fw) before the run.
struct SelfCalRig {
  SynthConfig sc;
  Gimbal gimbal;
  app::FirmwareConfig cfg;
  std::unique_ptr<Rig> r;
  explicit SelfCalRig(FakeCal* cal) : cfg(nav_config(sc)) {
    cfg.start_in_navigation = false;
    cfg.use_store = true;
    cfg.coarse_s = 3.0;
    cfg.fine_s = 3.0;
    cfg.output_decimation = 200;
    cfg.path.n_stages = 2;
    cfg.path.stages[0] = {hal::motion::AxisId::kOuter, 90.0 * units::kDeg_rad, 1.0};
    cfg.path.stages[1] = {hal::motion::AxisId::kInner, -45.0 * units::kDeg_rad, 8.0};
    cfg.path.duration_s = 15.0;
    Gimbal* g = &gimbal;
    auto enc = [g](std::int64_t n, double* o, double* i) {
      const double t = static_cast<double>(n + 1) * kTs;
      *o = g->angle(0, t);
      *i = g->angle(1, t);
    };
    r = std::make_unique<Rig>(test::static_level_imu(kLat, nav::normal_gravity_mps2(kLat, kH)), &cfg, enc, cal);
    r->board.set_motion_sink(&gimbal);
    cal->fw = r->fw.get();
    r->run_s(23.0);
  }
};

TEST(Firmware, ModeMachineRunsAlignmentSelfCalibrationAndStoresTheResult) {
  FakeCal cal;
  SelfCalRig rig(&cal);
  Rig& r = *rig.r;
  const Gimbal& gimbal = rig.gimbal;
  // Modes in order, from the 1 Hz records.
  std::vector<app::Mode> seq;
  app::NavRecord rec;
  while (r.fw->pop_output(&rec))
    if (seq.empty() || seq.back() != rec.mode) seq.push_back(rec.mode);
  const std::vector<app::Mode> expect = {app::Mode::kCoarseAlign, app::Mode::kFineAlign, app::Mode::kSelfCal,
                                         app::Mode::kNavigation};
  EXPECT_EQ(seq, expect);
  EXPECT_EQ(cal.begins, 1);
  EXPECT_NEAR(cal.t_begin, 6.0, 0.006);
  EXPECT_NEAR(cal.cycles, 15 * 200, 5);
  EXPECT_GT(cal.slices, 2900);
  EXPECT_EQ(cal.ends, 1);
  EXPECT_TRUE(cal.completed);
  EXPECT_EQ(r.fw->scheduler().counters().stages_done, 2u);
  EXPECT_EQ(r.fw->scheduler().fault(), app::PathFault::kNone);
  ASSERT_EQ(gimbal.moves.size(), 2u);
  EXPECT_NEAR(gimbal.moves[0].t0, 7.0, 0.01);  // path start + 1 s (+ serial and start latency)
  // Alignment of a level IMU (b = n): attitude from the exact data within quantization-level error.
  const nav::Euler e = nav::euler_from_quat(r.fw->aligned_attitude());
  EXPECT_LT(std::fabs(e.roll_rad), 2e-5);
  EXPECT_LT(std::fabs(e.pitch_rad), 2e-5);
  EXPECT_LT(std::fabs(nav::wrap_pi(e.heading_rad)), 5e-3);
  // The plug-in's final parameters are in force and stored.
  EXPECT_NEAR(r.fw->compensation().params().b_g_radps.z(), 0.03 * units::kDph_radps, 1e-18);
  EXPECT_EQ(r.fw->counters().param_saves, 1u);
  app::ParamStore store(r.board.flash());
  app::StoredParams sp;
  ASSERT_EQ(store.load(&sp), app::StoreStatus::kOk);
  EXPECT_EQ(sp.params.b_g_radps, r.fw->compensation().params().b_g_radps);
  EXPECT_EQ(sp.meta.source, 1u);
  EXPECT_EQ(sp.meta.run_count, 1u);
}

// A refused result (app::SelfCalibration: non-finite, or the covariance was re-initialised) leaves
// neither the flash nor the compensation with the run's intermediate estimates: navigation goes on
// with the set the self-calibration started from.
TEST(Firmware, RefusedSelfCalibrationRestoresTheStartingParameters) {
  FakeCal cal;
  cal.push_intermediate = true;
  cal.refuse = true;
  SelfCalRig rig(&cal);
  Rig& r = *rig.r;
  EXPECT_TRUE(cal.pushed);
  EXPECT_EQ(cal.ends, 1);
  EXPECT_TRUE(cal.completed);
  EXPECT_EQ(r.fw->mode(), app::Mode::kNavigation);
  EXPECT_EQ(r.fw->compensation().params().b_g_radps, Vec3::Zero());  // the intermediate 1-3 deg/h are gone
  EXPECT_EQ(r.fw->counters().param_saves, 0u);
  app::ParamStore store(r.board.flash());
  app::StoredParams sp;
  EXPECT_EQ(store.load(&sp), app::StoreStatus::kEmpty);
}

// The vertical channel runs free on the path only while an active plug-in measures the height; an
// inactive one (begin() false: e.g. app::SelfCalibration never configured) leaves the configured
// held height, and navigation after the path has the configured mode again.
TEST(Firmware, TheVerticalChannelRunsFreeOnlyUnderAnActiveSelfCalibration) {
  for (const bool active : {true, false}) {
    SCOPED_TRACE(active ? "active plug-in" : "inactive plug-in");
    FakeCal cal;
    cal.active = active;
    SelfCalRig rig(&cal);
    ASSERT_NE(rig.cfg.strapdown.height_mode, nav::HeightMode::kFree);
    EXPECT_NEAR(cal.cycles, 15 * 200, 5);
    EXPECT_EQ(cal.free_height_cycles, active ? cal.cycles : 0);
    EXPECT_EQ(rig.r->fw->mode(), app::Mode::kNavigation);
    EXPECT_EQ(rig.r->fw->strapdown().config().height_mode, rig.cfg.strapdown.height_mode);
  }
}

// --- rotation path faults ---------------------------------------------------------------------
namespace {
struct PathRig {
  FakeCal cal;
  Gimbal gimbal;
  app::FirmwareConfig cfg;
  std::unique_ptr<Rig> r;
  PathRig() {
    SynthConfig sc;
    cfg = nav_config(sc);
    cfg.start_in_navigation = false;
    cfg.coarse_s = 1.0;
    cfg.fine_s = 1.0;
    cfg.path.n_stages = 1;
    cfg.path.stages[0] = {hal::motion::AxisId::kOuter, 90.0 * units::kDeg_rad, 0.5};
    cfg.path.duration_s = 10.0;
    auto enc = [this](std::int64_t n, double* o, double* i) {
      const double t = static_cast<double>(n + 1) * kTs;
      *o = gimbal.angle(0, t);
      *i = gimbal.angle(1, t);
    };
    r = std::make_unique<Rig>(test::static_level_imu(kLat, nav::normal_gravity_mps2(kLat, kH)), &cfg, enc, &cal);
    r->board.set_motion_sink(&gimbal);
  }
};
}  // namespace

TEST(RotationPath, StalledAxisIsDetectedAndTheSelfCalibrationAborted) {
  PathRig p;
  p.r->board.motion_controller().set_stalled(hal::motion::AxisId::kOuter, true);
  p.r->run_s(12.0);
  EXPECT_EQ(p.r->fw->path_fault(), app::PathFault::kStalled);
  EXPECT_EQ(p.cal.ends, 1);
  EXPECT_FALSE(p.cal.completed);
  EXPECT_EQ(p.r->fw->mode(), app::Mode::kNavigation);
  EXPECT_EQ(p.r->fw->counters().param_saves, 0u);  // an aborted run is not stored
  bool flagged = false;
  app::NavRecord rec;
  while (p.r->fw->pop_output(&rec)) flagged = flagged || (rec.flags & app::kOutPathFault);
  EXPECT_TRUE(flagged);
}

TEST(RotationPath, StaleEncoderDuringAMoveIsAFault) {
  PathRig p;
  // Frames 10400.. (t = 2.6 s): the encoders freeze during the move that starts at 2.5 s.
  p.r->board.fpga().faults().stale_encoder_from = 10400;
  p.r->board.fpga().faults().stale_encoder_to = 40000;
  p.r->run_s(8.0);
  EXPECT_EQ(p.r->fw->path_fault(), app::PathFault::kEncoderStale);
  EXPECT_GT(p.r->fw->front_end().counters().encoder_stale_samples, 1000u);
  EXPECT_GT(p.r->fw->scheduler().counters().stale_cycles, 50u);
}

TEST(RotationPath, GarbageSerialBytesAreCountedAndThePathStillCompletes) {
  PathRig p;
  std::mt19937 rng(11);
  for (int k = 0; k < 40; ++k) {
    std::vector<std::uint8_t> junk(30 + rng() % 40);
    for (auto& b : junk) b = static_cast<std::uint8_t>(rng() % 5 == 0 ? '$' : rng());
    p.r->board.faults().uart_garbage.emplace_back(2'400'000'000ull + 100'000'000ull * k, junk);
  }
  p.r->run_s(13.0);
  EXPECT_EQ(p.r->fw->path_fault(), app::PathFault::kNone);
  EXPECT_TRUE(p.cal.completed);
  const hal::motion::ParserCounters& pc = p.r->fw->scheduler().parser_counters();
  EXPECT_GT(pc.bad_checksum + pc.bad_syntax + pc.overlong + pc.stray_bytes, 40u);
  bool flagged = false;
  app::NavRecord rec;
  while (p.r->fw->pop_output(&rec)) flagged = flagged || (rec.flags & app::kOutSerialErrors);
  EXPECT_TRUE(flagged);
}

TEST(RotationPath, LostAckIsResentAndReAcked) {
  PathRig p;
  // Line noise: every byte toward the DSP between 2.45 s and 2.6 s is lost, so the ack of the move
  // sent at ~2.5 s never arrives. The scheduler resends after 0.2 s; the controller re-acks the same
  // move id without commanding the gimbal twice.
  p.r->board.faults().uart_rx_drop_from_ns = 2'450'000'000ull;
  p.r->board.faults().uart_rx_drop_to_ns = 2'600'000'000ull;
  p.r->run_s(13.0);
  EXPECT_EQ(p.r->fw->path_fault(), app::PathFault::kNone);
  EXPECT_GE(p.r->fw->scheduler().counters().resends, 1u);
  EXPECT_EQ(p.r->fw->scheduler().counters().acks, 1u);
  EXPECT_EQ(p.r->fw->scheduler().counters().stages_done, 1u);
  EXPECT_EQ(p.gimbal.moves.size(), 1u);
  EXPECT_GT(p.r->board.counters().uart_rx_dropped, 0u);
}

// Power cut during the firmware's own parameter write at the end of self-calibration, at each of its
// flash operations: after the reboot the firmware boots with the old set or the new one.
TEST(Firmware, PowerCutDuringTheParameterWriteKeepsOldOrNew) {
  ImuParams old_set;
  old_set.b_g_radps = Vec3(0.5, 0.6, 0.7) * units::kDph_radps;
  int old_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k <= 3; ++k) {
    SynthConfig sc;
    FakeCal cal;
    Gimbal gimbal;
    app::FirmwareConfig cfg = nav_config(sc);
    cfg.start_in_navigation = false;
    cfg.use_store = true;
    cfg.coarse_s = 1.0;
    cfg.fine_s = 1.0;
    cfg.path.n_stages = 1;
    cfg.path.stages[0] = {hal::motion::AxisId::kInner, 30.0 * units::kDeg_rad, 0.5};
    cfg.path.duration_s = 4.0;
    auto enc = [&gimbal](std::int64_t n, double* o, double* i) {
      const double t = static_cast<double>(n + 1) * kTs;
      *o = gimbal.angle(0, t);
      *i = gimbal.angle(1, t);
    };
    Rig r(test::static_level_imu(kLat, nav::normal_gravity_mps2(kLat, kH)), &cfg, enc, &cal);
    r.board.set_motion_sink(&gimbal);
    {
      app::ParamStore pre(r.board.flash());
      ASSERT_EQ(pre.save(old_set, app::ParamMeta()), app::StoreStatus::kOk);
    }
    r.board.flash().cut_power_at_operation(k, 100 + k);  // the firmware's only writes: its save
    r.run_s(7.0);
    EXPECT_TRUE(r.fw->stored_params_loaded());
    EXPECT_EQ(cal.ends, 1);
    if (k < 3) {
      EXPECT_EQ(r.fw->counters().param_save_failures, 1u);
    } else {
      EXPECT_EQ(r.fw->counters().param_saves, 1u);
    }
    // Reboot: a new board with this flash image, a new firmware.
    r.board.flash().power_on();
    hal_emu::EmuBoard b2;
    ASSERT_TRUE(b2.flash().load_image(r.board.flash().raw()));
    test::SynthFrames src2(sc, test::static_level_imu(kLat));
    b2.set_frame_source(&src2);
    app::Firmware fw2(b2.hal(), cfg, nullptr);
    b2.stop_at(50'000'000);
    b2.start();
    ASSERT_TRUE(fw2.boot());
    ASSERT_TRUE(fw2.stored_params_loaded()) << "cut at op " << k;
    const Vec3 bg = fw2.compensation().params().b_g_radps;
    const bool is_old = bg == old_set.b_g_radps;
    const bool is_new = bg == Vec3(Vec3(0.01, 0.02, 0.03) * units::kDph_radps);
    EXPECT_TRUE(is_old || is_new) << "cut at op " << k;
    old_seen += is_old;
    new_seen += is_new;
  }
  EXPECT_GE(old_seen, 2);
  EXPECT_GE(new_seen, 1);
}
