// rins-target-scenario: writes a "rins-target-recording/2" file (targets/replay/replay_format.h) for
// the target replay tests (app::Firmware on the replay board, QEMU and host), and a truth file with
// the true attitude at the replay's last cycle and the true sensor errors.
//
// Scenario (static base, ENU): a level IMU at latitude 45 deg, heading 30 deg, on a dual-axis
// turntable. Timeline as the firmware is configured (ReplayConfig): coarse alignment 0-10 s, fine
// alignment 10-30 s, then the rotation path (relative to its start at 30 s): 0-10 s static; 10-30 s
// inner axis (body z) +180 deg at 9 deg/s; 30-35 s static; 35-55 s outer axis (body x) 180 deg;
// 55-60 s static; then navigation (default duration 92 s: 2 s after the path). The scheduler commands
// the two stages at 10 s and 35 s of the path; the turns are in the recorded encoders, each starting
// 20 ms after its stage time (the command's latency).
// Increments are the exact integrals of omega_ib_b = omega_nb_b + C_n_b omega_ie_n and of
// f_b = C_n_b (0, 0, g) (composite Simpson, 16 sub-intervals per 250 us sample), quantised the way
// the FPGA does it: FOG counts are differences of the rounded cumulative angle (no lost LSBs) and
// arrive 16 samples (4 ms) late; PIGA counters are floor(cumulative dv / LSB) + offset modulo
// 2^24 (the offset makes them wrap during the run).
//
// Gimbal encoders (what app::SelfCalibration and the rotation scheduler take the motion from): the
// table rotation read as C_b_t = R_x(outer) R_z(inner) (docs/conventions.md), the angles at each
// frame's time (age 0), 32-bit words (LSB 2^-32 rev). The body-x turn after the 180 deg body-z turn
// reads as the outer encoder going from 0 to -180 deg (R_z(pi) R_x(a) = R_x(-a) R_z(pi)).
//
// Sensor errors (interfaces.md section 3, forward sense, applied to the exact increments):
//   gyro bias (0.01, -0.02, 0.015) deg/h, gyro scale x +20 ppm, accel bias (50, -80, 100) ug,
//   accel scale z +50 ppm. No noise: the recording is deterministic. The firmware boots with the
//   nominal (all-zero) prior and self-calibrates on the path: paper model, velocity rows, midpoint
//   Jacobians and the reference attitude forced on (the heaviest configuration of every option, so
//   the timing budget covers them), noise model ARW 1e-4 deg/sqrt(h), VRW 2 ug/sqrt(Hz).
//
// Usage: rins-target-scenario OUT.rec TRUTH.txt [duration_s] [corrupt_frame_index]
//        rins-target-scenario --config-static LAT_DEG LON_DEG H_M COARSE_S FINE_S OUT.cfg
//   (the second form writes a ReplayConfig without a rotation path, for a rins-emu recording of a
//   static scenario such as scenarios/short-static.toml)
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/fpga_frame.h"
#include "common/imu_params.h"
#include "nav/attitude.h"
#include "nav/earth.h"
#include "replay_format.h"

