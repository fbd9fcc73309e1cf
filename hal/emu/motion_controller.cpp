#include "hal_emu/motion_controller.h"

#include <cmath>
#include <vector>

namespace rins::hal_emu {

namespace m = hal::motion;

namespace {
constexpr double kPi = 3.14159265358979323846;
double wrap_pi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}
constexpr double kUdeg_rad = kPi / 180.0 * 1e-6;
}  // namespace

void MotionController::on_byte(std::uint8_t b) {
  m::Message msg;
  if (parser_.feed(b, &msg)) handle(msg);
}

void MotionController::reply(const std::uint8_t* line, int len) {
  if (len <= 0 || !reply_) return;
  std::vector<std::uint8_t> copy(line, line + len);
  auto send = reply_;
  clock_.schedule_in(static_cast<std::uint64_t>(cfg_.reply_latency_s * 1e9),
                     [send, copy]() { send(copy.data(), copy.size()); });
}

m::AxisState MotionController::state(m::AxisId axis_id) {
  Axis& a = axis_[static_cast<int>(axis_id)];
  if (a.faulted) return m::AxisState::kFault;
  if (!a.active) return a.id == 0 ? m::AxisState::kIdle : m::AxisState::kDone;
  double enc[2] = {0.0, 0.0};
  const bool have = enc_ && enc_(&enc[0], &enc[1]);
  const double now = clock_.now_s();
  const double err = have ? wrap_pi(enc[static_cast<int>(axis_id)] - a.target_rad) : 1e9;
  if (now >= a.t_end_s - 0.05 && std::fabs(err) < cfg_.tolerance_rad) {
    a.active = false;
    return m::AxisState::kDone;
  }
  if (now > a.t_end_s + cfg_.fault_timeout_s) {
    a.faulted = true;
    a.active = false;
    ++c_.faults;
    if (sink_ == nullptr) ++c_.recording_mismatches;
    return m::AxisState::kFault;
  }
  return m::AxisState::kMoving;
}

void MotionController::handle(const m::Message& msg) {
  std::uint8_t out[m::kMaxLine];
  switch (msg.type) {
    case 'M': {
      ++c_.commands;
      const m::MoveCommand mc = m::parse_move(msg);
      const bool syntax = mc.syntax_ok;
      const std::uint16_t id = mc.id;
      const double angle = mc.angle_rad;
      const double rate = mc.rate_radps;
      m::LineWriter w('N');
      w.field(static_cast<std::int64_t>(id));
      if (!syntax || !(rate > 0.0) || rate > cfg_.max_rate_radps || std::fabs(angle) > cfg_.max_angle_rad) {
        w.field(static_cast<std::int64_t>(2));
        ++c_.nacks;
        reply(out, w.finish(out, sizeof out));
        return;
      }
      const m::AxisId ax = mc.axis;
      Axis& a = axis_[static_cast<int>(ax)];
      if (a.active && a.id == id) {  // a resend of the move in progress (its ack was lost): re-ack
        m::LineWriter ack('A');
        ack.field(static_cast<std::int64_t>(id));
        ++c_.acks;
        reply(out, ack.finish(out, sizeof out));
        return;
      }
      if (a.active && state(ax) == m::AxisState::kMoving) {
        w.field(static_cast<std::int64_t>(1));
        ++c_.nacks;
        reply(out, w.finish(out, sizeof out));
        return;
      }
      double enc[2] = {0.0, 0.0};
      if (enc_) enc_(&enc[0], &enc[1]);
      const double t0 = clock_.now_s() + cfg_.start_latency_s;
      // Trapezoid (or triangle) profile duration.
      const double ramp_t = rate / cfg_.accel_radps2;
      const double ramp_angle = rate * ramp_t;  // both ramps together
      const double dur = std::fabs(angle) >= ramp_angle
                             ? std::fabs(angle) / rate + ramp_t
                             : 2.0 * std::sqrt(std::fabs(angle) / cfg_.accel_radps2);
      a.active = true;
      a.faulted = false;
      a.id = id;
      a.t_end_s = t0 + dur;
      a.target_rad = wrap_pi(enc[static_cast<int>(ax)] + angle);
      if (sink_ != nullptr && !stalled_[static_cast<int>(ax)]) {
        const double t_end = sink_->command_move(ax, angle, rate, t0);
        if (t_end > 0.0) a.t_end_s = t_end;
      }
      m::LineWriter ack('A');
      ack.field(static_cast<std::int64_t>(id));
      ++c_.acks;
      reply(out, ack.finish(out, sizeof out));
      return;
    }
    case 'S': {
      ++c_.status_requests;
      if (msg.n_fields != 1 || (msg.letter[0] != 'O' && msg.letter[0] != 'I')) return;
      const m::AxisId ax = msg.letter[0] == 'O' ? m::AxisId::kOuter : m::AxisId::kInner;
      const m::AxisState st = state(ax);
      m::LineWriter w('T');
      w.field(msg.letter[0]);
      w.field(static_cast<std::int64_t>(st));
      w.field(static_cast<std::int64_t>(axis_[static_cast<int>(ax)].id));
      reply(out, w.finish(out, sizeof out));
      return;
    }
    case 'P': {
      ++c_.position_requests;
      double enc[2] = {0.0, 0.0};
      if (enc_) enc_(&enc[0], &enc[1]);
      m::LineWriter w('Q');
      w.field(static_cast<std::int64_t>(std::llround(enc[0] / kUdeg_rad)));
      w.field(static_cast<std::int64_t>(std::llround(enc[1] / kUdeg_rad)));
      reply(out, w.finish(out, sizeof out));
      return;
    }
    case 'H':
      ++c_.halts;
      axis_[0].active = axis_[1].active = false;
      return;
    default:
      ++c_.unknown_type;
      return;
  }
}

}  // namespace rins::hal_emu
