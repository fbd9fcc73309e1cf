// firmware/io: pulse counter wrap-around and exact accounting, latch reader anomalies (each bad-input
// case separately: detected, counted, flagged, handled by the documented rule), FOG delay line.
#include <gtest/gtest.h>

#include <random>

#include "chain.h"
#include "hal_emu/fpga_model.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "io/pulse_counter.h"

using namespace rins;
using rins::test::SynthConfig;
using rins::test::SynthFrames;
using rins::test::Chain;

// ---------------------------------------------------------------------------------------------
TEST(PulseCounter, RefusesWidthOutside8To32) {
  io::PulseCounter c;
  EXPECT_FALSE(c.configure(7));
  EXPECT_FALSE(c.configure(33));
  EXPECT_TRUE(c.configure(8));
  EXPECT_TRUE(c.configure(32));
}

TEST(PulseCounter, WrapAroundAtEveryWidthIsExact) {
  std::mt19937_64 rng(42);
  for (int w = 8; w <= 32; ++w) {
    io::PulseCounter c;
    ASSERT_TRUE(c.configure(w));
    const std::int64_t lim = c.max_unambiguous();
    EXPECT_EQ(lim, (std::int64_t{1} << (w - 1)) - 1);
    const std::uint64_t mask = w == 32 ? 0xFFFFFFFFull : ((1ull << w) - 1ull);
    // Start near the top so the first steps wrap, then random steps up to the full half range,
    // including the extremes +-lim.
    std::int64_t truth = static_cast<std::int64_t>(mask) - 3;
    c.update(static_cast<std::uint32_t>(static_cast<std::uint64_t>(truth) & mask));
    std::int64_t sum = 0;
    std::uniform_int_distribution<std::int64_t> d(-lim, lim);
    int wraps = 0;
    for (int k = 0; k < 20000; ++k) {
      const std::int64_t step = k == 0 ? lim : (k == 1 ? -lim : (k == 2 ? lim : d(rng)));
      const std::int64_t before = truth;
      truth += step;
      if ((static_cast<std::uint64_t>(before) & ~mask) != (static_cast<std::uint64_t>(truth) & ~mask)) ++wraps;
      const std::int64_t got = c.update(static_cast<std::uint32_t>(static_cast<std::uint64_t>(truth) & mask));
      ASSERT_EQ(got, step) << "width " << w << " step " << k;
      sum += step;
    }
    EXPECT_EQ(c.total(), sum) << "width " << w;
    EXPECT_GT(wraps, 100) << "width " << w;
  }
}

TEST(PulseCounter, UpperBitsAreFlaggedAndIgnored) {
  io::PulseCounter c;
  c.configure(12);
  c.update(0x0FF0u);
  bool upper = false;
  EXPECT_EQ(c.update(0xF0000FF5u, &upper), 5);
  EXPECT_TRUE(upper);
}

TEST(FrontEnd, CleanStreamAlignsFogWithPigaAndKeepsEveryPulse) {
  Chain c;
  c.run(50);
  // Cycle 0: 16 samples priming (FOG delay), invalid. Later cycles: valid, no flags.
  EXPECT_TRUE(c.out[0].flags & io::kCyclePriming);
  EXPECT_FALSE(c.out[0].valid());
  for (std::size_t k = 1; k < c.out.size(); ++k) ASSERT_EQ(c.out[k].flags, 0u) << k;
  // Alignment: aligned sample j of cycle k carries the FOG count of true sample n and the PIGA pulses
  // of the same sample n = 20 k + j - 16.
  // Compare with the source's own quantization of sample n.
  for (int k = 2; k < 50; ++k)
    for (int j = 0; j < io::kSamplesPerCycle; ++j) {
      const std::int64_t n = 20 * k + j - 16;
      const io::AlignedSample& s = c.out[k].s[j];
      EXPECT_EQ(s.seq, static_cast<std::uint16_t>(n));
      EXPECT_EQ(s.time_us, static_cast<std::uint32_t>((n + 1) * 250));
      for (int i = 0; i < 3; ++i) EXPECT_EQ(s.piga_pulses[i], c.src->pulses(i)[n]);
    }
  const io::ReaderCounters& rc = c.reader.counters();
  EXPECT_EQ(rc.frames_accepted, 1000u);
  EXPECT_EQ(rc.missing, 0u);
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(1000, i));
}

