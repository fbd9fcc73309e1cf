// Sensor models: FOG triad, PIGA triad with I/F converters and FPGA counters, encoders.
// All noise comes from deterministic generators seeded from the scenario seed (one independent
// stream per purpose), so the same binary gives byte-identical output for the same seed.
//
// FOG (per sample k, interval (t_k - Ts, t_k], interfaces.md section 3):
//   x_k = (I + S_g) dtheta_k + (b_g + b_flicker) Ts + ARW sqrt(Ts) n_k        (rad)
//   y   = FIR(x) (linear-phase/DC-exact low-pass, group delay fog_delay_s, e.g. 33 taps = 16 samples)
//   counts_k = pulses of y_k with the quantization remainder carried to the next sample.
// PIGA (eq. (8)/(9)/(13) of the paper in the forward sense):
//   u_k = (I + S_a) dv_k + (b_a + b_flicker) Ts + K2 .* int(f.^2)/g0^2 + Kw .* dtheta_k + VRW sqrt(Ts) n_k
//   over the interval shifted by timing.accel_lag (accel data refer to an earlier time);
//   pulses with carried remainder (I/F converter); the FPGA adds them to free-running
//   piga_counter_bits-wide up/down counters that wrap.
// Bias instability: per axis the sum of 4 first-order Gauss-Markov processes with correlation times
// 1, 10, 100, 1000 s and equal variances, scaled so that the analytic Allan deviation at tau = 100 s
// equals 0.664 B (flat within a few percent from ~3 s to ~1000 s), updated at nav_rate_hz.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "common/types.h"
#include "emu/scenario.h"

namespace rins::emu {

// xoshiro256** seeded with splitmix64; normals by Marsaglia's polar method (both outputs used).
class Rng {
 public:
  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0);
  std::uint64_t next_u64();
  double uniform();   // (0, 1), 53 bits
  double normal();    // N(0, 1)
  // out[0..n) = n calls of normal(): the same values and the same state after, the polar method's
  // candidates drawn in runs without a branch on their acceptance.
  void normal_fill(double* out, std::size_t n);
 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// The N(0,1) values of one Rng in exactly the order rng.normal() returns them, made ahead in blocks
// on a worker thread (the white noise of a sensor triad: 3 values per 4 kHz sample). Deterministic:
// the same sequence as calling normal() in place, whatever the thread timing.
class NormalStream {
 public:
  explicit NormalStream(Rng rng);
  ~NormalStream();
  NormalStream(const NormalStream&) = delete;
  NormalStream& operator=(const NormalStream&) = delete;
  double next() {
    if (i_ == cur_.size()) refill();
    return cur_[i_++];
  }

 private:
  static constexpr std::size_t kBlock = 3 * 4096;
  static constexpr std::size_t kAhead = 4;  // blocks made ahead at most
  void refill();
  void work();
  Rng rng_;  // used by the worker only
  std::vector<double> cur_;
  std::size_t i_ = 0;
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::vector<double>> ready_;
  bool stop_ = false;
  std::thread th_;
};

// Flicker-noise approximation: sum of kTerms Gauss-Markov processes per axis.
class FlickerBias3 {
 public:
  static constexpr int kTerms = 4;
  static constexpr double kCorrTimes_s[kTerms] = {1.0, 10.0, 100.0, 1000.0};
  // B in SI (rad/s or m/s^2), update period dt_s.
  FlickerBias3(double B_si, double dt_s, Rng rng);
  void step();                      // advance by dt_s
  const Vec3& value() const { return sum_; }
  // Analytic Allan variance of the generated process (continuous-time approximation).
  double allan_var(double tau_s) const;
  double term_sigma() const { return sigma_; }
  // Allan variance of one GM process of variance s2 and correlation time T (continuous time).
  static double gm_allan_var(double s2, double T_s, double tau_s);
 private:
  double sigma_;
  double phi_[kTerms], q_[kTerms];
  double x_[3][kTerms];
  Vec3 sum_ = Vec3::Zero();
  Rng rng_;
};

// FIR low-pass with a prescribed DC-exact group delay D (samples): sum h = 1, sum j h_j = D, so a
// ramp comes out delayed by exactly D samples. Windowed sinc (Hann) with the given cut-off.
class DelayFir {
 public:
  DelayFir(double delay_samples, double cutoff_per_sample);
  const std::vector<double>& taps() const { return h_; }
  double group_delay_samples() const;  // sum j h_j (== D)
 private:
  std::vector<double> h_;
};

// Quantizer with carried remainder: pulses = round((r + x)/lsb), r keeps the rest.
struct PulseQuantizer {
  double lsb = 1.0;
  double remainder = 0.0;  // in units of x, |remainder| <= lsb / 2
  std::int64_t step(double x) {
    const double total = remainder + x;
    const double n = __builtin_floor(total / lsb + 0.5);
    remainder = total - n * lsb;
    return static_cast<std::int64_t>(n);
  }
};

// The white noise of a sensor triad: N(0,1) values from a NormalStream (drawn ahead on a worker
// thread) or drawn in place from the Rng, kBatch at a time (Rng::normal_fill; copyable state:
// FrameGenerator::State). The same sequence either way.
class WhiteNoise {
 public:
  static constexpr std::size_t kBatch = 96;
  // The in-place generator's state (meaningful without a worker thread only): the Rng before the
  // current batch and how many values of the batch were used (the Rng after it once all are).
  struct State {
    Rng batch_rng{0};
    std::size_t used = kBatch;
  };
  WhiteNoise(Rng rng, bool worker_thread)
      : rng_(rng), batch_rng_(rng), stream_(worker_thread ? std::make_unique<NormalStream>(rng) : nullptr) {}
  double next() {
    if (stream_) return stream_->next();
    if (i_ == kBatch) refill();
    return buf_[i_++];
  }
  State state() const { return i_ == kBatch ? State{rng_, kBatch} : State{batch_rng_, i_}; }
  void set_state(const State& st);
  bool threaded() const { return stream_ != nullptr; }

