// Emulator throughput: frames per second in memory and to a recording file, the default 2100 s
// scenario (8.4 M frames) end to end, and the truth model's interval integrals.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <cstdio>
#include <string>

#include "emu/frame_generator.h"
#include "emu/recording.h"

using namespace rins;
using namespace rins::emu;

namespace {
// Default scenario (Table 1 path, paper-grade noise) with Table-2-like errors, lever arms and an
// accelerometer lag, so every code path of scenarios/paper-table2.toml is exercised.
Scenario paper() {
  Scenario s = default_scenario();
  s.truth.S_g << 637.6e-6, 0, 0, 1.06e-3, 679e-6, 0, -8.0e-4, 3.2e-3, 531.2e-6;
  s.truth.b_g_radps = Vec3(-0.0176, 0.0309, 0.0843) * 4.84813681109536e-6;
  s.truth.S_a << 126e-6, 2.6e-3, 2.2e-3, 4.5e-4, 158e-6, -1.5e-3, 9.1e-4, 2.0e-3, 646.1e-6;
  s.truth.b_a_mps2 = Vec3(423.71, -808.47, 687.36) * 9.80665e-6;
  s.truth.K2_mps2 = Vec3(20, 15, 25) * 9.80665e-6;
  s.truth.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112);
  s.truth.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  s.truth.lever_inner_m = Vec3(0.004, -0.003, 0.0025);
  s.truth.accel_lag_s = 0.3e-3;
  return s;
}
}  // namespace

// Frames per second in memory, over a window with rotations (path time 0..T from the path start).
static void BM_GenerateInMemory(benchmark::State& st) {
  const Scenario s = paper();
  std::uint8_t b[kFrameBytes];
  std::uint64_t frames = 0;
  for (auto _ : st) {
    GeneratorOptions o;
    o.duration_s = 600.0;  // 2.4 M frames: alignment (static) + first 300 s of the path (3 stages)
    o.fill_truth_state = false;
    FrameGenerator g(s, 1, o);
    while (g.next(b)) benchmark::DoNotOptimize(b[60]);
    frames += g.frames_done();
  }
  st.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GenerateInMemory)->Unit(benchmark::kMillisecond)->Iterations(1);

// One frame of synthesis (truth interval, FOG and PIGA models, encoders, encode_frame): time per
// iteration = ns per frame, from one generator over the paper scenario (static alignment first).
// noise_threads false: the white noise drawn in place, as on SynthesisPipeline's thread.
static void synthesis_frames(benchmark::State& st, bool noise_threads) {
  const Scenario s = paper();
  GeneratorOptions o;
  o.fill_truth_state = false;
  o.noise_threads = noise_threads;
  FrameGenerator g(s, 1, o);
  std::uint8_t b[kFrameBytes];
  for (auto _ : st) {
    if (!g.next(b)) st.SkipWithError("scenario ended");
    benchmark::DoNotOptimize(b[60]);
  }
  st.SetItemsProcessed(st.iterations());
}
static void BM_SynthesisFrame(benchmark::State& st) { synthesis_frames(st, true); }
BENCHMARK(BM_SynthesisFrame);
// The whole cost of a frame on one thread (white noise included).
static void BM_SynthesisFrameInPlace(benchmark::State& st) { synthesis_frames(st, false); }
BENCHMARK(BM_SynthesisFrameInPlace);

// Frames per second through the recording writer to a file.
static void BM_GenerateToFile(benchmark::State& st) {
  const Scenario s = paper();
  const std::string path = "/tmp/bench_emulator_" + std::to_string(::getpid()) + ".rec";
  std::uint8_t b[kFrameBytes];
  std::uint64_t frames = 0;
  for (auto _ : st) {
    GeneratorOptions o;
    o.duration_s = 600.0;
    o.fill_truth_state = false;
    FrameGenerator g(s, 1, o);
    RecordingWriter w(path, make_header(s, 1));
    while (g.next(b)) w.write(b);
    w.close();
    frames += g.frames_done();
  }
  std::remove(path.c_str());
  st.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GenerateToFile)->Unit(benchmark::kMillisecond)->Iterations(1);

// The whole default scenario (2100 s, 8.4 M frames, Table 1 path) in memory.
static void BM_Default2100sScenario(benchmark::State& st) {
  const Scenario s = paper();
  std::uint8_t b[kFrameBytes];
  for (auto _ : st) {
    GeneratorOptions o;
    o.fill_truth_state = false;
    FrameGenerator g(s, 1, o);
    while (g.next(b)) benchmark::DoNotOptimize(b[60]);
    st.counters["frames"] = static_cast<double>(g.frames_done());
  }
}
BENCHMARK(BM_Default2100sScenario)->Unit(benchmark::kSecond)->Iterations(1);

// Truth interval integrals: parked (closed form) and rotating (Gauss-Legendre, lever arms).
static void BM_TruthIntervalStatic(benchmark::State& st) {
  const Scenario s = paper();
  const TruthModel t(s);
  double a = 100.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(t.interval_len(a, 250e-6));
    a += 250e-6;
  }
}
BENCHMARK(BM_TruthIntervalStatic);

static void BM_TruthIntervalRotating(benchmark::State& st) {
  const Scenario s = paper();
  const TruthModel t(s);
  double a = 481.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(t.interval_len(a, 250e-6));
    a += 250e-6;
    if (a > 484.0) a = 481.0;
  }
}
BENCHMARK(BM_TruthIntervalRotating);
