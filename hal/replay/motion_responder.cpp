#include "hal_replay/motion_responder.h"

#include <cmath>

namespace rins {
namespace hal_replay {

namespace m = hal::motion;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kUdeg_rad = kPi / 180.0 * 1e-6;
double wrap_pi(double a) {
  if (!(a == a)) return 0.0;
  for (int i = 0; i < 8 && a > kPi; ++i) a -= 2.0 * kPi;
  for (int i = 0; i < 8 && a <= -kPi; ++i) a += 2.0 * kPi;
  return a;
}
}  // namespace

int MotionResponder::on_byte(std::uint8_t b, std::uint8_t* out, int cap) {
  m::Message msg;
  if (!parser_.feed(b, &msg)) return 0;
  return handle(msg, out, cap);
}

m::AxisState MotionResponder::state(m::AxisId axis_id) {
  Axis& a = axis_[static_cast<int>(axis_id)];
  if (a.faulted) return m::AxisState::kFault;
  if (!a.active) return a.id == 0 ? m::AxisState::kIdle : m::AxisState::kDone;
  const double err = wrap_pi(enc_[static_cast<int>(axis_id)] - a.target_rad);
  if (t_s_ >= a.t_end_s - 0.05 && std::fabs(err) < cfg_.tolerance_rad) {
    a.active = false;
    return m::AxisState::kDone;
  }
  if (t_s_ > a.t_end_s + cfg_.fault_timeout_s) {
    a.faulted = true;
    a.active = false;
    ++c_.mismatches;
    return m::AxisState::kFault;
  }
  return m::AxisState::kMoving;
}

int MotionResponder::handle(const m::Message& msg, std::uint8_t* out, int cap) {
  switch (msg.type) {
    case 'M': {
      ++c_.commands;
      const m::MoveCommand mc = m::parse_move(msg);
      const bool syntax = mc.syntax_ok;
      const std::uint16_t id = mc.id;
      const double angle = mc.angle_rad;
      const double rate = mc.rate_radps;
      const m::AxisId ax = mc.axis;
      Axis& a = axis_[static_cast<int>(ax)];
      const bool resend = syntax && a.active && a.id == id;  // its ack was lost: ack again
      const bool bad = !syntax || !(rate > 0.0) || rate > cfg_.max_rate_radps ||
                       std::fabs(angle) > cfg_.max_angle_rad;
      if (bad || (!resend && a.active && state(ax) == m::AxisState::kMoving)) {
        m::LineWriter w('N');
        w.field(static_cast<std::int64_t>(id));
        w.field(static_cast<std::int64_t>(bad ? 2 : 1));
        ++c_.nacks;
        return w.finish(out, cap);
      }
      if (!resend) {
        // Trapezoid (or triangle) profile: the expected end of the move.
        const double ramp_t = rate / cfg_.accel_radps2;
        const double dur = std::fabs(angle) >= rate * ramp_t
                               ? std::fabs(angle) / rate + ramp_t
                               : 2.0 * std::sqrt(std::fabs(angle) / cfg_.accel_radps2);
        a.active = true;
        a.faulted = false;
        a.id = id;
        a.t_end_s = t_s_ + dur;
        a.target_rad = wrap_pi(enc_[static_cast<int>(ax)] + angle);
      }
      m::LineWriter ack('A');
      ack.field(static_cast<std::int64_t>(id));
      ++c_.acks;
      return ack.finish(out, cap);
    }
    case 'S': {
      ++c_.status_requests;
      if (msg.n_fields != 1 || (msg.letter[0] != 'O' && msg.letter[0] != 'I')) return 0;
      const m::AxisId ax = msg.letter[0] == 'O' ? m::AxisId::kOuter : m::AxisId::kInner;
      const m::AxisState st = state(ax);
      m::LineWriter w('T');
      w.field(msg.letter[0]);
      w.field(static_cast<std::int64_t>(st));
      w.field(static_cast<std::int64_t>(axis_[static_cast<int>(ax)].id));
      return w.finish(out, cap);
    }
    case 'P': {
      ++c_.position_requests;
      m::LineWriter w('Q');
      w.field(static_cast<std::int64_t>(std::llround(enc_[0] / kUdeg_rad)));
      w.field(static_cast<std::int64_t>(std::llround(enc_[1] / kUdeg_rad)));
      return w.finish(out, cap);
    }
    case 'H':
      ++c_.halts;
      axis_[0].active = axis_[1].active = false;
      return 0;
    default:
      ++c_.unknown_type;
      return 0;
  }
}

}  // namespace hal_replay
}  // namespace rins