TEST(FrontEnd, FogCountsAreDelayedBySixteenSamples) {
  // A FOG step at sample 100 and a PIGA step at sample 100 must come out in the same aligned sample.
  SynthConfig sc;
  auto inc = [](std::int64_t n, Vec3* dth, Vec3* dv) {
    *dth = Vec3::Zero();
    *dv = Vec3::Zero();
    if (n == 100) {
      (*dth)[2] = 1000 * 4.84813681109536e-9;
      (*dv)[1] = 77e-5;
    }
  };
  Chain c(sc, 64, inc);
  c.run(10);
  int found = 0;
  for (const auto& cy : c.out)
    for (const auto& s : cy.s)
      if (s.fog_counts[2] != 0 || s.piga_pulses[1] != 0) {
        ++found;
        EXPECT_EQ(s.fog_counts[2], 1000);
        EXPECT_EQ(s.piga_pulses[1], 77);
        EXPECT_EQ(s.seq, 100);
      }
  EXPECT_EQ(found, 1);
}

TEST(LatchReader, DroppedFrameIsBridgedFlaggedAndLosesNoPulse) {
  Chain c;
  c.fpga.faults().drop = {205};
  c.run(30);
  EXPECT_EQ(c.reader.counters().missing, 1u);
  // Frame 205 is cycle 10 slot 5; its PIGA entry comes out 16 samples later (cycle 11), its FOG slot
  // in cycle 10 (aligned sample 189).
  EXPECT_TRUE(c.out[10].flags & io::kCycleBridged);
  EXPECT_TRUE(c.out[10].valid());  // 1 bridged <= 4: valid
  EXPECT_TRUE(c.out[11].flags & io::kCycleBridged);
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(600, i));
  // The two samples sharing the gap (205 missing, 206 carries both) sum to the true pulses.
  for (int i = 0; i < 3; ++i) {
    const auto& s = c.out[11].s;  // aligned j = 205 + 16 - 220 = 1 and 2
    EXPECT_EQ(s[1].piga_pulses[i] + s[2].piga_pulses[i], c.src->pulses(i)[205] + c.src->pulses(i)[206]);
  }
}

TEST(LatchReader, MoreMissingThanTheBridgeLimitMarksTheCycleInvalid) {
  Chain c;
  c.fpga.faults().drop = {300, 301, 302, 303, 304, 305};
  c.run(30);
  EXPECT_EQ(c.reader.counters().missing, 6u);
  // Cycle 15 holds the 6 held FOG samples (aligned 284..289) and 4 of the 6 bridged PIGA samples
  // (300..303): 10 > 4 -> invalid. Cycle 16 has the other 2 PIGA samples: valid, flagged.
  EXPECT_FALSE(c.out[15].valid());
  EXPECT_EQ(c.out[15].n_bridged, 10);
  EXPECT_TRUE(c.out[16].valid());
  EXPECT_EQ(c.out[16].n_bridged, 2);
  EXPECT_EQ(c.fe.counters().invalid_cycles, 2u);  // priming + cycle 15
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(600, i));
}

TEST(LatchReader, RepeatedFrameIsDroppedAndCounted) {
  Chain clean, c;
  c.fpga.faults().repeat = {77};
  clean.run(20);
  c.run(20);
  EXPECT_EQ(c.reader.counters().repeats, 1u);
  EXPECT_EQ(c.reader.counters().missing, 0u);
  for (std::size_t k = 0; k < c.out.size(); ++k)
    for (int j = 0; j < io::kSamplesPerCycle; ++j)
      for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(c.out[k].s[j].piga_pulses[i], clean.out[k].s[j].piga_pulses[i]);
        ASSERT_EQ(c.out[k].s[j].fog_counts[i], clean.out[k].s[j].fog_counts[i]);
      }
}