namespace {

using rins::Mat3;
using rins::Vec3;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kDt = 250e-6;
constexpr double kLat = 45.0 * kDeg, kLon = 10.0 * kDeg, kH = 100.0;
constexpr double kFogLsb = 1.0e-7;   // rad per count (0.02 arcsec)
constexpr double kPigaLsb = 2.0e-6;  // m/s per pulse
constexpr std::uint32_t kPigaBits = 24;
constexpr std::uint32_t kFogDelay = 16;
constexpr double kRate = 9.0 * kDeg;  // turntable rate, rad/s
constexpr double kCoarse = 10.0, kFine = 20.0;  // timeline (s)
constexpr double kPathStart = kCoarse + kFine;  // the rotation path starts at the end of fine alignment
constexpr double kPathDuration = 60.0;
constexpr double kAfterPath = 2.0;              // navigation after the path (default duration)
// A recorded turn starts this long after its stage time: the firmware commands a stage in the first
// cycle at or after its time (path start and stage times fall up to 5 ms late each) and the motion
// controller starts after the command, so the scheduler reads the start angle before the motion.
constexpr double kStartLatency = 0.02;

// Stages of the path (times relative to its start): axis 1 inner z, 2 outer x.
struct Stage {
  double t0, t1;
  int axis;
};
const Stage kStages[] = {{10.0, 30.0, 1}, {35.0, 55.0, 2}};

Mat3 table_rotation(double t, Vec3* omega_nb_b) {
  // Rotation of the body relative to its initial attitude (body axes, composed in order).
  Mat3 R = Mat3::Identity();
  *omega_nb_b = Vec3::Zero();
  const double tp = t - kPathStart - kStartLatency;
  if (tp <= 0.0) return R;
  for (const Stage& s : kStages) {
    if (tp <= s.t0) break;
    const double dur = std::min(tp, s.t1) - s.t0;
    const Mat3 r = s.axis == 1 ? rins::nav::rot_z(kRate * dur) : rins::nav::rot_x(kRate * dur);
    R = R * r;
    if (tp < s.t1) *omega_nb_b = s.axis == 1 ? Vec3(0, 0, kRate) : Vec3(kRate, 0, 0);
  }
  return R;
}

// The firmware's configuration (site, timeline, path, prior, self-calibration options).
rins::replay::ReplayConfig make_config(double lat, double lon, double h, double coarse, double fine, bool path) {
  rins::replay::ReplayConfig c;
  std::memset(&c, 0, sizeof c);
  std::memcpy(c.magic, rins::replay::kConfigMagic, 8);
  c.lat_rad = lat;
  c.lon_rad = lon;
  c.h_m = h;
  c.coarse_s = coarse;
  c.fine_s = fine;
  c.path_rate_radps = kRate;
  c.path_accel_radps2 = 1000.0;  // the recorded turns start and stop at full rate
  if (path) {
    c.n_stages = 2;
    c.stages[0].axis = 1;  // inner
    c.stages[0].angle_rad = kRate * (kStages[0].t1 - kStages[0].t0);
    c.stages[0].t_start_s = kStages[0].t0;
    c.stages[1].axis = 0;  // outer, read as -180 deg by the encoders (see the file comment)
    c.stages[1].angle_rad = -kRate * (kStages[1].t1 - kStages[1].t0);
    c.stages[1].t_start_s = kStages[1].t0;
    c.path_duration_s = kPathDuration;
  }
  using rins::replay::ConfigOption;
  c.options = rins::replay::kOptSelfCal | rins::replay::kOptVelocityRows | rins::replay::kOptMidpoint |
              rins::replay::kOptForceReference | rins::replay::kOptLeverSplit;
  c.cycles_per_step = 20;
  c.gyro_arw = 1e-4 * kDeg / 60.0;  // 1e-4 deg/sqrt(h)
  c.accel_vrw = 2.0 * 9.80665e-6;   // 2 ug/sqrt(Hz)
  c.vel_meas_sigma_mps = std::max(1e-6, kPigaLsb / std::sqrt(12.0));  // as emulator/harness
  c.reference_attitude_tau_s = 300.0;
  c.feedback_sigma_ratio = 0.2;
  // A boot from nominal parameters relinearises at half its path, as emulator/harness by default.
  c.relinearise_after_ms = path ? static_cast<std::uint32_t>(500.0 * kPathDuration) : 0u;
  return c;  // prior: nominal (zeros)
}

// Encoder word of an angle (rad, any value): LSB 2^-32 revolution, modulo one revolution.
std::uint32_t encoder_word(double a_rad) {
  const double rev = a_rad / (2.0 * kPi);
  const double frac = rev - std::floor(rev);
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround(frac * 4294967296.0)) & 0xFFFFFFFFull);
}

// Gimbal angles of a body-relative rotation R = R_x(outer) R_z(inner).
void gimbal_angles(const Mat3& R, double* outer_rad, double* inner_rad) {
  *outer_rad = std::atan2(-R(1, 2), R(2, 2));
  const Mat3 Rz = rins::nav::rot_x(*outer_rad).transpose() * R;
  *inner_rad = std::atan2(Rz(1, 0), Rz(0, 0));
}

struct Truth {
  Mat3 C_b_n0;
  Vec3 w_ie_n;
  double g;
  rins::ImuParams err;  // sensor errors, forward sense, SI
};

void rates(const Truth& tr, double t, Vec3* w_ib_b, Vec3* f_b) {
  Vec3 w_nb_b;
  const Mat3 C_b_n = tr.C_b_n0 * table_rotation(t, &w_nb_b);
  *w_ib_b = w_nb_b + C_b_n.transpose() * tr.w_ie_n;
  *f_b = C_b_n.transpose() * Vec3(0, 0, tr.g);
}

