// Benchmarks of the firmware front end and the 200 Hz ISR on the host (no emulator overhead: the
// heap-free FakeBoard of tests/app/fake_board.h stands in for the EMIF window).
//   BM_FrameIngest   one cycle of 20 frames (manual time: the fake FPGA's latching untimed): EMIF reads (32 words each) + decode/check + sequencing
//                    (EmifLatchReader) + pulse counting + FOG delay line (FrontEnd); items = frames
//   BM_FrontEnd      the front end alone on the same cycles (manual time: the reader's part untimed)
//   BM_IsrCycle      one complete ISR in navigation mode without a calibration filter: ingest +
//                    compensation (non-zero parameters) + strapdown update + loop accounting
//   BM_Compensation  one sample of the per-sample compensation
//   BM_PulseCounter  one counter difference
#include <benchmark/benchmark.h>

#include <chrono>

#include "../app/fake_board.h"
#include "app/compensation.h"
#include "app/firmware.h"
#include "common/units.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "io/pulse_counter.h"

using namespace rins;

static io::FrontEndConfig fe_config() {
  io::FrontEndConfig fc;
  fc.fog_lsb_rad = 4.84813681109536e-9;
  for (double& l : fc.piga_lsb_mps) l = 1e-5;
  fc.piga_counter_bits = 24;
  fc.max_pulses_per_sample = 5000;
  return fc;
}

// The reader and the front end on the fake board's frames.
struct Ingest {
  test::FakeBoard board;
  io::EmifLatchReader reader{board};
  io::FrontEnd fe;
  io::Slot slots[io::kSamplesPerCycle];
  io::AlignedCycle cyc;
  Ingest() { fe.configure(fe_config()); }
};

static void BM_FrameIngest(benchmark::State& st) {
  static Ingest in;
  for (auto _ : st) {
    in.board.latch_cycle();
    const auto t0 = std::chrono::steady_clock::now();
    in.reader.poll();
    const std::uint16_t tf = in.reader.take_cycle(in.slots);
    in.fe.process(in.slots, tf, &in.cyc);
    benchmark::DoNotOptimize(in.cyc);
    st.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  st.SetItemsProcessed(st.iterations() * io::kSamplesPerCycle);
  st.counters["missing"] = in.reader.counters().missing;
}
BENCHMARK(BM_FrameIngest)->UseManualTime();

static void BM_FrontEnd(benchmark::State& st) {
  static Ingest in;
  for (auto _ : st) {
    in.board.latch_cycle();
    in.reader.poll();
    const std::uint16_t tf = in.reader.take_cycle(in.slots);
    const auto t0 = std::chrono::steady_clock::now();
    in.fe.process(in.slots, tf, &in.cyc);
    benchmark::DoNotOptimize(in.cyc);
    st.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  st.SetItemsProcessed(st.iterations() * io::kSamplesPerCycle);
}
BENCHMARK(BM_FrontEnd)->UseManualTime();

static ImuParams table2_params() {
  ImuParams p;
  p.S_g << 637.6e-6, 0, 0, 3.654 * units::kArcmin_rad, 679e-6, 0, -2.76 * units::kArcmin_rad, 11.149 * units::kArcmin_rad, 531.2e-6;
  p.b_g_radps = Vec3(-0.0176, 0.0309, 0.0843) * units::kDph_radps;
  p.S_a << 126e-6, 9.122 * units::kArcmin_rad, 7.476 * units::kArcmin_rad, 1.543 * units::kArcmin_rad, 158e-6,
      -5.134 * units::kArcmin_rad, 3.145 * units::kArcmin_rad, 6.79 * units::kArcmin_rad, 646.1e-6;
  p.b_a_mps2 = Vec3(423.71, -808.47, 687.36) * units::kUg_mps2;
  p.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112);
  p.K2_mps2 = Vec3(10, 10, 10) * units::kUg_mps2;
  p.lever_inner_m = Vec3(0.01, 0.02, -0.01);
  p.accel_lag_s = 1e-4;
  return p;
}

static void BM_IsrCycle(benchmark::State& st) {
  static test::FakeBoard board;
  app::FirmwareConfig cfg;
  cfg.front_end = fe_config();
  cfg.lat_rad = 0.5;
  cfg.start_in_navigation = true;
  cfg.initial_state.lat_rad = 0.5;
  cfg.use_store = false;
  cfg.prior = table2_params();
  static app::Firmware fw(board.hal(), cfg, nullptr);
  static bool booted = fw.boot();
  if (!booted) st.SkipWithError("boot failed");
  app::NavRecord r;
  for (auto _ : st) {
    st.PauseTiming();
    board.latch_cycle();
    while (fw.pop_output(&r)) {
    }
    st.ResumeTiming();
    fw.on_cycle_irq();
  }
  st.SetItemsProcessed(st.iterations());
  st.counters["nav_cycles"] = fw.strapdown().cycles();
}
BENCHMARK(BM_IsrCycle);

static void BM_Compensation(benchmark::State& st) {
  app::Compensation c;
  c.set(table2_params());
  Vec3 th(1e-5, 2e-5, 8e-5), dv(1e-4, 2e-4, 2.45e-3);
  for (auto _ : st) {
    Vec3 a = th, b = dv;
    c.apply(&a, &b, 250e-6);
    benchmark::DoNotOptimize(a);
    benchmark::DoNotOptimize(b);
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_Compensation);

static void BM_PulseCounter(benchmark::State& st) {
  io::PulseCounter pc;
  pc.configure(24);
  std::uint32_t v = 0;
  for (auto _ : st) {
    v = (v + 245u) & 0xFFFFFFu;
    benchmark::DoNotOptimize(pc.update(v));
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_PulseCounter);
