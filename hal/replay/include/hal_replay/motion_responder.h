// The gimbal motion controller at the far end of the replay board's motion UART (hal/motion_protocol.h),
// for a recording: the gimbal's motion is already in the recorded frames, so the responder does not
// turn anything; it acknowledges the scheduler's stage commands, answers status and position requests
// from the encoder angles the FPGA latched last, and reports an axis as done when the recorded
// encoders reach the commanded target (fault when they do not within fault_timeout_s after the
// expected end: the recording does not do what was commanded, counted as a mismatch).
// The recording-mode counterpart of hal_emu::MotionController. Firmware rules: no heap, bounded.
#pragma once

#include <cstdint>

#include "hal/motion_protocol.h"

namespace rins {
namespace hal_replay {

struct MotionResponderConfig {
  double accel_radps2 = 20.0 * 3.14159265358979323846 / 180.0;  // trapezoid accel (expected end)
  double tolerance_rad = 0.01 * 3.14159265358979323846 / 180.0;  // "at target"
  double fault_timeout_s = 3.0;
  double max_angle_rad = 4.0 * 3.14159265358979323846;
  double max_rate_radps = 100.0 * 3.14159265358979323846 / 180.0;
};

struct MotionResponderCounters {
  std::uint32_t commands = 0, acks = 0, nacks = 0, status_requests = 0, position_requests = 0;
  std::uint32_t halts = 0, mismatches = 0, unknown_type = 0;
};

class MotionResponder {
 public:
  explicit MotionResponder(const MotionResponderConfig& cfg) : cfg_(cfg) {}
  // Controller time (s, the recording's) and the latest latched encoder angles (rad, wrapped).
  void set_state(double t_s, double outer_rad, double inner_rad) {
    t_s_ = t_s;
    enc_[0] = outer_rad;
    enc_[1] = inner_rad;
  }
  // One byte from the navigation computer. A complete command's reply line is written to out
  // (capacity cap); returns its length (0: no reply).
  int on_byte(std::uint8_t b, std::uint8_t* out, int cap);
  hal::motion::AxisState state(hal::motion::AxisId axis);
  const MotionResponderCounters& counters() const { return c_; }
  const hal::motion::ParserCounters& parser_counters() const { return parser_.counters(); }

 private:
  struct Axis {
    bool active = false, faulted = false;
    std::uint16_t id = 0;
    double t_end_s = 0.0;
    double target_rad = 0.0;
  };
  int handle(const hal::motion::Message& m, std::uint8_t* out, int cap);

  MotionResponderConfig cfg_;
  hal::motion::Parser parser_;
  Axis axis_[2];
  double t_s_ = 0.0;
  double enc_[2] = {0.0, 0.0};
  MotionResponderCounters c_;
};

}  // namespace hal_replay
}  // namespace rins
