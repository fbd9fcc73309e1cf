// rins-emu calibrate: the whole online self-calibration procedure (coarse alignment, fine alignment,
// the rotation path with the firmware's 43-state filter) through the emulation harness: app::Firmware
// on the emulated board, or an increment log through the firmware's cycle processor (--imu-csv).
// Results to DIR/calibration.json, truth.json and convergence.csv (docs/interfaces.md section 4).
// --passes N: N boots of the board with its flash kept (boot k+1 self-calibrates from the set boot k
// stored); --flash FILE: the board's flash image, loaded if it exists and written back at the end.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/param_store.h"
#include "commands.h"
#include "emu/flash_file.h"
#include "emu/harness.h"
#include "emu/path_check.h"
#include "emu/results.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct CalibrateArgs {
  std::string scenario, out, model, imu_csv, recording, flash;
  std::uint64_t seed = 0;
  bool have_seed = false;
  std::string passes = "auto";
  bool quiet = false;
};

void run(const CalibrateArgs& a) {
  Scenario s = cli::load_scenario_arg(a.scenario, a.model);
  HarnessOptions o;
  o.seed = a.have_seed ? a.seed : s.seed;
  o.imu_csv = a.imu_csv;
  o.recording = a.recording;
  o.passes = cli::parse_passes(a.passes);
  std::vector<std::uint8_t> flash_out;
  RunResult r;
  std::string damage;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    // --flash: checked (and loaded) before any work, so a bad FILE ends with exit 2 and nothing written.
    if (!a.flash.empty()) o.flash = load_flash_file(a.flash);
    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    if (ec) throw cli::InputError("--out: cannot create directory " + a.out + ": " + ec.message());
    for (const char* f : {"calibration.json", "truth.json", "convergence.csv"})
      std::filesystem::remove(std::filesystem::path(a.out) / f, ec);
    Harness h(s, o);
    h.run();
    h.require_result();
    r = h.result();
    flash_out = h.flash();
    damage = h.input_damage();
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_text(a.out + "/calibration.json", calibration_json(r).dump(2) + "\n");
  if (r.has_truth) write_text(a.out + "/truth.json", truth_json(r).dump(2) + "\n");
  write_text(a.out + "/convergence.csv", convergence_csv(r));
  if (!a.flash.empty()) {
    save_flash_file(a.flash, flash_out);
    // What the board will boot with: the parameter store read back from the image.
    hal_emu::EmuFlash fl = make_board_flash();
    fl.load_image(flash_out);
    app::ParamStore st(fl);
    app::StoredParams sp;
    if (!a.quiet && st.load(&sp) == app::StoreStatus::kOk)
      std::printf("calibrate: stored parameter set seq %u (run %u) in %s%s\n", sp.seq, sp.meta.run_count,
                  a.flash.c_str(), st.valid_copies() == 2 ? "; previous set kept as the second copy" : "");
  }
  if (!a.quiet)
    std::printf("calibrate: model %s, %d boot%s, %.1f s of data (path %.1f s with the filter), %u epochs, "
                "%u gated, %u recoveries; wrote %s/{calibration.json%s,convergence.csv}%s (%.2f s wall)\n",
                r.model.c_str(), r.passes, r.passes == 1 ? "" : "s", r.duration_s, r.path_s, r.diag.epochs,
                r.diag.gated, r.diag.recoveries, a.out.c_str(), r.has_truth ? ",truth.json" : "",
                a.flash.empty() ? "" : (" and " + a.flash).c_str(), wall);
  if (nominal_start_untrusted(r)) std::fprintf(stderr, "calibrate: warning: %s\n", kNominalStartWarning);
  if (!r.poorly_observable.empty())
    std::fprintf(stderr, "calibrate: warning: %s\n", poorly_observable_warning(r.poorly_observable).c_str());
  if (r.residual.rejected) std::fprintf(stderr, "calibrate: warning: %s\n", residual_warning(r.residual).c_str());
  if (!damage.empty()) throw cli::DamagedInput(a.out + ": the calibration completed on damaged input: " + damage);
}

void setup(CLI::App& sub) {
  static CalibrateArgs args;  // one per process, outlives the app
  CalibrateArgs* a = &args;
  sub.add_option("--passes", a->passes, cli::kPassesHelp);
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--out", a->out, "output directory")->required();
  sub.add_option("--model", a->model, "paper (43 states) | traditional (no Kw states) | paper-size (43 + 6 size-effect states) [scenario [filter] model, paper]");
  sub.add_option("--imu-csv", a->imu_csv,
                 "process an IMU increment log (docs/interfaces.md section 5) instead of synthesized frames");
  sub.add_option("--recording", a->recording, "replay this recording instead of synthesizing frames");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.add_option("--flash", a->flash,
                 "flash image file of the emulated board (as rins-emu run --flash): loaded at the first boot if "
                 "it exists (a stored set is then the starting point), written back at the end");
  sub.add_flag("--quiet", a->quiet, "no summary lines");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("calibrate", "Run the online self-calibration (alignment + 43-state filter)",
                         &setup);

}  // namespace
