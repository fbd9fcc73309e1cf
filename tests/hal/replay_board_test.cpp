// hal/replay: the replay board (data-paced 200 Hz edge, cycle counter, motion UART to the responder,
// RAM flash) and the motion responder, against what the firmware relies on.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/fpga_frame.h"
#include "hal/fpga_regs.h"
#include "hal/motion_protocol.h"
#include "hal_replay/replay_board.h"

namespace {

using rins::hal_replay::RamFifoEmif;
using rins::hal_replay::ReplayBoard;
using rins::hal_replay::ReplayBoardConfig;
namespace m = rins::hal::motion;

constexpr double kPi = 3.14159265358979323846;

std::uint32_t encoder_word(double a_rad) {
  const double rev = a_rad / (2.0 * kPi);
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround((rev - std::floor(rev)) * 4294967296.0)) &
                                    0xFFFFFFFFull);
}

// n frames; frame k has the outer encoder at outer_deg(k).
class VectorFeed final : public rins::hal_replay::FrameFeed {
 public:
  VectorFeed(int n, double outer_deg_per_frame) {
    for (int k = 0; k < n; ++k) {
      rins::FpgaFrame f{};
      f.seq = static_cast<std::uint16_t>(k);
      f.seq_tail = f.seq;
      f.enc_outer = encoder_word(outer_deg_per_frame * k * kPi / 180.0);
      f.time_us = static_cast<std::uint32_t>((k + 1) * 250);
      std::vector<std::uint8_t> b(rins::kFrameBytes);
      rins::encode_frame(f, b.data());
      frames_.push_back(b);
    }
  }
  int pump(std::uint64_t end_index, RamFifoEmif* fifo) override {
    int n = 0;
    while (next_ < frames_.size() && next_ < end_index) {
      fifo->push(frames_[next_++].data());
      ++n;
    }
    return n;
  }
  bool ended() const override { return next_ >= frames_.size(); }

 private:
  std::vector<std::vector<std::uint8_t>> frames_;
  std::size_t next_ = 0;
};

struct IsrLog {
  ReplayBoard* board = nullptr;
  std::vector<int> fifo_levels;
  std::vector<std::uint32_t> cycles;
};
void isr(void* ctx) {
  IsrLog* log = static_cast<IsrLog*>(ctx);
  rins::hal::Board& b = log->board->board();
  const int level = b.fpga.read16(rins::hal::fpga::kRegFifoLevel);
  log->fifo_levels.push_back(level);
  log->cycles.push_back(b.clock.cycles());
  for (int i = 0; i < level; ++i) b.fpga.write16(rins::hal::fpga::kRegCtrl, rins::hal::fpga::kCtrlPop);
}

std::string read_all(rins::hal::ByteStream& s) {
  std::uint8_t buf[256];
  const std::size_t n = s.read(buf, sizeof buf);
  return std::string(reinterpret_cast<const char*>(buf), n);
}

TEST(ReplayBoard, TheEdgeComesWithEachCycleOfFramesAndTheClockAdvancesOnePeriod) {
  VectorFeed feed(45, 0.0);  // two whole cycles and 5 frames
  ReplayBoardConfig cfg;
  cfg.cycles_per_second = 480000000u;
  ReplayBoard board(cfg, feed);
  IsrLog log;
  log.board = &board;
  ASSERT_TRUE(board.board().cycle_irq.attach(&isr, &log));
  EXPECT_TRUE(board.board().cpu.wait_for_interrupt());  // not enabled yet: frames latched, no ISR
  EXPECT_TRUE(log.fifo_levels.empty());
  board.board().cycle_irq.enable();
  EXPECT_TRUE(board.board().cpu.wait_for_interrupt());
  EXPECT_FALSE(board.board().cpu.wait_for_interrupt());  // 5 frames left: the end of the data
  ASSERT_EQ(log.fifo_levels.size(), 1u);
  // The first edge's 20 frames were never read (no ISR): the FIFO holds both cycles' 40.
  EXPECT_EQ(log.fifo_levels[0], 40);
  // Without a CPU stamp the counter moves by whole periods: 2,400,000 cycles at 480 MHz.
  EXPECT_EQ(log.cycles[0], 2u * 2400000u);
  EXPECT_EQ(board.board().clock.uptime_us(), 10000u);
}