TEST(LatchReader, OutOfOrderWithinACycleIsReorderedExactly) {
  Chain clean, c;
  c.fpga.faults().swap_with_next = {83};
  clean.run(20);
  c.run(20);
  EXPECT_EQ(c.reader.counters().reordered, 1u);
  EXPECT_EQ(c.reader.counters().missing, 0u);
  for (std::size_t k = 0; k < c.out.size(); ++k) {
    EXPECT_EQ(c.out[k].flags, clean.out[k].flags);
    for (int j = 0; j < io::kSamplesPerCycle; ++j)
      for (int i = 0; i < 3; ++i) ASSERT_EQ(c.out[k].s[j].piga_pulses[i], clean.out[k].s[j].piga_pulses[i]);
  }
}

TEST(LatchReader, OutOfOrderAcrossTheCycleEdgeIsLateBridgedAndLosesNoPulse) {
  Chain c;
  c.fpga.faults().swap_with_next = {99};  // last sample of cycle 4 arrives after the first of cycle 5
  c.run(20);
  EXPECT_EQ(c.reader.counters().late, 1u);
  EXPECT_EQ(c.reader.counters().missing, 1u);
  EXPECT_TRUE(c.out[4].flags & io::kCycleBridged);
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(400, i));
}

TEST(LatchReader, FifoOverflowIsDetectedFromStatusAndFrameFlag) {
  Chain c(SynthConfig(), 30);
  c.run(5);
  c.cycle(false);  // the ISR misses one poll: 40 frames into a 30-frame FIFO, 10 dropped
  c.run(10);
  const io::ReaderCounters& rc = c.reader.counters();
  EXPECT_EQ(rc.overflow_events, 1u);
  EXPECT_EQ(rc.fpga_dropped, 10u);
  EXPECT_EQ(c.fpga.counters().overflow_drops, 10u);
  bool flagged = false, invalid = false;
  for (const auto& cy : c.out) {
    flagged = flagged || (cy.flags & io::kCycleOverflow);
    invalid = invalid || !cy.valid();
  }
  EXPECT_TRUE(flagged);
  EXPECT_TRUE(invalid);
  // Clear-on-read: a second STATUS read shows no overflow.
  EXPECT_EQ(c.fpga.read16(hal::fpga::kRegStatus) & hal::fpga::kStatusOverflow, 0);
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(320, i));
}

TEST(LatchReader, BadCheckWordIsDroppedCountedAndBridged) {
  Chain c;
  c.fpga.faults().corrupt_check = {150};
  c.run(20);
  EXPECT_EQ(c.reader.counters().bad_check, 1u);
  EXPECT_EQ(c.reader.counters().missing, 1u);
  EXPECT_TRUE(c.out[7].flags & io::kCycleBridged);
  c.expect_pulses_conserved();
}

TEST(LatchReader, TransientBadReadIsRecoveredByReRead) {
  Chain clean, c;
  c.fpga.faults().corrupt_read_once = {150};
  clean.run(20);
  c.run(20);
  EXPECT_EQ(c.reader.counters().check_recovered, 1u);
  EXPECT_EQ(c.reader.counters().missing, 0u);
  for (std::size_t k = 1; k < c.out.size(); ++k) EXPECT_EQ(c.out[k].flags, 0u);
}

TEST(LatchReader, TornReadIsRecoveredByReRead) {
  Chain clean, c;
  c.fpga.faults().torn_once = {45, 160, 161};
  clean.run(20);
  c.run(20);
  EXPECT_EQ(c.reader.counters().torn_recovered, 3u);
  EXPECT_EQ(c.reader.counters().missing, 0u);
  for (std::size_t k = 0; k < c.out.size(); ++k)
    for (int j = 0; j < io::kSamplesPerCycle; ++j)
      for (int i = 0; i < 3; ++i) ASSERT_EQ(c.out[k].s[j].fog_counts[i], clean.out[k].s[j].fog_counts[i]);
}

TEST(LatchReader, PersistentlyTornFrameIsDroppedAndBridged) {
  Chain c;
  c.fpga.faults().torn_always = {160};
  c.run(20);
  EXPECT_EQ(c.reader.counters().torn_lost, 1u);
  EXPECT_EQ(c.reader.counters().missing, 1u);
  c.expect_pulses_conserved();
}

