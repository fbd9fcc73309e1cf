// Serial protocol between the navigation computer and the gimbal motion controller (docs/hal.md).
// Header-only, firmware rules (no heap, bounded loops); used by the firmware's rotation-path
// scheduler and by the emulated motion controller.
//
// Line format (ASCII, NMEA-like):  '$' BODY '*' HH '\n'
//   HH = two upper-case hex digits, XOR of all BODY bytes. A line is at most kMaxLine bytes.
//   BODY = TYPE { ',' FIELD }, TYPE one letter, FIELD a signed decimal integer or one letter.
// Host -> controller:
//   M,<axis>,<angle_udeg>,<rate_udegps>,<id>  move <axis> ('O' outer, 'I' inner) by angle (relative,
//                                             micro-degrees, signed) at rate (micro-deg/s, > 0)
//   S,<axis>                                  status request
//   P                                         position request
//   H                                         halt both axes
// Controller -> host:
//   A,<id>                                    move accepted
//   N,<id>,<code>                             move refused: code 1 busy, 2 bad argument
//   T,<axis>,<state>,<id>                     status: state 0 idle, 1 moving, 2 done, 3 fault;
//                                             id = last accepted move id
//   Q,<outer_udeg>,<inner_udeg>               encoder angles, micro-degrees in (-180e6, 180e6]
// Anything else is a protocol error; the parser resynchronises on the next '$' and counts it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace hal {
namespace motion {

constexpr int kMaxLine = 64;    // bytes including '$', '*HH' and '\n'
constexpr int kMaxFields = 4;   // after TYPE

enum class AxisId : std::uint8_t { kOuter = 0, kInner = 1 };
inline char axis_char(AxisId a) { return a == AxisId::kOuter ? 'O' : 'I'; }

enum class AxisState : std::uint8_t { kIdle = 0, kMoving = 1, kDone = 2, kFault = 3 };

struct Message {
  char type = 0;              // 'M','S','P','H','A','N','T','Q'
  int n_fields = 0;
  char letter[kMaxFields] = {0, 0, 0, 0};        // non-zero when the field is a letter
  std::int64_t value[kMaxFields] = {0, 0, 0, 0};  // the integer when it is a number
};

// A move command 'M,<axis letter>,<angle udeg>,<rate udeg/s>,<id>' as the controller reads it.
struct MoveCommand {
  bool syntax_ok = false;   // four fields, an axis letter, an id in 0..65535
  AxisId axis = AxisId::kOuter;
  double angle_rad = 0.0;   // signed rotation
  double rate_radps = 0.0;  // cruise rate (the controller checks it is > 0 and within its limit)
  std::uint16_t id = 0;     // 0 when the syntax is wrong
};
inline MoveCommand parse_move(const Message& msg) {
  constexpr double kUdeg_rad = 3.14159265358979323846 / 180.0 * 1e-6;
  MoveCommand c;
  c.syntax_ok = msg.n_fields == 4 && (msg.letter[0] == 'O' || msg.letter[0] == 'I') && msg.letter[1] == 0 &&
                msg.letter[2] == 0 && msg.letter[3] == 0 && msg.value[3] >= 0 && msg.value[3] <= 0xFFFF;
  c.axis = msg.letter[0] == 'O' ? AxisId::kOuter : AxisId::kInner;
  if (!c.syntax_ok) return c;
  c.id = static_cast<std::uint16_t>(msg.value[3]);
  c.angle_rad = static_cast<double>(msg.value[1]) * kUdeg_rad;
  c.rate_radps = static_cast<double>(msg.value[2]) * kUdeg_rad;
  return c;
}

// ---- encoder -------------------------------------------------------------------------------------
class LineWriter {
 public:
  explicit LineWriter(char type) { put(type); }
  void field(std::int64_t v) {
    put(',');
    char tmp[24];
    int n = 0;
    // Magnitude in unsigned to avoid overflow at INT64_MIN.
    std::uint64_t m = v < 0 ? (~static_cast<std::uint64_t>(v) + 1u) : static_cast<std::uint64_t>(v);
    do {
      tmp[n++] = static_cast<char>('0' + static_cast<int>(m % 10u));
      m /= 10u;
    } while (m != 0u && n < 20);
    if (v < 0) put('-');
    while (n > 0) put(tmp[--n]);
  }
  void field(char letter) {
    put(',');
    put(letter);
  }
  // Terminates the line into out (capacity cap); returns its length, 0 if it does not fit.
  int finish(std::uint8_t* out, int cap) {
    if (overflow_ || len_ + 5 > cap || len_ + 5 > kMaxLine) return 0;
    std::uint8_t x = 0;
    out[0] = '$';
    for (int i = 0; i < len_; ++i) {
      out[1 + i] = static_cast<std::uint8_t>(body_[i]);
      x = static_cast<std::uint8_t>(x ^ static_cast<std::uint8_t>(body_[i]));
    }
    const char* hex = "0123456789ABCDEF";
    out[1 + len_] = '*';
    out[2 + len_] = static_cast<std::uint8_t>(hex[x >> 4]);
    out[3 + len_] = static_cast<std::uint8_t>(hex[x & 0xFu]);
    out[4 + len_] = '\n';
    return len_ + 5;
  }

