// rins-emu generate: synthesize a recording of FPGA frames from a scenario.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "commands.h"
#include "emu/frame_generator.h"
#include "emu/harness.h"
#include "emu/recording.h"
#include "emu/scenario.h"

namespace {

using namespace rins::emu;

struct GenerateArgs {
  std::string scenario, out;
  double duration_s = 0.0;
  std::uint64_t seed = 0;
  bool have_seed = false;
  bool quiet = false;
};

void run(const GenerateArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (a.duration_s < 0.0 || !std::isfinite(a.duration_s) || a.duration_s > kMaxRunDurationS ||
      (a.duration_s > 0.0 && a.duration_s < kMinRunDurationS)) {
    char msg[120];
    std::snprintf(msg, sizeof msg, "--duration-s: must be %g .. %g s (0: the scenario's length)", kMinRunDurationS,
                  kMaxRunDurationS);
    throw cli::InputError(msg);
  }
  if (a.duration_s == 0.0 && !(s.total_duration_s() > 0.0))
    throw cli::InputError(a.scenario + ": zero-length scenario (no alignment, no path): nothing to generate");
  const std::uint64_t seed = a.have_seed ? a.seed : s.seed;
  GeneratorOptions opt;
  opt.duration_s = a.duration_s > 0.0 ? a.duration_s : default_boot_duration_s(s, true);
  opt.fill_truth_state = false;
  FrameGenerator gen(s, seed, opt);
  const auto t0 = std::chrono::steady_clock::now();
  // Written to OUT.tmp and renamed over OUT when complete: a failed write leaves no partial recording.
  const std::string tmp = a.out + ".tmp";
  try {
    RecordingWriter w(tmp, make_header(s, seed));
    std::uint8_t frame[rins::kFrameBytes];
    while (gen.next(frame)) w.write(frame);
    w.close();
    std::error_code ec;
    std::filesystem::rename(tmp, a.out, ec);
    if (ec) throw std::runtime_error(a.out + ": cannot replace (" + ec.message() + ")");
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!a.quiet)
      std::printf("%s: %llu frames, %.3f s of emulated time, %llu bytes, scenario digest %08x, seed %llu (%.2f s wall)\n",
                  a.out.c_str(), static_cast<unsigned long long>(w.frames_written()),
                  static_cast<double>(gen.frames_done()) * gen.sample_period_s(),
                  static_cast<unsigned long long>(w.bytes_written()), scenario_digest(s),
                  static_cast<unsigned long long>(seed), wall);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(a.out + ": " + e.what());
  }
}

void setup(CLI::App& sub) {
  static GenerateArgs args;  // one per process, outlives the app
  GenerateArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--out", a->out, "recording file to write (docs/recording-format.md)")->required();
  sub.add_option("--duration-s", a->duration_s, "emulated duration, s [the scenario total, + 1 s with a rotation path: the length rins-emu run needs]");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")->each([a](const std::string&) {
    a->have_seed = true;
  });
  sub.add_flag("--quiet", a->quiet, "no summary line");
  sub.callback([a] { run(*a); });
}

rins::emu::cli::RegisterCommand reg("generate", "Synthesize a recording of 4 kHz FPGA frames from a scenario", &setup);

}  // namespace