// Exact-enough integral of omega and f over (a, b] (composite Simpson, stage changes are on sample
// boundaries so the integrand is smooth inside).
void integrate(const Truth& tr, double a, double b, Vec3* dth, Vec3* dv) {
  constexpr int kN = 16;
  const double h = (b - a) / kN;
  *dth = Vec3::Zero();
  *dv = Vec3::Zero();
  for (int i = 0; i <= kN; ++i) {
    const double w = (i == 0 || i == kN) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    Vec3 wi, fi;
    // Evaluate just inside the interval at the ends (rates are right-continuous at stage edges).
    const double t = i == 0 ? a + 1e-12 : (i == kN ? b - 1e-12 : a + i * h);
    rates(tr, t, &wi, &fi);
    *dth += w * wi;
    *dv += w * fi;
  }
  *dth *= h / 3.0;
  *dv *= h / 3.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 8 && std::strcmp(argv[1], "--config-static") == 0) {
    const rins::replay::ReplayConfig c = make_config(std::atof(argv[2]) * kDeg, std::atof(argv[3]) * kDeg,
                                                     std::atof(argv[4]), std::atof(argv[5]), std::atof(argv[6]), false);
    std::FILE* f = std::fopen(argv[7], "wb");
    if (f == nullptr || std::fwrite(&c, sizeof c, 1, f) != 1) return 1;
    return std::fclose(f) == 0 ? 0 : 1;
  }
  if (argc < 3) {
    std::fprintf(stderr, "usage: rins-target-scenario OUT.rec TRUTH.txt [duration_s] [corrupt_frame]\n"
                         "       rins-target-scenario --config-static LAT_DEG LON_DEG H_M COARSE_S FINE_S OUT.cfg\n");
    return 2;
  }
  const double duration = argc > 3 ? std::atof(argv[3]) : kPathStart + kPathDuration + kAfterPath;
  const long corrupt = argc > 4 ? std::atol(argv[4]) : -1;
  if (!(duration >= 0.1 && duration <= 600.0)) {
    std::fprintf(stderr, "rins-target-scenario: duration_s must be in [0.1, 600], got %s\n", argv[3]);
    return 2;
  }
  Truth tr;
  rins::nav::Euler e0;
  e0.heading_rad = 30.0 * kDeg;
  tr.C_b_n0 = rins::nav::dcm_from_euler(e0);
  tr.w_ie_n = Vec3(0, rins::nav::wgs84::kOmegaIe_radps * std::cos(kLat),
                   rins::nav::wgs84::kOmegaIe_radps * std::sin(kLat));
  tr.g = rins::nav::normal_gravity_mps2(kLat, kH);
  const double dph = kDeg / 3600.0, ug = 9.80665e-6;
  tr.err.b_g_radps = Vec3(0.01 * dph, -0.02 * dph, 0.015 * dph);
  tr.err.S_g(0, 0) = 20e-6;
  tr.err.b_a_mps2 = Vec3(50 * ug, -80 * ug, 100 * ug);
  tr.err.S_a(2, 2) = 50e-6;

  const std::uint32_t n_frames = static_cast<std::uint32_t>(std::lround(duration / kDt / 20.0)) * 20u;
  rins::replay::RecordingHeader h;
  std::memset(&h, 0, sizeof h);
  std::memcpy(h.magic, rins::replay::kRecordingMagic, 8);
  h.version = rins::replay::kRecordingVersion;
  h.n_frames = n_frames;
  h.fog_lsb_rad = kFogLsb;
  h.piga_lsb_mps = kPigaLsb;
  h.piga_counter_bits = kPigaBits;
  h.fog_delay_samples = kFogDelay;
  h.sample_dt_s = kDt;
  const rins::replay::ReplayConfig cfg = make_config(kLat, kLon, kH, kCoarse, kFine, true);

  std::FILE* out = std::fopen(argv[1], "wb");
  if (out == nullptr) {
    std::fprintf(stderr, "rins-target-scenario: cannot write %s\n", argv[1]);
    return 1;
  }
  std::fwrite(&h, sizeof h, 1, out);
  std::fwrite(&cfg, sizeof cfg, 1, out);

  // Samples j = -kFogDelay .. n_frames-1 (negative: before the recording, static).
  const long n_samples = static_cast<long>(n_frames) + kFogDelay;
  std::vector<std::int32_t> fog(3 * static_cast<std::size_t>(n_samples));
  Vec3 th_cum = Vec3::Zero(), v_cum = Vec3::Zero();
  long long fog_q_prev[3] = {0, 0, 0};
  const std::uint32_t mask = (1u << kPigaBits) - 1u;
  const long long piga_offset = (1ll << kPigaBits) - 5000;  // wraps within the first second
  std::vector<std::uint32_t> piga(3 * static_cast<std::size_t>(n_frames));
  for (long j = -static_cast<long>(kFogDelay); j < static_cast<long>(n_frames); ++j) {
    Vec3 dth, dv;
    integrate(tr, j * kDt, (j + 1) * kDt, &dth, &dv);
    // Forward sensor model on the interval integrals (linear, so exact for constant parameters).
    dth = (Mat3::Identity() + tr.err.S_g) * dth + tr.err.b_g_radps * kDt;
    dv = (Mat3::Identity() + tr.err.S_a) * dv + tr.err.b_a_mps2 * kDt;
    th_cum += dth;
    const std::size_t js = static_cast<std::size_t>(j + static_cast<long>(kFogDelay));
    for (int i = 0; i < 3; ++i) {
      const long long q = std::llround(th_cum[i] / kFogLsb);
      fog[3 * js + static_cast<std::size_t>(i)] = static_cast<std::int32_t>(q - fog_q_prev[i]);
      fog_q_prev[i] = q;
    }
    if (j >= 0) {
      v_cum += dv;
      for (int i = 0; i < 3; ++i) {
        const long long q = static_cast<long long>(std::floor(v_cum[i] / kPigaLsb)) + piga_offset;
        piga[3 * static_cast<std::size_t>(j) + static_cast<std::size_t>(i)] =
            static_cast<std::uint32_t>(q) & mask;
      }
    }
  }
  for (std::uint32_t k = 0; k < n_frames; ++k) {
    rins::FpgaFrame f{};
    f.seq = static_cast<std::uint16_t>(k);
    f.seq_tail = f.seq;
    for (int i = 0; i < 3; ++i) {
      f.fog_counts[i] = fog[3 * k + static_cast<std::size_t>(i)];  // sample k - 16: 4 ms late
      f.fog_status[i] = 1u;
      f.piga_count[i] = piga[3 * k + static_cast<std::size_t>(i)];
    }
    f.time_us = static_cast<std::uint32_t>(std::lround((k + 1) * kDt * 1e6));
    Vec3 w_unused;
    double outer = 0.0, inner = 0.0;
    gimbal_angles(table_rotation((k + 1) * kDt, &w_unused), &outer, &inner);
    f.enc_outer = encoder_word(outer);
    f.enc_inner = encoder_word(inner);
    std::uint8_t buf[rins::kFrameBytes];
    rins::encode_frame(f, buf);
    if (static_cast<long>(k) == corrupt) buf[10] ^= 0x40u;  // CRC no longer matches
    std::fwrite(buf, sizeof buf, 1, out);
  }
  if (std::fclose(out) != 0) return 1;

  // Truth at the replay's last cycle: the time of its last aligned sample, whose PIGA data is
  // kFogDelay frames older than the cycle's last frame (the FOG counts arrive that much later).
  const double t_end = (static_cast<double>(n_frames) - kFogDelay) * kDt;
  Vec3 w_dummy;
  const rins::Quat q_end(tr.C_b_n0 * table_rotation(t_end, &w_dummy));
  std::FILE* tf = std::fopen(argv[2], "w");
  if (tf == nullptr) return 1;
  std::fprintf(tf, "t_s %.17g\nq_b_n %.17g %.17g %.17g %.17g\nlat_rad %.17g\nlon_rad %.17g\nh_m %.17g\n",
               t_end, q_end.w(), q_end.x(), q_end.y(), q_end.z(), kLat, kLon, kH);
  std::fprintf(tf, "coarse_s %.17g\nfine_s %.17g\npath_duration_s %.17g\nn_stages %u\n", cfg.coarse_s,
               cfg.fine_s, cfg.path_duration_s, cfg.n_stages);
  std::fprintf(tf, "params_si");
  for (int i = 0; i < rins::kNumImuParams; ++i) std::fprintf(tf, " %.17g", rins::imu_param_si(tr.err, i));
  std::fprintf(tf, "\n");
  return std::fclose(tf) == 0 ? 0 : 1;
}
