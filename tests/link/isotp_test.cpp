// ISO-TP: two endpoints wired back to back over a simulated bus; single and multi-frame messages up to
// 4095 bytes, block size and STmin honoured, sequence errors and timeouts detected.
#include <gtest/gtest.h>

#include <deque>
#include <random>
#include <vector>

#include "link/isotp.h"

using namespace rins::link;

namespace {
// Moves frames between a and b until both are idle; returns the number of bus frames and the time.
struct Bus {
  IsoTp a{0x7E0, 0x7E8}, b{0x7E8, 0x7E0, 4, 2};  // b asks for blocks of 4 frames, STmin 2 ms
  std::uint64_t t_us = 0;
  int frames = 0;
  std::vector<CanFrame> log;
  void run(int max_steps = 100000) {
    for (int i = 0; i < max_steps; ++i) {
      CanFrame f;
      bool any = false;
      if (a.poll_tx(&f, t_us)) {
        log.push_back(f);
        b.on_frame(f, t_us);
        any = true;
        ++frames;
      }
      if (b.poll_tx(&f, t_us)) {
        log.push_back(f);
        a.on_frame(f, t_us);
        any = true;
        ++frames;
      }
      if (!any && !a.tx_busy() && !b.tx_busy()) return;
      t_us += 100;  // 100 us per bus slot
    }
  }
};
}  // namespace

TEST(IsoTp, SingleAndMultiFrameRoundTrip) {
  std::mt19937 rng(1);
  for (std::size_t n : {1u, 7u, 8u, 13u, 62u, 63u, 1038u, 4095u}) {
    Bus bus;
    std::vector<std::uint8_t> m(n);
    for (auto& x : m) x = static_cast<std::uint8_t>(rng());
    ASSERT_TRUE(bus.a.send(m.data(), n, 0));
    bus.run();
    std::vector<std::uint8_t> got(4095);
    std::size_t len = 0;
    ASSERT_TRUE(bus.b.take_rx(got.data(), got.size(), &len)) << n;
    got.resize(len);
    EXPECT_EQ(got, m);
    // frame count: SF, or FF + ceil((n-6)/7) CF + one FC per block of 4 CF (the first after FF)
    const int cfs = n <= 7 ? 0 : static_cast<int>((n - 6 + 6) / 7);
    const int fcs = n <= 7 ? 0 : 1 + (cfs - 1) / 4;
    EXPECT_EQ(bus.frames, n <= 7 ? 1 : 1 + cfs + fcs) << n;
    for (const auto& f : bus.log) EXPECT_EQ(f.dlc, 8);
  }
}

TEST(IsoTp, HonoursStMin) {
  Bus bus;
  std::vector<std::uint8_t> m(300, 0x42);
  ASSERT_TRUE(bus.a.send(m.data(), m.size(), 0));
  bus.run();
  // 294 bytes in CFs = 42 CFs in blocks of 4 (11 blocks, the last of 2); inside a block each CF waits
  // STmin = 2 ms after the previous one, a flow-control frame restarts the block: 10*3 + 1 = 31 gaps.
  // Without STmin the 53 frames would take about 5.3 ms at 100 us per bus slot.
  EXPECT_GE(bus.t_us, 31u * 2000u);
  EXPECT_LT(bus.t_us, 31u * 2000u + 53u * 100u);
  std::uint8_t out[400];
  std::size_t n = 0;
  EXPECT_TRUE(bus.b.take_rx(out, sizeof out, &n));
  EXPECT_EQ(n, 300u);
}

TEST(IsoTp, SequenceErrorAndTimeoutAbort) {
  IsoTp rx(0x7E8, 0x7E0);
  CanFrame ff;
  ff.id = 0x7E0;
  ff.dlc = 8;
  ff.data[0] = 0x10;
  ff.data[1] = 20;  // 20 bytes
  rx.on_frame(ff, 0);
  CanFrame fc;
  ASSERT_TRUE(rx.poll_tx(&fc, 0));
  EXPECT_EQ(fc.data[0], 0x30);
  CanFrame cf = ff;
  cf.data[0] = 0x22;  // sequence 2 instead of 1
  rx.on_frame(cf, 1000);
  EXPECT_EQ(rx.stats().sequence_errors, 1u);
  std::uint8_t out[32];
  std::size_t n = 0;
  EXPECT_FALSE(rx.take_rx(out, sizeof out, &n));
  // a first frame whose sender then goes silent: N_Cr timeout after 1 s
  rx.on_frame(ff, 2000000);
  rx.poll_tx(&fc, 2000000);
  rx.on_frame(CanFrame{}, 2000000 + IsoTp::kTimeoutUs + 1);
  EXPECT_EQ(rx.stats().timeouts, 1u);
  // a sender that never gets flow control: N_Bs timeout, then it is free again
  IsoTp tx(0x7E0, 0x7E8);
  std::vector<std::uint8_t> m(100, 1);
  ASSERT_TRUE(tx.send(m.data(), m.size(), 0));
  ASSERT_TRUE(tx.poll_tx(&ff, 0));
  EXPECT_TRUE(tx.tx_busy());
  EXPECT_FALSE(tx.send(m.data(), m.size(), 0));
  EXPECT_FALSE(tx.poll_tx(&ff, IsoTp::kTimeoutUs + 1));
  EXPECT_FALSE(tx.tx_busy());
  EXPECT_EQ(tx.stats().timeouts, 1u);
}
