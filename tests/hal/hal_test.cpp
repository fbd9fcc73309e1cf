// hal/emu: virtual clock, FPGA register semantics, flash rules and power cuts, UART timing, the
// motion-controller protocol (including garbage byte streams).
#include <gtest/gtest.h>

#include <random>

#include "../io/synth_frames.h"
#include "hal/fpga_regs.h"
#include "hal/motion_protocol.h"
#include "hal_emu/emu_board.h"
#include "hal_emu/emu_flash.h"
#include "hal_emu/fpga_model.h"
#include "hal_emu/virtual_clock.h"

using namespace rins;
namespace fpga = rins::hal::fpga;
namespace mp = rins::hal::motion;

TEST(VirtualClock, RunsEventsInTimeThenSchedulingOrderAndJumps) {
  hal_emu::VirtualClock c;
  std::vector<int> order;
  c.schedule_at(300, [&] { order.push_back(3); });
  c.schedule_at(100, [&] { order.push_back(1); });
  c.schedule_at(100, [&] { order.push_back(2); });
  c.schedule_at(50, [&] { c.schedule_in(10, [&] { order.push_back(0); }); });
  c.run_until(200);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(c.now_ns(), 200u);
  ASSERT_TRUE(c.run_next());
  EXPECT_EQ(c.now_ns(), 300u);
  EXPECT_FALSE(c.run_next());
}

// The timer slot (the 4 kHz latch) is ordered with the queue by time, then by scheduling order.
TEST(VirtualClock, TimerSlotRunsInTimeThenSchedulingOrderWithTheQueue) {
  hal_emu::VirtualClock c;
  std::vector<int> order;
  struct Ctx {
    std::vector<int>* order;
    hal_emu::VirtualClock* c;
    int fired = 0;
  } ctx{&order, &c};
  auto tick = [](void* p) {
    Ctx* x = static_cast<Ctx*>(p);
    x->order->push_back(100 + x->fired);
    if (++x->fired < 3) x->c->schedule_timer_in(100, +[](void* q) {
      Ctx* y = static_cast<Ctx*>(q);
      y->order->push_back(100 + y->fired);
      ++y->fired;
    }, p);
  };
  c.schedule_at(100, [&] { order.push_back(1); });   // before the timer at 100: scheduled first
  c.schedule_timer_at(100, tick, &ctx);
  c.schedule_at(100, [&] { order.push_back(2); });   // after it at the same time
  c.schedule_at(150, [&] { order.push_back(3); });
  EXPECT_EQ(c.next_event_ns(), 100u);
  c.run_until(1000);
  EXPECT_EQ(order, (std::vector<int>{1, 100, 2, 3, 101}));
  EXPECT_EQ(c.now_ns(), 1000u);
  EXPECT_TRUE(c.empty());
  EXPECT_EQ(c.next_event_ns(), UINT64_MAX);
}

struct Counting final : hal_emu::FrameSource {
  test::SynthFrames s{test::SynthConfig(), test::static_level_imu(0.5)};
  bool next(std::uint8_t out[kFrameBytes]) override { return s.next(out); }
};

TEST(FpgaModel, RegistersFollowTheDocumentedSemantics) {
  Counting src;
  hal_emu::FpgaModel m(4);
  m.set_source(&src);
  EXPECT_EQ(m.read16(fpga::kRegId), fpga::kFpgaId);
  EXPECT_EQ(m.read16(fpga::kRegFifoDepth), 4);
  EXPECT_EQ(m.read16(fpga::kRegFifoLevel), 0);
  for (int i = 0; i < 3; ++i) m.latch();
  EXPECT_EQ(m.read16(fpga::kRegFifoLevel), 3);
  EXPECT_TRUE(m.read16(fpga::kRegStatus) & fpga::kStatusNotEmpty);
  // Window = head frame; re-reading gives the same words until POP.
  const std::uint16_t w1 = m.read16(fpga::kRegWindow + 1);  // seq of frame 0
  EXPECT_EQ(w1, 0);
  EXPECT_EQ(m.read16(fpga::kRegWindow + 1), 0);
  m.write16(fpga::kRegCtrl, fpga::kCtrlPop);
  EXPECT_EQ(m.read16(fpga::kRegWindow + 1), 1);
  // Overflow: 2 in FIFO + 5 latched into depth 4 -> 3 dropped; STATUS.OVERFLOW and DROP_COUNT are
  // clear-on-read.
  for (int i = 0; i < 5; ++i) m.latch();
  EXPECT_EQ(m.read16(fpga::kRegFifoLevel), 4);
  std::uint16_t st = m.read16(fpga::kRegStatus);
  EXPECT_TRUE(st & fpga::kStatusOverflow);
  EXPECT_FALSE(m.read16(fpga::kRegStatus) & fpga::kStatusOverflow);
  EXPECT_EQ(m.read16(fpga::kRegDropCount), 3);
  EXPECT_EQ(m.read16(fpga::kRegDropCount), 0);
  // FIFO reset empties; the window then reads zero.
  m.write16(fpga::kRegCtrl, fpga::kCtrlFifoReset);
  EXPECT_EQ(m.read16(fpga::kRegFifoLevel), 0);
  EXPECT_EQ(m.read16(fpga::kRegWindow), 0);
  // The next frame that enters after an overflow carries the frame flag.
  for (int i = 0; i < 5; ++i) m.latch();  // 4 in, 1 dropped
  for (int i = 0; i < 4; ++i) m.write16(fpga::kRegCtrl, fpga::kCtrlPop);
  m.latch();
  std::uint8_t b[kFrameBytes];
  for (int w = 0; w < 32; ++w) {
    const std::uint16_t v = m.read16(static_cast<std::uint16_t>(fpga::kRegWindow + w));
    b[2 * w] = static_cast<std::uint8_t>(v);
    b[2 * w + 1] = static_cast<std::uint8_t>(v >> 8);
  }
  FpgaFrame f;
  ASSERT_EQ(decode_frame(b, &f), FrameDecode::kOk);
  EXPECT_TRUE(f.flags & kFlagFifoOverflow);
}

