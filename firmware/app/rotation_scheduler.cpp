#include "app/rotation_scheduler.h"

#include <cmath>

namespace rins {
namespace app {

namespace m = hal::motion;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kRad_udeg = 180.0 / kPi * 1e6;
double wrap_pi(double a) {
  if (!(a == a)) return 0.0;
  // Bounded: inputs are sums of a few wrapped angles.
  for (int i = 0; i < 8 && a > kPi; ++i) a -= 2.0 * kPi;
  for (int i = 0; i < 8 && a <= -kPi; ++i) a += 2.0 * kPi;
  return a;
}
}  // namespace

void RotationScheduler::start(const RotationPath& path, double t_path_start_s) {
  path_ = path;
  if (path_.n_stages > kMaxStages) path_.n_stages = kMaxStages;
  if (path_.n_stages < 0) path_.n_stages = 0;
  t0_s_ = t_path_start_s;
  stage_ = 0;
  phase_ = Phase::kIdle;
  active_ = true;
  finished_ = false;
  fault_ = PathFault::kNone;
}

double RotationScheduler::expected_duration_s(double angle_rad) const {
  const double a = std::fabs(angle_rad), r = path_.rate_radps, acc = path_.accel_radps2;
  const double ramp_t = r / acc;
  return a >= r * ramp_t ? a / r + ramp_t : 2.0 * std::sqrt(a / acc);
}

void RotationScheduler::send_move() {
  const PathStage& s = path_.stages[stage_];
  std::uint8_t line[m::kMaxLine];
  const int n = m::encode_move(s.axis, static_cast<std::int64_t>(std::llround(s.angle_rad * kRad_udeg)),
                               static_cast<std::int64_t>(std::llround(path_.rate_radps * kRad_udeg)),
                               static_cast<std::uint16_t>(stage_ + 1), line, sizeof line);
  const std::size_t w = uart_.write(line, static_cast<std::size_t>(n));
  if (w != static_cast<std::size_t>(n)) ++c_.tx_refused;
  ++c_.commands_sent;
}

void RotationScheduler::fail(PathFault f) {
  fault_ = f;
  active_ = false;
  phase_ = Phase::kIdle;
  std::uint8_t line[m::kMaxLine];
  const int n = m::encode_simple('H', line, sizeof line);
  uart_.write(line, static_cast<std::size_t>(n));
}

void RotationScheduler::poll_serial(double t_s) {
  std::uint8_t buf[64];
  c_.serial_errors += uart_.take_rx_errors();
  // Bounded: at most 4 x 64 bytes per call (115200 baud delivers ~58 bytes per 5 ms).
  for (int chunk = 0; chunk < 4; ++chunk) {
    const std::size_t n = uart_.read(buf, sizeof buf);
    for (std::size_t i = 0; i < n; ++i) {
      m::Message msg;
      if (!parser_.feed(buf[i], &msg)) continue;
      const std::int64_t id = msg.n_fields > 0 ? msg.value[0] : -1;
      if (msg.type == 'A' && phase_ == Phase::kWaitAck && id == stage_ + 1) {
        ++c_.acks;
        phase_ = Phase::kMoving;
        t_ack_s_ = t_s;
        t_status_s_ = t_s;
      } else if (msg.type == 'N' && phase_ == Phase::kWaitAck && id == stage_ + 1) {
        ++c_.nacks;
        fail(PathFault::kRefused);
      } else if (msg.type == 'T' && msg.n_fields == 3) {
        ++c_.status_replies;
        if (msg.value[1] == static_cast<std::int64_t>(m::AxisState::kFault) && phase_ == Phase::kMoving)
          controller_fault_ = true;
      } else if (msg.type == 'Q') {
        ++c_.position_replies;
      } else {
        ++c_.unexpected_replies;
      }
    }
    if (n < sizeof buf) break;
  }
}

void RotationScheduler::update(double t_s, double enc_outer_rad, double enc_inner_rad, bool enc_stale) {
  enc_[0] = enc_outer_rad;
  enc_[1] = enc_inner_rad;
  poll_serial(t_s);
  if (!active_) return;
  const double tp = t_s - t0_s_;
  if (phase_ == Phase::kIdle || phase_ == Phase::kParked) {
    if (stage_ >= path_.n_stages) {
      if (tp >= path_.duration_s) {
        active_ = false;
        finished_ = true;
      }
      return;
    }
    if (tp >= path_.stages[stage_].t_start_s) {
      const int ax = static_cast<int>(path_.stages[stage_].axis);
      start_angle_rad_ = enc_[ax];
      target_rad_ = wrap_pi(start_angle_rad_ + path_.stages[stage_].angle_rad);
      retries_ = 0;
      controller_fault_ = false;
      stale_since_s_ = -1.0;
      send_move();
      t_sent_s_ = t_s;
      phase_ = Phase::kWaitAck;
    }
    return;
  }
  if (phase_ == Phase::kWaitAck) {
    if (t_s - t_sent_s_ > cfg_.ack_timeout_s) {
      if (retries_ >= cfg_.max_retries) {
        fail(PathFault::kNoAck);
        return;
      }
      ++retries_;
      ++c_.resends;
      send_move();
      t_sent_s_ = t_s;
    }
    return;
  }
  // Moving.
  const int ax = static_cast<int>(path_.stages[stage_].axis);
  if (enc_stale) {
    ++c_.stale_cycles;
    if (stale_since_s_ < 0.0) stale_since_s_ = t_s;
    if (t_s - stale_since_s_ > cfg_.stale_limit_s) {
      fail(PathFault::kEncoderStale);
      return;
    }
  } else {
    stale_since_s_ = -1.0;
  }
  if (controller_fault_) {
    fail(PathFault::kStalled);
    return;
  }
  const double moved = std::fabs(wrap_pi(enc_[ax] - start_angle_rad_));
  const double err = std::fabs(wrap_pi(enc_[ax] - target_rad_));
  const double dur = expected_duration_s(path_.stages[stage_].angle_rad);
  const double since = t_s - t_ack_s_;
  if (since > cfg_.stall_check_s && moved < cfg_.stall_min_progress_rad &&
      std::fabs(path_.stages[stage_].angle_rad) > cfg_.stall_min_progress_rad) {
    fail(PathFault::kStalled);
    return;
  }
  if (since >= dur - 0.05 && err < cfg_.tolerance_rad && !enc_stale) {
    ++c_.stages_done;
    ++stage_;
    phase_ = Phase::kParked;
    return;
  }
  if (since > dur + cfg_.done_timeout_s) {
    fail(PathFault::kTimeout);
    return;
  }
  if (t_s - t_status_s_ >= cfg_.status_period_s) {
    std::uint8_t line[m::kMaxLine];
    const int n = m::encode_status_request(path_.stages[stage_].axis, line, sizeof line);
    uart_.write(line, static_cast<std::size_t>(n));
    t_status_s_ = t_s;
  }
}

}  // namespace app
}  // namespace rins