std::uint32_t g_stamp = 0;
std::uint32_t fake_stamp() { return g_stamp; }

TEST(ReplayBoard, InsideACycleTheClockAddsTheCpuTimeScaled) {
  VectorFeed feed(40, 0.0);
  ReplayBoardConfig cfg;
  cfg.cycles_per_second = 480000000u;
  cfg.stamp = &fake_stamp;
  cfg.cycles_per_stamp_num = 15u;  // 0.9375 cycles per tick
  cfg.cycles_per_stamp_den = 16u;
  g_stamp = 0x00FFFF00u;  // wraps during the cycle
  ReplayBoard board(cfg, feed);
  ASSERT_TRUE(board.board().cpu.wait_for_interrupt());
  EXPECT_EQ(board.board().clock.cycles(), 2400000u);
  g_stamp = (g_stamp + 1600u) & 0x00FFFFFFu;
  EXPECT_EQ(board.board().clock.cycles(), 2400000u + 1500u);
  ASSERT_TRUE(board.board().cpu.wait_for_interrupt());  // next edge: exactly one period later
  EXPECT_EQ(board.board().clock.cycles(), 4800000u);
}

TEST(ReplayBoard, TheMotionControllerAnswersBetweenCyclesWithTheLatchedEncoders) {
  VectorFeed feed(60, 0.5);  // outer encoder 0.5 deg per frame
  ReplayBoard board(ReplayBoardConfig(), feed);
  rins::hal::ByteStream& uart = board.board().motion_uart;
  ASSERT_TRUE(board.board().cpu.wait_for_interrupt());  // frames 0..19: last at 9.5 deg
  std::uint8_t line[m::kMaxLine];
  const int n = m::encode_simple('P', line, sizeof line);
  ASSERT_EQ(uart.write(line, static_cast<std::size_t>(n)), static_cast<std::size_t>(n));
  EXPECT_EQ(read_all(uart), "");  // the controller has not seen it yet
  ASSERT_TRUE(board.board().cpu.wait_for_interrupt());
  // Answered with the encoders of the last frame latched before it was served (frame 19).
  const std::string q = read_all(uart);
  m::Parser p;
  m::Message msg;
  bool got = false;
  for (char c : q) got = p.feed(static_cast<std::uint8_t>(c), &msg) || got;
  ASSERT_TRUE(got) << q;
  EXPECT_EQ(msg.type, 'Q');
  EXPECT_NEAR(static_cast<double>(msg.value[0]), 9.5e6, 1.0);
  EXPECT_EQ(msg.value[1], 0);
  EXPECT_EQ(board.motion().counters().position_requests, 1u);
}

std::string reply(rins::hal_replay::MotionResponder& r, const std::uint8_t* line, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) {
    std::uint8_t buf[m::kMaxLine];
    const int k = r.on_byte(line[i], buf, sizeof buf);
    out.append(reinterpret_cast<const char*>(buf), static_cast<std::size_t>(k));
  }
  return out;
}
m::Message parse(const std::string& s) {
  m::Parser p;
  m::Message msg;
  for (char c : s)
    if (p.feed(static_cast<std::uint8_t>(c), &msg)) return msg;
  return m::Message();
}