TEST(EmuFlash, RefusesSecondProgramWithoutErase) {
  hal_emu::EmuFlash fl(4096, 4, 256);
  const std::uint8_t a[4] = {1, 2, 3, 4};
  EXPECT_EQ(fl.program(100, a, 4), hal::FlashStatus::kOk);
  EXPECT_EQ(fl.program(102, a, 4), hal::FlashStatus::kNotErased);
  std::uint8_t r[6];
  fl.read(100, r, 6);
  EXPECT_EQ(r[2], 3);
  EXPECT_EQ(r[4], 0xFF);  // nothing of the refused program was written
  EXPECT_EQ(fl.refused_double_program(), 1u);
  EXPECT_EQ(fl.erase_sector(0), hal::FlashStatus::kOk);
  EXPECT_EQ(fl.program(102, a, 4), hal::FlashStatus::kOk);
  std::vector<std::uint8_t> page(200, 0x5A);
  EXPECT_EQ(fl.program(4000, page.data(), 200), hal::FlashStatus::kOk);  // a page inside sector 0
  EXPECT_EQ(fl.program(16380, page.data(), 8), hal::FlashStatus::kRange);
  std::vector<std::uint8_t> big(300, 0);
  EXPECT_EQ(fl.program(8192, big.data(), 300), hal::FlashStatus::kRange);  // larger than a page
}

TEST(EmuFlash, PowerCutLeavesAPartialOperationAndBlocksTheRest) {
  hal_emu::EmuFlash fl(4096, 4, 256);
  std::vector<std::uint8_t> d(256, 0x00);
  fl.cut_power_at_operation(1, 99);
  EXPECT_EQ(fl.program(0, d.data(), 256), hal::FlashStatus::kOk);         // op 0
  EXPECT_EQ(fl.program(256, d.data(), 256), hal::FlashStatus::kPowerLost); // op 1: cut
  EXPECT_EQ(fl.program(512, d.data(), 256), hal::FlashStatus::kPowerLost);
  EXPECT_FALSE(fl.powered());
  fl.power_on();
  std::vector<std::uint8_t> r(256);
  fl.read(256, r.data(), 256);
  int zero = 0;
  for (auto v : r) zero += v == 0 ? 1 : 0;
  EXPECT_LT(zero, 256);  // partial
  fl.read(512, r.data(), 256);
  for (auto v : r) EXPECT_EQ(v, 0xFF);
}

TEST(MotionProtocol, EncodesAndParsesEveryMessage) {
  std::uint8_t line[mp::kMaxLine];
  const int n = mp::encode_move(mp::AxisId::kInner, -90000000, 20000000, 7, line, sizeof line);
  ASSERT_GT(n, 0);
  EXPECT_EQ(std::string(reinterpret_cast<char*>(line), static_cast<std::size_t>(n)).substr(0, 23),
            "$M,I,-90000000,20000000");
  mp::Parser p;
  mp::Message m;
  bool got = false;
  for (int i = 0; i < n; ++i) got = p.feed(line[i], &m) || got;
  ASSERT_TRUE(got);
  EXPECT_EQ(m.type, 'M');
  EXPECT_EQ(m.n_fields, 4);
  EXPECT_EQ(m.letter[0], 'I');
  EXPECT_EQ(m.value[1], -90000000);
  EXPECT_EQ(m.value[2], 20000000);
  EXPECT_EQ(m.value[3], 7);
}

