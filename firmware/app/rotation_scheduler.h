// Rotation-path scheduler: commands the gimbal motion controller over the serial port
// (hal/motion_protocol.h) stage by stage and checks the motion with the encoder angles from the FPGA
// frames (docs/firmware.md "Rotation path").
// Per stage: at its start time send M (move id = stage + 1); no ack within ack_timeout -> resend,
// after max_retries -> fault kNoAck; a NACK -> fault kRefused. After the ack the encoder must move:
// less than stall_min_progress after stall_check_s -> fault kStalled; not at the target within
// done_timeout_s after the expected end -> fault kTimeout; controller status 'fault' -> kStalled.
// Encoders stale (frame flag/age) for longer than stale_limit_s during a move -> fault kEncoderStale.
// On a fault the scheduler sends H (halt) and stops; the app ends self-calibration.
// Background code (not the ISR): update() is called once per main-loop pass, bounded work.
#pragma once

#include <cstdint>

#include "hal/hal.h"
#include "hal/motion_protocol.h"

namespace rins {
namespace app {

constexpr int kMaxStages = 32;

struct PathStage {
  hal::motion::AxisId axis = hal::motion::AxisId::kOuter;
  double angle_rad = 0.0;   // signed, relative
  double t_start_s = 0.0;   // relative to the path start
};

struct RotationPath {
  PathStage stages[kMaxStages];
  int n_stages = 0;
  double rate_radps = 20.0 * 3.14159265358979323846 / 180.0;
  double accel_radps2 = 20.0 * 3.14159265358979323846 / 180.0;
  double duration_s = 0.0;  // path length (end of the last stage period)
};

enum class PathFault : std::uint8_t { kNone, kNoAck, kRefused, kStalled, kTimeout, kEncoderStale, kAborted };

struct SchedulerConfig {
  double ack_timeout_s = 0.2;
  int max_retries = 3;
  double stall_check_s = 2.5;               // after the ack
  double stall_min_progress_rad = 0.5 * 3.14159265358979323846 / 180.0;
  double done_timeout_s = 3.0;              // after the expected end
  double tolerance_rad = 0.02 * 3.14159265358979323846 / 180.0;
  double stale_limit_s = 0.5;
  double status_period_s = 1.0;             // status request while moving
};

struct SchedulerCounters {
  std::uint32_t commands_sent = 0, resends = 0, acks = 0, nacks = 0, stages_done = 0;
  std::uint32_t status_replies = 0, position_replies = 0, serial_errors = 0, unexpected_replies = 0;
  std::uint32_t stale_cycles = 0, tx_refused = 0;
};

class RotationScheduler {
 public:
  RotationScheduler(hal::ByteStream& uart, const SchedulerConfig& cfg) : uart_(uart), cfg_(cfg) {}
  void start(const RotationPath& path, double t_path_start_s);
  // t_s: current time; enc_*: latest encoder angles (rad, wrapped); enc_stale: this cycle's flag.
  void update(double t_s, double enc_outer_rad, double enc_inner_rad, bool enc_stale);
  // Stops an active path on request (the host's CAL_ABORT): H to the controller, fault kAborted.
  void abort() {
    if (active_) fail(PathFault::kAborted);
  }
  bool active() const { return active_; }
  bool finished() const { return finished_; }  // all stages done and the path duration elapsed
  PathFault fault() const { return fault_; }
  int current_stage() const { return stage_; }
  bool moving() const { return phase_ == Phase::kMoving || phase_ == Phase::kWaitAck; }
  const SchedulerCounters& counters() const { return c_; }
  const hal::motion::ParserCounters& parser_counters() const { return parser_.counters(); }

 private:
  enum class Phase : std::uint8_t { kIdle, kWaitAck, kMoving, kParked };
  void send_move();
  void fail(PathFault f);
  void poll_serial(double t_s);
  double expected_duration_s(double angle_rad) const;

  hal::ByteStream& uart_;
  SchedulerConfig cfg_;
  RotationPath path_;
  hal::motion::Parser parser_;
  bool active_ = false, finished_ = false;
  PathFault fault_ = PathFault::kNone;
  int stage_ = 0;
  Phase phase_ = Phase::kIdle;
  double t0_s_ = 0.0;
  double t_sent_s_ = 0.0, t_ack_s_ = 0.0, t_status_s_ = 0.0, stale_since_s_ = -1.0;
  int retries_ = 0;
  double start_angle_rad_ = 0.0, target_rad_ = 0.0;
  double enc_[2] = {0.0, 0.0};
  bool controller_fault_ = false;
  SchedulerCounters c_;
};

}  // namespace app
}  // namespace rins