TEST(LatchReader, LongGapInvalidatesCyclesAndStillCountsEveryPulse) {
  Chain c;
  for (std::uint64_t n = 400; n < 520; ++n) c.fpga.faults().drop.insert(n);  // 120 samples lost
  c.run(40);
  EXPECT_EQ(c.reader.counters().missing, 120u);
  EXPECT_EQ(c.reader.counters().resyncs, 0u);  // time went on: the frames after the gap fit
  int invalid = 0;
  for (const auto& cy : c.out) invalid += cy.valid() ? 0 : 1;
  EXPECT_EQ(invalid, 1 + 7);  // priming + the cycles holding the gap
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(800, i));
}

TEST(LatchReader, SequenceJumpResynchronisesAndStillCountsEveryPulse) {
  Chain c;
  c.fpga.faults().seq_jump_at = 300;
  c.fpga.faults().seq_jump = 1000;  // FPGA sequence counter glitch: +1000 from frame 300 on
  c.run(40);
  EXPECT_EQ(c.reader.counters().resyncs, 1u);
  bool resync_flag = false;
  for (const auto& cy : c.out) resync_flag = resync_flag || ((cy.flags & io::kCycleResync) && !cy.valid());
  EXPECT_TRUE(resync_flag);
  c.expect_pulses_conserved();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.fe.piga_counted(i), c.pulses_emitted_by_source_up_to(800, i));
}

TEST(LatchReader, GapTooLongForTheCounterWidthIsFlaggedAmbiguous) {
  SynthConfig sc;
  sc.counter_bits = 12;  // +-2047 pulses unambiguous; 10 missing samples at up to 300/sample is not
  Chain c(sc);
  io::FrontEndConfig fc = c.fe.config();
  fc.max_pulses_per_sample = 300;
  ASSERT_TRUE(c.fe.configure(fc));
  for (std::uint64_t n = 200; n < 210; ++n) c.fpga.faults().drop.insert(n);
  c.run(20);
  EXPECT_EQ(c.fe.counters().pulse_ambiguous, 1u);
  bool flagged = false;
  for (const auto& cy : c.out) flagged = flagged || ((cy.flags & io::kCyclePulseAmbiguous) && !cy.valid());
  EXPECT_TRUE(flagged);
}

TEST(FrontEnd, InvalidFogStatusHoldsTheLastGoodIncrement) {
  Chain c;
  c.fpga.faults().fog_invalid = {130};
  c.run(20);
  EXPECT_EQ(c.fe.counters().fog_invalid_samples, 1u);
  // Frame 130 carries the FOG of sample 114 = cycle 6, j = 10: held from j = 9.
  const auto& s = c.out[6].s;
  EXPECT_TRUE(s[10].flags & io::kSampleFogInvalid);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(s[10].fog_counts[i], s[9].fog_counts[i]);
  EXPECT_TRUE(c.out[6].flags & io::kCycleFogInvalid);
}

TEST(FrontEnd, StaleEncoderIsFlaggedPerSample) {
  Chain c;
  c.fpga.faults().stale_encoder_from = 200;
  c.fpga.faults().stale_encoder_to = 260;
  c.run(20);
  EXPECT_GT(c.fe.counters().encoder_stale_samples, 40u);
  EXPECT_LT(c.fe.counters().encoder_stale_samples, 61u);
  EXPECT_TRUE(c.out[11].flags & io::kCycleEncoderStale);
  EXPECT_FALSE(c.out[19].flags & io::kCycleEncoderStale);
}

TEST(FrontEnd, RefusesBadConfiguration) {
  io::FrontEnd fe;
  io::FrontEndConfig fc;
  fc.piga_counter_bits = 8;
  fc.max_pulses_per_sample = 200;  // > 127: a sample could wrap an 8-bit counter
  EXPECT_FALSE(fe.configure(fc));
  fc.max_pulses_per_sample = 100;
  EXPECT_TRUE(fe.configure(fc));
  fc.fog_delay_samples = 40;
  EXPECT_FALSE(fe.configure(fc));
}

