// Test harness shared by the io tests: synthetic frames -> FpgaModel (faults) -> EmifLatchReader ->
// FrontEnd, cycle by cycle as the 200 Hz ISR does, and the long pulse-accounting run.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

#include "hal_emu/fpga_model.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "synth_frames.h"

namespace rins::test {

// Harness: synthetic frames -> FpgaModel (faults) -> EmifLatchReader -> FrontEnd, cycle by cycle
// (20 latches, one poll + take, as the 200 Hz ISR does).
struct Chain {
  SynthConfig sc;
  std::unique_ptr<SynthFrames> src;
  hal_emu::FpgaModel fpga;
  io::EmifLatchReader reader{fpga};
  io::FrontEnd fe;
  std::vector<io::AlignedCycle> out;
  explicit Chain(SynthConfig c = SynthConfig(), int depth = 64,
                 SynthFrames::IncFn inc = nullptr) : sc(c), fpga(depth) {
    if (!inc) {
      inc = [](std::int64_t n, Vec3* dth, Vec3* dv) {
        const double t = static_cast<double>(n) * 250e-6;
        *dth = Vec3(1e-5 * std::sin(3.0 * t) + 2e-6, 3e-6 * std::cos(1.3 * t), 8e-5) ;
        *dv = Vec3(1e-3 * std::sin(2.0 * t), 4e-4 + 1e-4 * std::cos(7.0 * t), 2.45e-3);
      };
    }
    src = std::make_unique<SynthFrames>(sc, inc);
    fpga.set_source(src.get());
    io::FrontEndConfig fc;
    fc.piga_counter_bits = sc.counter_bits;
    fc.fog_lsb_rad = sc.fog_lsb_rad;
    for (double& l : fc.piga_lsb_mps) l = sc.piga_lsb_mps;
    const std::int32_t half = static_cast<std::int32_t>((std::int64_t{1} << (sc.counter_bits - 1)) - 1);
    fc.max_pulses_per_sample = half < 2000 ? half : 2000;
    EXPECT_TRUE(fe.configure(fc));
  }
  void cycle(bool do_poll = true) {
    for (int i = 0; i < io::kSamplesPerCycle; ++i) fpga.latch();
    if (!do_poll) return;
    reader.poll();
    // As the firmware's ISR: one cycle, two when a backlog of two whole cycles is buffered.
    const int n = reader.ready_cycles() >= 2 ? 2 : 1;
    for (int k = 0; k < n; ++k) {
      io::Slot s[io::kSamplesPerCycle];
      const std::uint16_t tf = reader.take_cycle(s);
      io::AlignedCycle c;
      fe.process(s, tf, &c);
      out.push_back(c);
    }
  }
  void run(int cycles) {
    for (int k = 0; k < cycles; ++k) cycle();
  }
  // Every pulse counted is handed out, still in the delay line or credit of a forward jump; beyond
  // them only the pulses extrapolated over stalls (0 when frames were only lost).
  void expect_pulses_conserved() const {
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(fe.piga_total_out(i) + fe.piga_in_line(i) + fe.piga_credit(i),
                fe.piga_counted(i) + fe.piga_extrapolated(i))
          << i;
  }
  std::int64_t pulses_emitted_by_source_up_to(std::uint64_t frames, int axis) const {
    std::int64_t s = 0;
    for (std::uint64_t n = 1; n < frames; ++n) s += src->pulses(axis)[n];  // frame 0 sets the reference
    return s;
  }
};

// 1 h of pulse accounting (14.4 million samples) with wrap-around, random gaps and repeats: zero lost.
inline void run_accounting(double seconds, int bits, double max_rate) {
  SynthConfig sc;
  sc.keep_pulses = false;
  sc.counter_bits = bits;
  sc.piga_lsb_mps = 1e-5;
  std::mt19937_64 rng(3);
  auto inc = [max_rate](std::int64_t n, Vec3* dth, Vec3* dv) {
    const double t = static_cast<double>(n) * 250e-6;
    *dth = Vec3(1e-6, 0.0, 0.0);
    const double a = max_rate * 1e-5;  // pulses/sample -> m/s
    *dv = Vec3(a * std::sin(0.01 * t), a * std::cos(0.37 * t), a * (0.5 + 0.5 * std::sin(1.7 * t)));
  };
  Chain c(sc, 64, inc);
  io::FrontEndConfig fc = c.fe.config();
  fc.max_pulses_per_sample = static_cast<std::int32_t>(max_rate) + 2;
  ASSERT_TRUE(c.fe.configure(fc));
  const int cycles = static_cast<int>(seconds * 200.0);
  std::uniform_int_distribution<int> pick(0, 999);
  for (int k = 0; k < cycles; ++k) {
    if (pick(rng) == 0) c.fpga.faults().drop.insert(static_cast<std::uint64_t>(k) * 20 + 20 + pick(rng) % 20);
    if (pick(rng) == 1) c.fpga.faults().repeat.insert(static_cast<std::uint64_t>(k) * 20 + 20 + pick(rng) % 20);
    c.cycle();
    if (c.out.size() > 4) c.out.clear();
  }
  const std::uint64_t frames = static_cast<std::uint64_t>(cycles) * 20;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.src->frames(), frames);
    EXPECT_EQ(c.fe.piga_counted(i), c.src->pulse_total_after_first(i)) << "axis " << i;
    EXPECT_EQ(c.fe.piga_total_out(i) + c.fe.piga_in_line(i), c.fe.piga_counted(i));
  }
  EXPECT_GT(c.reader.counters().missing, 0u);
  EXPECT_GT(c.reader.counters().repeats, 0u);
}


}  // namespace rins::test