TEST(MotionProtocol, GarbageStreamNeverCrashesAndValidLinesSurvive) {
  std::mt19937 rng(5);
  mp::Parser p;
  std::uint8_t line[mp::kMaxLine];
  const int n = mp::encode_simple('P', line, sizeof line);
  int valid_sent = 0, valid_got = 0;
  for (int k = 0; k < 20000; ++k) {
    const int len = static_cast<int>(rng() % 80);
    for (int i = 0; i < len; ++i) {
      const std::uint8_t b = static_cast<std::uint8_t>(rng() % 7 == 0 ? '$' : rng());
      mp::Message m;
      p.feed(b, &m);
    }
    mp::Message m;
    p.feed('\n', &m);  // end whatever line the garbage started
    for (int i = 0; i < n; ++i)
      if (p.feed(line[i], &m) && m.type == 'P') ++valid_got;
    ++valid_sent;
  }
  EXPECT_EQ(valid_got, valid_sent);
  EXPECT_GT(p.errors(), 1000u);
  // Bit flips are rejected by the checksum.
  std::uint8_t bad[mp::kMaxLine];
  const int nb = mp::encode_move(mp::AxisId::kOuter, 5, 6, 1, bad, sizeof bad);
  bad[5] ^= 0x01;
  mp::Message m;
  bool got = false;
  const std::uint32_t before = p.counters().bad_checksum;
  for (int i = 0; i < nb; ++i) got = p.feed(bad[i], &m) || got;
  EXPECT_FALSE(got);
  EXPECT_EQ(p.counters().bad_checksum, before + 1);
}

struct Sink final : hal_emu::MotionSink {
  int calls = 0;
  double angle = 0.0, rate = 0.0, t0 = 0.0;
  double command_move(mp::AxisId, double a, double r, double t) override {
    ++calls;
    angle = a;
    rate = r;
    t0 = t;
    return t + std::fabs(a) / r + 1.0;
  }
};

TEST(EmuBoard, UartBytesTakeTheirBaudTimeAndTheControllerAcks) {
  Counting src;
  hal_emu::EmuBoard board;
  Sink sink;
  board.set_motion_sink(&sink);
  board.set_frame_source(&src);
  board.start();
  board.charge(1'000'000);
  std::uint8_t line[mp::kMaxLine];
  const int n = mp::encode_move(mp::AxisId::kOuter, 90000000, 20000000, 3, line, sizeof line);
  const std::uint64_t t_send = board.clock().now_ns();
  ASSERT_EQ(board.hal().motion_uart.write(line, static_cast<std::size_t>(n)), static_cast<std::size_t>(n));
  // The command arrives after n bytes * 86.8 us; the ack (6 bytes "$A,3*HH\n" = 8) after latency.
  std::vector<std::uint8_t> rx;
  std::uint64_t t_ack = 0;
  for (int i = 0; i < 2000 && t_ack == 0; ++i) {
    board.charge(10'000);
    std::uint8_t b[16];
    const std::size_t k = board.hal().motion_uart.read(b, sizeof b);
    rx.insert(rx.end(), b, b + k);
    if (!rx.empty() && rx.back() == '\n') t_ack = board.clock().now_ns();
  }
  ASSERT_GT(t_ack, 0u);
  const double byte_s = 10.0 / 115200.0;
  const double expect_s = (n + 8) * byte_s + 500e-6;
  EXPECT_NEAR((t_ack - t_send) * 1e-9, expect_s, 20e-6);
  EXPECT_EQ(std::string(rx.begin(), rx.begin() + 4), "$A,3");
  EXPECT_EQ(sink.calls, 1);
  EXPECT_NEAR(sink.angle, 3.14159265358979 / 2, 1e-9);
  EXPECT_NEAR(sink.rate, 20.0 * 3.14159265358979 / 180.0, 1e-9);
}

TEST(EmuBoard, StalledAxisReportsFaultAfterTheTimeout) {
  Counting src;
  hal_emu::EmuBoard board;
  Sink sink;
  board.set_motion_sink(&sink);
  board.motion_controller().set_stalled(mp::AxisId::kOuter, true);
  board.set_frame_source(&src);
  board.start();
  std::uint8_t line[mp::kMaxLine];
  const int n = mp::encode_move(mp::AxisId::kOuter, 90000000, 20000000, 1, line, sizeof line);
  board.hal().motion_uart.write(line, static_cast<std::size_t>(n));
  board.charge(100'000'000);
  EXPECT_EQ(sink.calls, 0);  // stalled: the gimbal never moves
  EXPECT_EQ(board.motion_controller().state(mp::AxisId::kOuter), mp::AxisState::kMoving);
  board.charge(9'000'000'000ull);
  EXPECT_EQ(board.motion_controller().state(mp::AxisId::kOuter), mp::AxisState::kFault);
}

TEST(EmuBoard, WatchdogResetsTheBoardWhenNotKicked) {
  Counting src;
  hal_emu::EmuBoard board;
  board.set_frame_source(&src);
  board.start();
  board.hal().watchdog.start(10);
  for (int i = 0; i < 5; ++i) {
    board.charge(8'000'000);  // 8 ms < 10 ms: kicked in time
    board.hal().watchdog.kick();
  }
  EXPECT_FALSE(board.shut_down());
  EXPECT_FALSE(board.hal().watchdog.caused_last_reset());
  board.charge(10'500'000);
  EXPECT_TRUE(board.shut_down());
  EXPECT_TRUE(board.hal().watchdog.caused_last_reset());
  EXPECT_EQ(board.counters().watchdog_resets, 1u);
}
