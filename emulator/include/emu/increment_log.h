// Increment logs (docs/interfaces.md section 5, `--imu-csv`): FPGA frames turned into the log's body
// increments (rins-emu export --increments), and the white-noise levels of a log estimated from its
// static part by the short-tau Allan deviation (docs/calibration-model.md "Noise from the data").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/fpga_frame.h"
#include "common/types.h"

namespace rins::emu {

// Frames -> per-frame SI increments: FOG counts x lsb, PIGA counter differences (unwrapped modulo
// 2^bits) x lsb, the PIGA delayed by the FOG's group delay (delay_samples) as the firmware's front
// end does. The first frame only starts the counters; the first output is frame 1 + delay.
class FrameIncrements {
 public:
  FrameIncrements(double fog_lsb_rad, double piga_lsb_mps, int counter_bits, int delay_samples);
  // Feeds frame n (decoded); true when *dtheta / *dv hold the increments of one aligned sample.
  bool push(const FpgaFrame& f, Vec3* dtheta_rad, Vec3* dv_mps);

 private:
  double fog_lsb_, piga_lsb_;
  std::uint32_t mask_;
  std::int64_t half_;
  int delay_;
  bool have_last_ = false;
  std::uint32_t last_[3] = {0, 0, 0};
  std::vector<Vec3> line_;  // PIGA increments waiting for their FOG sample
  std::size_t head_ = 0;
  int filled_ = 0;
};

// Short-tau Allan fit of one axis: AVAR(tau) = N^2 / tau + 3 Q^2 / tau^2 (white rate noise N,
// quantisation Q of the integrated quantity), weighted least squares in relative terms, N^2 >= 0.
struct WhiteNoiseFit {
  double white = 0.0;        // N: rad/sqrt(s) (gyro) or m/s/sqrt(s) (accel)
  double quantisation = 0.0; // Q: rad or m/s
  double tau_min_s = 0.0, tau_max_s = 0.0;
  int taus = 0;
};

// The taus used: tau = m dt, m from max(2, 0.02 s / dt) to min(1 s, duration / 8) / dt, log-spaced.
std::vector<int> allan_cluster_sizes(double dt_s, std::size_t samples);
// Overlapping Allan variance of the rate (increment / dt) for the cluster size m, from the increments y.
double allan_variance(const std::vector<double>& y, int m, double dt_s);
// increments: one value per sample (rad or m/s); dt_s the sample interval.
WhiteNoiseFit fit_white_noise(const std::vector<double>& increments, double dt_s);

}  // namespace rins::emu