TEST(MotionResponder, AcksAMoveAndReportsDoneWhenTheEncodersReachTheTarget) {
  rins::hal_replay::MotionResponderConfig cfg;  // 20 deg/s^2
  rins::hal_replay::MotionResponder r(cfg);
  const double deg = kPi / 180.0;
  std::uint8_t line[m::kMaxLine];
  r.set_state(0.0, 0.0, 0.0);
  int n = m::encode_move(m::AxisId::kOuter, 90000000, 9000000, 1, line, sizeof line);
  m::Message a = parse(reply(r, line, n));
  EXPECT_EQ(a.type, 'A');
  EXPECT_EQ(a.value[0], 1);
  // Busy: a different move on the moving axis is refused with code 1; a rate of 0 with code 2.
  n = m::encode_move(m::AxisId::kOuter, 1000000, 9000000, 2, line, sizeof line);
  m::Message busy = parse(reply(r, line, n));
  EXPECT_EQ(busy.type, 'N');
  EXPECT_EQ(busy.value[1], 1);
  n = m::encode_move(m::AxisId::kInner, 1000000, 0, 3, line, sizeof line);
  EXPECT_EQ(parse(reply(r, line, n)).value[1], 2);
  // Expected end: 90 deg at 9 deg/s plus one ramp time (9 / 20 s) = 10.45 s.
  n = m::encode_status_request(m::AxisId::kOuter, line, sizeof line);
  r.set_state(10.3, 89.0 * deg, 0.0);
  m::Message t = parse(reply(r, line, n));
  EXPECT_EQ(t.type, 'T');
  EXPECT_EQ(t.value[1], static_cast<std::int64_t>(m::AxisState::kMoving));
  r.set_state(10.41, 90.0 * deg, 0.0);  // at the target, within 0.05 s of the expected end
  t = parse(reply(r, line, n));
  EXPECT_EQ(t.value[1], static_cast<std::int64_t>(m::AxisState::kDone));
  EXPECT_EQ(t.value[2], 1);
}

TEST(MotionResponder, ReportsAFaultWhenTheRecordingDoesNotMoveAsCommanded) {
  rins::hal_replay::MotionResponder r{rins::hal_replay::MotionResponderConfig()};
  std::uint8_t line[m::kMaxLine];
  r.set_state(20.0, 0.0, 0.0);
  int n = m::encode_move(m::AxisId::kInner, -180000000, 9000000, 7, line, sizeof line);
  EXPECT_EQ(parse(reply(r, line, n)).type, 'A');
  n = m::encode_status_request(m::AxisId::kInner, line, sizeof line);
  // Expected end 20 + 20.45 s; 3 s later without reaching -180 deg: fault.
  r.set_state(43.4, 0.0, 0.0);
  EXPECT_EQ(parse(reply(r, line, n)).value[1], static_cast<std::int64_t>(m::AxisState::kMoving));
  r.set_state(43.5, 0.0, 0.0);
  EXPECT_EQ(parse(reply(r, line, n)).value[1], static_cast<std::int64_t>(m::AxisState::kFault));
  EXPECT_EQ(r.counters().mismatches, 1u);
}

TEST(RamFlash, ProgramsErasedBytesOnlyAndErasesWholeSectors) {
  rins::hal_replay::RamFlash f;
  const std::uint8_t a[4] = {1, 2, 3, 4};
  std::uint8_t out[4] = {};
  EXPECT_EQ(f.program(4096u + 10u, a, 4u), rins::hal::FlashStatus::kOk);
  EXPECT_EQ(f.program(4096u + 12u, a, 4u), rins::hal::FlashStatus::kNotErased);
  EXPECT_EQ(f.read(4096u + 10u, out, 4u), rins::hal::FlashStatus::kOk);
  EXPECT_EQ(std::memcmp(out, a, 4), 0);
  EXPECT_EQ(f.erase_sector(1u), rins::hal::FlashStatus::kOk);
  EXPECT_EQ(f.read(4096u + 10u, out, 4u), rins::hal::FlashStatus::kOk);
  EXPECT_EQ(out[0], 0xFFu);
  EXPECT_EQ(f.erase_sector(f.sector_count()), rins::hal::FlashStatus::kRange);
  std::uint8_t page[257] = {};
  EXPECT_EQ(f.program(0u, page, 257u), rins::hal::FlashStatus::kRange);  // more than one page
}

}  // namespace