 private:
  void refill();
  Rng rng_;        // after the current batch
  Rng batch_rng_;  // before it
  std::size_t i_ = kBatch;
  double buf_[kBatch];
  std::unique_ptr<NormalStream> stream_;
};

// What both triads' states hold (FogTriad::State, PigaTriad::State): the quantizers' remainders,
// the bias instability, the in-place white-noise generator.
struct TriadState {
  double remainder[3] = {0.0, 0.0, 0.0};
  FlickerBias3 flicker{0.0, 1.0, Rng(0)};
  WhiteNoise::State white;
};

// FOG triad: error model + FIR delay + quantization.
class FogTriad {
 public:
  // noise_thread: the white noise drawn ahead on a worker thread (else in place, state copyable).
  FogTriad(const Scenario& s, std::uint64_t seed, bool noise_thread = true);
  // Everything step()/step_bias() change (in-place white noise only): save, and restore later.
  struct State : TriadState {
    std::vector<double> hist[3];
    std::size_t pos = 0;
    Vec3 last_x = Vec3::Zero();
  };
  void save(State* st) const;
  void restore(const State& st);
  // Warm-up: fill the filter history with a constant increment (the static state before t = 0).
  void prime(const Vec3& dtheta_true_rad);
  // One sample: true increment in, counts out (int32 per axis).
  void step(const Vec3& dtheta_true_rad, std::int32_t counts[3]);
  // The measured (error-model) increment before the filter, for tests.
  const Vec3& last_measured_rad() const { return last_x_; }
  void step_bias();  // advance the bias-instability processes (called at nav rate)
  const DelayFir& fir() const { return fir_; }
  const FlickerBias3& flicker() const { return flicker_; }
 private:
  Vec3 apply_errors(const Vec3& dtheta);
  Mat3 M_;     // I + S_g
  Vec3 b_dt_;  // b_g * Ts
  double ts_, arw_sd_;
  DelayFir fir_;
  std::vector<double> hist_[3];  // circular, 2 x taps (mirrored)
  std::vector<double> taps_rev_;
  std::size_t pos_ = 0;
  PulseQuantizer q_[3];
  FlickerBias3 flicker_;
  std::unique_ptr<WhiteNoise> white_;  // ARW, only when arw_sd_ > 0
  Vec3 last_x_ = Vec3::Zero();
};

// PIGA triad: error model + I/F pulses + free-running counters.
class PigaTriad {
 public:
  PigaTriad(const Scenario& s, std::uint64_t seed, bool noise_thread = true);
  struct State : TriadState {
    std::uint32_t counter[3] = {0, 0, 0};
    std::int64_t pulses[3] = {0, 0, 0};
    Vec3 last_u = Vec3::Zero();
  };
  void save(State* st) const;
  void restore(const State& st);
  // dv, int f^2 and dtheta over the (lagged) accel interval.
  void step(const Vec3& dv_true_mps, const Vec3& f2_true, const Vec3& dtheta_true_rad,
            std::uint32_t counters[3]);
  void step_bias();
  const Vec3& last_measured_mps() const { return last_u_; }
  const std::int64_t* last_pulses() const { return pulses_; }
  std::uint32_t counter_mask() const { return mask_; }
  const FlickerBias3& flicker() const { return flicker_; }
 private:
  Mat3 M_;  // I + S_a
  Vec3 b_dt_, k2_, kw_;
  double ts_, vrw_sd_;
  std::uint32_t mask_;
  std::uint32_t counter_[3] = {0, 0, 0};
  std::int64_t pulses_[3] = {0, 0, 0};
  PulseQuantizer q_[3];
  FlickerBias3 flicker_;
  std::unique_ptr<WhiteNoise> white_;  // VRW, only when vrw_sd_ > 0
  Vec3 last_u_ = Vec3::Zero();
};

// Encoder: angle quantized to `bits` per revolution (floor), written to the 2^-32 rev register,
// sampled at encoder_rate_hz by the motion controller, visible latency_s later.
struct EncoderModel {
  int bits = 23;
  double rate_hz = 2000.0;
  double latency_s = 200e-6;
  // Register value of an angle (rad, any sign/turns).
  std::uint32_t quantize(double angle_rad) const;
  // Sample time of the reading visible at FPGA latch time t_s (latest j/rate with j/rate + latency <= t).
  double visible_sample_time(double t_s) const;
};

}  // namespace rins::emu
