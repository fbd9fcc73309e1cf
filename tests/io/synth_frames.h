// Test helper: synthesizes FPGA latch frames from exact per-sample increments with the board's
// integer semantics (FOG counts 16 samples late with carried quantization remainder, PIGA pulses
// with carried remainder into free-running counters of the configured width, encoders), and keeps
// the exact increments and pulse totals for reference. Frame n covers (n Ts, (n+1) Ts], seq = n mod
// 2^16, time_us = (n+1) * 250 (as emu::FrameGenerator).
#pragma once

#include <cmath>
#include <cstdint>
#include <array>
#include <functional>
#include <vector>

#include "common/fpga_frame.h"
#include "common/types.h"
#include "hal_emu/fpga_model.h"

namespace rins::test {

struct SynthConfig {
  double fog_lsb_rad = 4.84813681109536e-9;  // 0.001 arcsec
  double piga_lsb_mps = 1e-5;
  int counter_bits = 24;
  int fog_delay = 16;
  std::uint64_t n_frames = 1u << 30;
  bool keep_pulses = true;  // per-frame pulse history (off for hour-long runs: totals only)
};

class SynthFrames final : public hal_emu::FrameSource {
 public:
  using IncFn = std::function<void(std::int64_t n, Vec3* dtheta_rad, Vec3* dv_mps)>;
  using EncFn = std::function<void(std::int64_t n, double* outer_rad, double* inner_rad)>;
  SynthFrames(const SynthConfig& c, IncFn inc, EncFn enc = nullptr) : c_(c), inc_(std::move(inc)), enc_(std::move(enc)) {
    // Pre-roll the FOG pipeline: the first frames carry the FOG output of samples -16..-1.
    for (int k = -c_.fog_delay; k < 0; ++k) fog_queue_.push_back(quant_fog(k));
  }
  bool next(std::uint8_t out[kFrameBytes]) override {
    if (n_ >= c_.n_frames) return false;
    FpgaFrame f{};
    encode(n_, &f);
    encode_frame(f, out);
    ++n_;
    return true;
  }
  // Exact increments of sample n (what the firmware should reproduce within quantization).
  void exact(std::int64_t n, Vec3* dth, Vec3* dv) const { inc_(n, dth, dv); }
  const std::vector<std::int64_t>& pulses(int axis) const { return pulses_[axis]; }  // per frame
  std::int64_t pulse_total(int axis) const { return total_[axis]; }
  // Pulses after frame 0 (which only sets the firmware's counter reference), over all frames made.
  std::int64_t pulse_total_after_first(int axis) const { return total_[axis] - first_[axis]; }
  std::int64_t fog_count_total_emitted(int axis) const { return fog_total_[axis]; }
  const SynthConfig& config() const { return c_; }
  std::uint64_t frames() const { return n_; }

 private:
  std::array<std::int32_t, 3> quant_fog(std::int64_t k) {
    Vec3 dth, dv;
    inc_(k, &dth, &dv);
    std::array<std::int32_t, 3> q{};
    for (int i = 0; i < 3; ++i) {
      const double t = fog_rem_[i] + dth[i] / c_.fog_lsb_rad;
      const double r = std::floor(t + 0.5);
      fog_rem_[i] = t - r;
      q[i] = static_cast<std::int32_t>(r);
    }
    return q;
  }
  void encode(std::uint64_t n, FpgaFrame* f) {
    const auto sn = static_cast<std::int64_t>(n);
    fog_queue_.push_back(quant_fog(sn));
    const std::array<std::int32_t, 3> fog = fog_queue_.front();
    fog_queue_.erase(fog_queue_.begin());
    Vec3 dth, dv;
    inc_(sn, &dth, &dv);
    f->seq = static_cast<std::uint16_t>(n & 0xFFFFu);
    f->seq_tail = f->seq;
    const std::uint32_t mask = c_.counter_bits == 32 ? 0xFFFFFFFFu : ((1u << c_.counter_bits) - 1u);
    for (int i = 0; i < 3; ++i) {
      f->fog_counts[i] = fog[i];
      f->fog_status[i] = 1;
      fog_total_[i] += fog[i];
      const double t = piga_rem_[i] + dv[i] / c_.piga_lsb_mps;
      const double r = std::floor(t + 0.5);
      piga_rem_[i] = t - r;
      const auto p = static_cast<std::int64_t>(r);
      if (c_.keep_pulses) pulses_[i].push_back(p);
      if (n == 0) first_[i] = p;
      total_[i] += p;
      counter_[i] = static_cast<std::uint32_t>(counter_[i] + static_cast<std::uint32_t>(p)) & mask;
      f->piga_count[i] = counter_[i];
    }
    double o = 0.0, in = 0.0;
    if (enc_) enc_(sn, &o, &in);
    auto word = [](double a) {
      const double rev = a / (2.0 * 3.14159265358979323846);
      const double frac = rev - std::floor(rev);
      return static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround(frac * 4294967296.0)) & 0xFFFFFFFFu);
    };
    f->enc_outer = word(o);
    f->enc_inner = word(in);
    f->enc_outer_age_us = f->enc_inner_age_us = 100;
    f->time_us = static_cast<std::uint32_t>((n + 1u) * 250u);
    f->flags = 0;
  }

  SynthConfig c_;
  IncFn inc_;
  EncFn enc_;
  std::uint64_t n_ = 0;
  std::vector<std::array<std::int32_t, 3>> fog_queue_;
  double fog_rem_[3] = {0, 0, 0}, piga_rem_[3] = {0, 0, 0};
  std::uint32_t counter_[3] = {0, 0, 0};
  std::vector<std::int64_t> pulses_[3];
  std::int64_t total_[3] = {0, 0, 0};
  std::int64_t first_[3] = {0, 0, 0};
  std::int64_t fog_total_[3] = {0, 0, 0};
};

// A static, level IMU (b = n, ENU) at latitude lat: earth rate and gravity, plus optional extras.
inline SynthFrames::IncFn static_level_imu(double lat_rad, double g_mps2 = 9.79) {
  return [lat_rad, g_mps2](std::int64_t, Vec3* dth, Vec3* dv) {
    const double W = 7.292115e-5, Ts = 250e-6;
    *dth = Vec3(0.0, W * std::cos(lat_rad), W * std::sin(lat_rad)) * Ts;
    *dv = Vec3(0.0, 0.0, g_mps2) * Ts;
  };
}

}  // namespace rins::test
