// FrameGenerator: the emulated board's FPGA. Produces the encoded 64-byte latch frame
// (common/fpga_frame.h, docs/frame-format.md) of every sample in emulated time.
// Frame n (n = 0, 1, ...) covers the interval (n Ts, (n+1) Ts] on the scenario time axis
// (scenario.h), t_n = (n+1) Ts is its time stamp; seq = n mod 2^16, time_us = round(t_n * 1e6) mod 2^32.
// Channels: FOG counts = the FOG's filtered output (4 ms late), PIGA counters = pulses up to t_n of
// the accel interval lagged by timing.accel_lag, encoders = latest serial reading with its age.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>

#include "common/fpga_frame.h"
#include "emu/scenario.h"
#include "emu/sensors.h"
#include "emu/truth.h"

namespace rins::emu {

struct TruthSample {
  std::uint64_t index = 0;     // frame index n
  double t_s = 0.0;            // end of the interval
  Vec3 dtheta_rad = Vec3::Zero();  // exact true increment over (t - Ts, t]  (not delayed)
  Vec3 dv_mps = Vec3::Zero();      // exact true increment over (t - Ts, t], accel-triad centre
  Mat3 C_b_n = Mat3::Identity();   // attitude at t
  double outer_rad = 0.0, inner_rad = 0.0;  // gimbal angles at t (unwrapped)
  Vec3 omega_ib_b_radps = Vec3::Zero();     // at t
};

struct GeneratorOptions {
  MotionSource motion = MotionSource::kScenarioPath;
  double duration_s = 0.0;  // <= 0: scenario total_duration_s()
  bool fill_truth_state = true;  // compute attitude/angles/rate of last_truth() (small cost)
  // White noise drawn ahead on two worker threads (NormalStream); false: drawn in place (the same
  // values), and the generator's state can be saved and restored (save_state / restore_state).
  bool noise_threads = true;
};

class FrameGenerator {
 public:
  FrameGenerator(const Scenario& s, std::uint64_t seed, GeneratorOptions opt = {});
  // Next frame; false (and nothing written) after the duration.
  bool next(std::uint8_t out[kFrameBytes]);
  const TruthSample& last_truth() const { return truth_sample_; }
  const FpgaFrame& last_frame() const { return frame_; }
  double time_s() const;                 // time stamp of the last frame produced (0 before)
  std::uint64_t frames_done() const { return n_; }
  std::uint64_t total_frames() const { return total_; }
  double sample_period_s() const { return ts_; }
  TruthModel& truth() { return *truth_; }
  const TruthModel& truth() const { return *truth_; }
  const Scenario& scenario() const { return scn_; }
  std::uint64_t seed() const { return seed_; }
  const FogTriad& fog() const { return fog_; }
  const PigaTriad& piga() const { return piga_; }

  // The state next() advances (noise_threads false only): restore_state(st) after save_state(&st)
  // makes the following frames those that followed the save. The truth's moves are not part of it:
  // a restore is for going back before a command is applied (SynthesisPipeline).
  struct State {
    FogTriad::State fog;
    PigaTriad::State piga;
    std::uint64_t n = 0;
    double commit_s = 0.0;
    FpgaFrame frame{};
    TruthSample truth_sample;
  };
  void save_state(State* st) const;
  void restore_state(const State& st);

 private:
  Scenario scn_;
  std::uint64_t seed_;
  GeneratorOptions opt_;
  std::unique_ptr<TruthModel> truth_;
  FogTriad fog_;
  PigaTriad piga_;
  EncoderModel enc_;
  double ts_, lag_s_;
  std::uint64_t n_ = 0, total_ = 0;
  int frames_per_nav_;
  std::uint64_t next_bias_frame_ = 0;  // the next n + 1 that is a multiple of frames_per_nav_
  std::uint64_t bias_frame_after(std::uint64_t n) const;  // the least multiple > n
  // The latest encoder reading: its sample time (NaN: none) and register values. The truth up to
  // the committed time does not change, so a reading is valid until restore_state.
  double enc_tj_ = std::numeric_limits<double>::quiet_NaN();
  std::uint32_t enc_outer_ = 0, enc_inner_ = 0;
  FpgaFrame frame_{};
  TruthSample truth_sample_;
};

// Exact true increments alone (no sensor errors), sample by sample, for navigation tests:
// sample n covers (n Ts, (n+1) Ts].
class TruthIncrementStream {
 public:
  explicit TruthIncrementStream(const Scenario& s, MotionSource m = MotionSource::kScenarioPath);
  bool next(TruthSample* out);  // false after total duration
  TruthModel& truth() { return truth_; }
 private:
  TruthModel truth_;
  double ts_;
  std::uint64_t n_ = 0, total_;
};

}  // namespace rins::emu