TEST(FrontEnd, GarbageFramesNeverCrashAndAreCounted) {
  // Random bytes as frames (sync, torn, check all wrong in random combinations).
  struct Garbage final : hal_emu::FrameSource {
    std::mt19937 r{7};
    bool next(std::uint8_t out[kFrameBytes]) override {
      for (std::size_t i = 0; i < kFrameBytes; ++i) out[i] = static_cast<std::uint8_t>(r());
      if (r() % 2) { out[0] = 0x5A; out[1] = 0xA5; }
      return true;
    }
  } g;
  hal_emu::FpgaModel fpga;
  fpga.set_source(&g);
  io::EmifLatchReader reader(fpga);
  io::FrontEnd fe;
  ASSERT_TRUE(fe.configure(io::FrontEndConfig()));
  for (int k = 0; k < 50; ++k) {
    for (int i = 0; i < 20; ++i) fpga.latch();
    reader.poll();
    io::Slot s[20];
    io::AlignedCycle cy;
    fe.process(s, reader.take_cycle(s), &cy);
  }
  const io::ReaderCounters& rc = reader.counters();
  EXPECT_EQ(rc.frames_accepted, 0u);
  EXPECT_EQ(rc.bad_sync + rc.torn_lost + rc.bad_check, 1000u);
}

TEST(PulseAccounting, OneMinuteAt24And8BitsZeroLost) {
  test::run_accounting(60.0, 24, 1500.0);
  test::run_accounting(60.0, 8, 20.0);
}

// ---------------------------------------------------------------------------------------------
// Damaged streams as a recording replays them: the synthetic frames in a changed order (duplicated,
// swapped or skipped blocks), optionally with a frame's seq rewritten (check word recomputed).
namespace {

class ReorderedSource final : public hal_emu::FrameSource {
 public:
  ReorderedSource(SynthFrames& src, std::uint64_t n_frames, std::vector<std::uint64_t> order)
      : order_(std::move(order)) {
    frames_.resize(n_frames);
    for (auto& f : frames_) src.next(f.data());
  }
  bool next(std::uint8_t out[kFrameBytes]) override {
    if (pos_ >= order_.size()) return false;
    std::copy(frames_[order_[pos_]].begin(), frames_[order_[pos_]].end(), out);
    ++pos_;
    return true;
  }
  // Edits source frame n (check word recomputed).
  template <class F>
  void edit(std::uint64_t n, F fn) {
    FpgaFrame f;
    ASSERT_EQ(decode_frame(frames_[n].data(), &f), FrameDecode::kOk);
    fn(f);
    encode_frame(f, frames_[n].data());
  }
  void set_seq(std::uint64_t n, std::uint16_t seq) {
    edit(n, [seq](FpgaFrame& f) { f.seq = f.seq_tail = seq; });
  }

 private:
  std::vector<std::array<std::uint8_t, kFrameBytes>> frames_;
  std::vector<std::uint64_t> order_;
  std::size_t pos_ = 0;
};

constexpr std::uint64_t kFrames = 8000;  // 2 s
constexpr std::uint64_t kBlock = 256;    // one recording block

std::vector<std::uint64_t> identity(std::uint64_t n) {
  std::vector<std::uint64_t> o(n);
  for (std::uint64_t i = 0; i < n; ++i) o[i] = i;
  return o;
}

struct Damaged {
  Chain c;
  std::unique_ptr<ReorderedSource> src;
  explicit Damaged(std::vector<std::uint64_t> order) {
    src = std::make_unique<ReorderedSource>(*c.src, kFrames, std::move(order));
    c.fpga.set_source(src.get());
  }
  int invalid_cycles() const {  // not counting the priming cycle after boot
    int n = 0;
    for (const auto& cy : c.out) n += cy.valid() || (cy.flags & io::kCyclePriming) != 0u ? 0 : 1;
    return n;
  }
  // Sum of the z pulses handed out over the first `cycles` cycles.
  std::int64_t z_pulses(std::size_t cycles) const {
    std::int64_t n = 0;
    for (std::size_t k = 0; k < cycles && k < c.out.size(); ++k)
      for (const auto& s : c.out[k].s) n += s.piga_pulses[2];
    return n;
  }
  // The last `tail` cycles are complete and valid: the reader follows the stream again.
  void expect_recovered(std::size_t tail) const {
    ASSERT_GT(c.out.size(), tail);
    for (std::size_t k = c.out.size() - tail; k < c.out.size(); ++k) {
      EXPECT_TRUE(c.out[k].valid()) << k;
      EXPECT_EQ(c.out[k].n_bridged, 0u) << k;
    }
  }
};

}  // namespace