 private:
  void put(char c) {
    if (len_ < kMaxLine) body_[len_++] = c;
    else overflow_ = true;
  }
  char body_[kMaxLine] = {};
  int len_ = 0;
  bool overflow_ = false;
};

// ---- parser --------------------------------------------------------------------------------------
struct ParserCounters {
  std::uint32_t lines_ok = 0;
  std::uint32_t bad_checksum = 0;
  std::uint32_t bad_syntax = 0;
  std::uint32_t overlong = 0;
  std::uint32_t stray_bytes = 0;  // bytes outside any line (before '$')
};

class Parser {
 public:
  // Feeds one byte; returns true and fills *msg when a complete valid line ends with it.
  bool feed(std::uint8_t b, Message* msg) {
    if (b == '$') {  // start (or restart) of a line; an unfinished line is an error
      if (in_line_) ++counters_.bad_syntax;
      in_line_ = true;
      len_ = 0;
      return false;
    }
    if (!in_line_) {
      ++counters_.stray_bytes;
      return false;
    }
    if (b == '\n' || b == '\r') {
      in_line_ = false;
      return finish(msg);
    }
    if (len_ >= kMaxLine - 2) {
      ++counters_.overlong;
      in_line_ = false;
      return false;
    }
    buf_[len_++] = static_cast<char>(b);
    return false;
  }
  const ParserCounters& counters() const { return counters_; }
  std::uint32_t errors() const {
    return counters_.bad_checksum + counters_.bad_syntax + counters_.overlong + counters_.stray_bytes;
  }

 private:
  static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  }
  bool finish(Message* msg) {
    // BODY '*' H H
    if (len_ < 4 || buf_[len_ - 3] != '*') {
      ++counters_.bad_syntax;
      return false;
    }
    const int hi = hexval(buf_[len_ - 2]);
    const int lo = hexval(buf_[len_ - 1]);
    if (hi < 0 || lo < 0) {
      ++counters_.bad_syntax;
      return false;
    }
    const int body_len = len_ - 3;
    std::uint8_t x = 0;
    for (int i = 0; i < body_len; ++i) x = static_cast<std::uint8_t>(x ^ static_cast<std::uint8_t>(buf_[i]));
    if (x != static_cast<std::uint8_t>(hi * 16 + lo)) {
      ++counters_.bad_checksum;
      return false;
    }
    Message m;
    const char t = buf_[0];
    if (t < 'A' || t > 'Z') {
      ++counters_.bad_syntax;
      return false;
    }
    m.type = t;
    int i = 1;
    while (i < body_len) {
      if (buf_[i] != ',' || m.n_fields >= kMaxFields) {
        ++counters_.bad_syntax;
        return false;
      }
      ++i;
      const int start = i;
      if (i < body_len && buf_[i] >= 'A' && buf_[i] <= 'Z') {
        m.letter[m.n_fields] = buf_[i];
        ++i;
      } else {
        bool neg = false;
        if (i < body_len && buf_[i] == '-') {
          neg = true;
          ++i;
        }
        std::int64_t v = 0;
        int digits = 0;
        while (i < body_len && buf_[i] >= '0' && buf_[i] <= '9' && digits < 15) {
          v = v * 10 + (buf_[i] - '0');
          ++i;
          ++digits;
        }
        if (digits == 0) {
          ++counters_.bad_syntax;
          return false;
        }
        m.value[m.n_fields] = neg ? -v : v;
      }
      if (i < body_len && buf_[i] != ',') {
        ++counters_.bad_syntax;
        return false;
      }
      (void)start;
      ++m.n_fields;
    }
    ++counters_.lines_ok;
    *msg = m;
    return true;
  }

  char buf_[kMaxLine] = {};
  int len_ = 0;
  bool in_line_ = false;
  ParserCounters counters_;
};

// Convenience encoders. Each returns the line length written to out (0 if cap is too small).
inline int encode_move(AxisId axis, std::int64_t angle_udeg, std::int64_t rate_udegps, std::uint16_t id,
                       std::uint8_t* out, int cap) {
  LineWriter w('M');
  w.field(axis_char(axis));
  w.field(angle_udeg);
  w.field(rate_udegps);
  w.field(static_cast<std::int64_t>(id));
  return w.finish(out, cap);
}
inline int encode_simple(char type, std::uint8_t* out, int cap) {
  LineWriter w(type);
  return w.finish(out, cap);
}
inline int encode_status_request(AxisId axis, std::uint8_t* out, int cap) {
  LineWriter w('S');
  w.field(axis_char(axis));
  return w.finish(out, cap);
}

}  // namespace motion
}  // namespace hal
}  // namespace rins
