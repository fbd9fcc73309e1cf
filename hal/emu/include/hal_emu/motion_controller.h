// Emulated gimbal motion controller behind the serial protocol of hal/motion_protocol.h.
// A move command is acked and, in-process, forwarded to the emulator's TruthModel::command_move
// through a MotionSink (so the emulated gimbal really turns); with a recording there is no sink and
// the controller only checks that the recorded encoders do what was commanded (counting
// mismatches). Status and position replies come from the encoder angles the FPGA latched.
// Faults: a stalled axis accepts commands but does not move (it reports fault after the timeout).
#pragma once

#include <cstdint>
#include <functional>

#include "hal/motion_protocol.h"
#include "hal_emu/virtual_clock.h"

namespace rins::hal_emu {

class MotionSink {
 public:
  virtual ~MotionSink() = default;
  // Starts a rotation of axis by angle_rad at rate_radps from t_start_s; returns its end time (s),
  // or a negative value when refused.
  virtual double command_move(hal::motion::AxisId axis, double angle_rad, double rate_radps,
                              double t_start_s) = 0;
};

struct MotionControllerConfig {
  double accel_radps2 = 20.0 * 3.14159265358979323846 / 180.0;  // trapezoid accel (scenario path)
  double reply_latency_s = 500e-6;    // command processing before the reply starts
  double start_latency_s = 2e-3;      // command accepted -> motion starts
  double tolerance_rad = 0.01 * 3.14159265358979323846 / 180.0;  // "at target"
  double fault_timeout_s = 3.0;       // past the expected end without reaching the target -> fault
  double max_angle_rad = 4.0 * 3.14159265358979323846;
  double max_rate_radps = 100.0 * 3.14159265358979323846 / 180.0;
};

struct MotionControllerCounters {
  std::uint32_t commands = 0, acks = 0, nacks = 0, status_requests = 0, position_requests = 0;
  std::uint32_t halts = 0, faults = 0, recording_mismatches = 0, unknown_type = 0;
};

class MotionController {
 public:
  MotionController(VirtualClock& clock, const MotionControllerConfig& cfg, MotionSink* sink)
      : clock_(clock), cfg_(cfg), sink_(sink) {}
  // Where the controller reads its encoders (rad, wrapped); false when not available yet.
  void set_encoder_source(std::function<bool(double*, double*)> f) { enc_ = std::move(f); }
  // Called with each reply line; the board's UART model serialises it toward the DSP.
  void set_reply_sink(std::function<void(const std::uint8_t*, std::size_t)> f) { reply_ = std::move(f); }
  void set_stalled(hal::motion::AxisId axis, bool stalled) { stalled_[static_cast<int>(axis)] = stalled; }
  void on_byte(std::uint8_t b);
  hal::motion::AxisState state(hal::motion::AxisId axis);
  const MotionControllerCounters& counters() const { return c_; }
  const hal::motion::ParserCounters& parser_counters() const { return parser_.counters(); }

 private:
  struct Axis {
    bool active = false;
    bool faulted = false;
    std::uint16_t id = 0;
    double t_end_s = 0.0;
    double target_rad = 0.0;  // wrapped
  };
  void handle(const hal::motion::Message& m);
  void reply(const std::uint8_t* line, int len);

  VirtualClock& clock_;
  MotionControllerConfig cfg_;
  MotionSink* sink_;
  std::function<bool(double*, double*)> enc_;
  std::function<void(const std::uint8_t*, std::size_t)> reply_;
  hal::motion::Parser parser_;
  Axis axis_[2];
  bool stalled_[2] = {false, false};
  MotionControllerCounters c_;
};

}  // namespace rins::hal_emu