TEST(LatchReader, DuplicatedBlockIsDroppedAndTheReaderResyncsBehindIt) {
  std::vector<std::uint64_t> o = identity(kFrames);
  o.insert(o.begin() + 2256, o.begin() + 2000, o.begin() + 2256);  // block [2000, 2256) twice
  Damaged d(o);
  d.c.run(static_cast<int>(o.size() / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.fault[io::kFaultDuplicate].count, kBlock);
  EXPECT_EQ(rc.repeats, kBlock);
  EXPECT_EQ(rc.fault[io::kFaultLag].count, 1u);
  EXPECT_EQ(rc.resyncs, 1u);
  EXPECT_EQ(rc.fault[io::kFaultLate].count, 0u);
  EXPECT_EQ(rc.fault[io::kFaultStray].count, 0u);
  // First duplicate in the cycle that takes frame 2256's slot (cycle 112/113), the lag resync 64 ms later.
  EXPECT_NEAR(rc.fault[io::kFaultDuplicate].first_cycle, 112.0, 2.0);
  EXPECT_NEAR(rc.fault[io::kFaultLag].first_cycle, 125.0, 2.0);
  // Every unique frame but those still in the FIFO at the end was accepted: nothing lost.
  EXPECT_GE(rc.frames_accepted, kFrames - 64);
  EXPECT_LE(d.invalid_cycles(), 16);  // the 64 ms of duplicates (13 cycles) + the resync
  d.expect_recovered(100);
  d.c.expect_pulses_conserved();
  // The 64 ms stall holds the last rate: z has a constant 245 pulses per sample (2.45e-3 m/s, a
  // static base's gravity), so the damaged run hands out exactly as many z pulses as the clean one
  // (the held rate is exact for a constant one). Without the hold: 256 x 245 (0.63 m/s) short.
  Damaged clean(identity(kFrames));
  clean.c.run(static_cast<int>(o.size() / 20));
  const std::size_t n = clean.c.out.size() - 20;
  EXPECT_EQ(d.c.fe.counters().extrapolated_samples, kBlock);
  EXPECT_EQ(d.z_pulses(n), clean.z_pulses(n));
  EXPECT_NEAR(static_cast<double>(d.c.fe.piga_extrapolated(2)), 245.0 * kBlock, 1.0);
}

TEST(LatchReader, SwappedBlocksResyncForwardThenBack) {
  std::vector<std::uint64_t> o = identity(kFrames);
  std::swap_ranges(o.begin() + 2000, o.begin() + 2256, o.begin() + 2256);
  Damaged d(o);
  d.c.run(static_cast<int>(o.size() / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.fault[io::kFaultForwardJump].count, 1u);  // the second block comes first
  EXPECT_EQ(rc.fault[io::kFaultLate].count, kBlock);     // the first block after it: too late, dropped
  EXPECT_EQ(rc.fault[io::kFaultLag].count, 1u);          // then the stream continues behind the clock
  EXPECT_EQ(rc.resyncs, 2u);
  EXPECT_EQ(rc.fault[io::kFaultDuplicate].count, 0u);
  EXPECT_GE(rc.frames_accepted, kFrames - kBlock - 64);
  EXPECT_LE(d.invalid_cycles(), 20);
  d.expect_recovered(100);
  d.c.expect_pulses_conserved();
  // The second block comes first: the counter difference across the first one is its credit, paid
  // out during the stall while the first block arrives late: z pulses exactly as in the clean run.
  Damaged clean(identity(kFrames));
  clean.c.run(static_cast<int>(o.size() / 20));
  const std::size_t n = clean.c.out.size() - 20;
  EXPECT_EQ(d.z_pulses(n), clean.z_pulses(n));
}

TEST(LatchReader, BackwardJumpOfTheCounterResyncs) {
  Damaged d(identity(kFrames));
  d.c.fpga.faults().seq_jump_at = 3000;
  d.c.fpga.faults().seq_jump = static_cast<std::uint16_t>(65536 - 5000);  // seq -5000 from frame 3000 on
  d.c.run(static_cast<int>(kFrames / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.fault[io::kFaultBackwardJump].count, 1u);
  EXPECT_EQ(rc.resyncs, 1u);
  EXPECT_EQ(rc.fault[io::kFaultLate].count + rc.fault[io::kFaultStray].count + rc.fault[io::kFaultDuplicate].count,
            0u);
  EXPECT_GE(rc.frames_accepted, kFrames - 64);  // the resync run is kept
  EXPECT_LE(d.invalid_cycles(), 2);
  d.expect_recovered(200);
}

TEST(LatchReader, ShortBackwardJumpIsTreatedAsDuplicatesUntilTheStreamPassesTheLastFrame) {
  Damaged d(identity(kFrames));
  d.c.fpga.faults().seq_jump_at = 3000;
  d.c.fpga.faults().seq_jump = static_cast<std::uint16_t>(65536 - 300);  // seq -300: within the seq memory
  d.c.run(static_cast<int>(kFrames / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.fault[io::kFaultDuplicate].count, 300u);
  EXPECT_EQ(rc.fault[io::kFaultLag].count, 1u);
  EXPECT_EQ(rc.resyncs, 1u);
  EXPECT_LE(d.invalid_cycles(), 18);
  d.expect_recovered(200);
}

TEST(LatchReader, ASingleWildFrameIsStrayAndDoesNotResync) {
  Damaged d(identity(kFrames));
  d.src->set_seq(3000, 40000);  // one frame with a far seq (valid check word)
  d.c.run(static_cast<int>(kFrames / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.resyncs, 0u);
  EXPECT_EQ(rc.stray, 1u);
  EXPECT_EQ(rc.fault[io::kFaultStray].count, 1u);
  EXPECT_NEAR(rc.fault[io::kFaultStray].first_cycle, 150.0, 2.0);
  EXPECT_EQ(rc.fault[io::kFaultStray].first_cycle, rc.fault[io::kFaultStray].last_cycle);
  EXPECT_EQ(rc.missing, 1u);  // its own slot is bridged
  EXPECT_EQ(d.invalid_cycles(), 0);
}

TEST(LatchReader, ForwardJumpNeedsAConsecutiveRun) {
  Damaged d(identity(kFrames));
  d.c.fpga.faults().seq_jump_at = 3000;
  d.c.fpga.faults().seq_jump = 1000;
  d.c.run(static_cast<int>(kFrames / 20));
  const io::ReaderCounters& rc = d.c.reader.counters();
  EXPECT_EQ(rc.fault[io::kFaultForwardJump].count, 1u);
  EXPECT_EQ(rc.resyncs, 1u);
  EXPECT_EQ(rc.stray, 0u);
  EXPECT_GE(rc.frames_accepted, kFrames - 64);  // the resync run's frames are kept
  EXPECT_NEAR(rc.fault[io::kFaultForwardJump].first_cycle, 150.0, 2.0);
  d.expect_recovered(200);
}

// ---------------------------------------------------------------------------------------------
// Front-end plausibility: limits from the sensor ranges, stuck FOG channel.
TEST(FrontEnd, FogCountAboveTheRangeIsHeldCountedAndFlagged) {
  Damaged d(identity(kFrames));
  io::FrontEndConfig fc = d.c.fe.config();
  fc.max_fog_counts_per_sample = 100000;  // the synthetic stream stays below 17,000 counts
  ASSERT_TRUE(d.c.fe.configure(fc));
  for (std::uint64_t n = 3000; n < 3010; ++n)
    d.src->edit(n, [](FpgaFrame& f) { f.fog_counts[1] = 2147483647; });
  d.c.run(static_cast<int>(kFrames / 20));
  EXPECT_EQ(d.c.fe.counters().fog_implausible_samples, 10u);
  EXPECT_EQ(d.c.fe.counters().fog_invalid_samples, 0u);
  int flagged = 0;
  for (const auto& cy : d.c.out)
    for (const auto& smp : cy.s) {
      EXPECT_LT(std::abs(smp.fog_counts[1]), 100000);  // held at the last good count
      if (smp.flags & io::kSampleImplausible) ++flagged;
    }
  EXPECT_EQ(flagged, 10);
  EXPECT_EQ(d.invalid_cycles(), 1);  // 10 bridged samples in one cycle (> 4)
}

TEST(FrontEnd, StuckFogChannelIsDetectedAfterItsWindow) {
  Damaged d(identity(kFrames));
  io::FrontEndConfig fc = d.c.fe.config();
  fc.fog_stuck_samples = 50;
  ASSERT_TRUE(d.c.fe.configure(fc));
  for (std::uint64_t n = 4000; n < 4200; ++n) d.src->edit(n, [](FpgaFrame& f) { f.fog_counts[0] = 1234; });
  d.c.run(static_cast<int>(kFrames / 20));
  EXPECT_EQ(d.c.fe.counters().fog_stuck_samples, 151u);  // samples 50..200 of the run
}

TEST(FrontEnd, EncoderStepAboveTheRateRangeKeepsTheLastPlausibleAngle) {
  Damaged d(identity(kFrames));
  io::FrontEndConfig fc = d.c.fe.config();
  fc.max_encoder_step = 1u << 20;  // 8.8e-2 deg per sample
  ASSERT_TRUE(d.c.fe.configure(fc));
  std::uint32_t before = 0;
  d.src->edit(4999, [&before](FpgaFrame& f) { before = f.enc_outer; });
  d.src->edit(5000, [](FpgaFrame& f) { f.enc_outer += 1u << 30; });
  d.c.run(static_cast<int>(kFrames / 20));
  EXPECT_EQ(d.c.fe.counters().encoder_implausible_samples, 1u);
  bool seen = false;
  for (const auto& cy : d.c.out)
    for (const auto& smp : cy.s)
      if (smp.flags & io::kSampleImplausible) {
        seen = true;
        EXPECT_EQ(smp.enc_outer, before);
        EXPECT_TRUE(smp.flags & io::kSampleEncoderStale);
      }
  EXPECT_TRUE(seen);
}

// The gimbal turns while the FPGA flags the encoders stale (held angle): the first fresh reading
// after the stale stretch is far from the held one but within what the gimbal could turn in that
// time, so it is accepted at once (the hold counts samples since the last fresh reading).
TEST(FrontEnd, EncoderMoveDuringAStaleStretchIsAcceptedWhenFreshAgain) {
  Damaged d(identity(kFrames));
  io::FrontEndConfig fc = d.c.fe.config();
  fc.max_encoder_step = 1u << 20;  // 8.8e-2 deg per sample
  ASSERT_TRUE(d.c.fe.configure(fc));
  std::uint32_t held = 0;
  d.src->edit(4999, [&held](FpgaFrame& f) { held = f.enc_outer; });
  for (std::uint64_t k = 5000; k < kFrames; ++k)
    d.src->edit(k, [&held, k](FpgaFrame& f) {
      if (k < 5800) {  // 800 samples stale: the FPGA holds the angle of frame 4999
        f.enc_outer = held;
        f.flags |= kFlagEncoderStale;
      } else {
        f.enc_outer += 1u << 29;  // the gimbal turned 45 deg meanwhile (< 800 x 8.8e-2 deg)
      }
    });
  d.c.run(static_cast<int>(kFrames / 20));
  EXPECT_EQ(d.c.fe.counters().encoder_implausible_samples, 0u);
  bool moved = false;
  for (const auto& cy : d.c.out)
    for (const auto& smp : cy.s)
      if (smp.enc_outer - held == (1u << 29) || smp.enc_outer - held > (1u << 29)) moved = true;
  EXPECT_TRUE(moved);
}
