// rins-emu calibrate: the whole online self-calibration procedure on the emulated board
// (shared/spec/interfaces.md section 2): coarse alignment, fine alignment, the rotation path with the
// 43-state filter (firmware/calib), results to DIR/calibration.json, truth.json, convergence.csv and,
// with --flash FILE, into the firmware's parameter store in a flash image (param_flash.h) that
// `rins-emu run --flash FILE` boots with.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "calibrate_runner.h"
#include "commands.h"
#include "param_flash.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct CalibrateArgs {
  std::string scenario, out, model = "paper", imu_csv, flash;
  std::uint64_t seed = 0;
  bool have_seed = false;
  int passes = 1;
  bool quiet = false;
};

void run(const CalibrateArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  calrun::RunOptions o;
  if (a.passes < 1 || a.passes > 5) throw cli::InputError("--passes: must be 1..5");
  o.passes = a.passes;
  if (a.model == "paper")
    o.model = calib::CalibModel::kPaper;
  else if (a.model == "traditional")
    o.model = calib::CalibModel::kTraditional;
  else
    throw cli::InputError("--model: '" + a.model + "' is not paper or traditional");
  o.seed = a.have_seed ? a.seed : s.seed;
  o.imu_csv = a.imu_csv;
  // --flash: checked (and loaded) before any work, so a bad FILE ends with exit 2 and nothing written.
  hal_emu::EmuFlash flash = paramflash::make_board_flash();
  const bool flash_had_image = !a.flash.empty() && paramflash::load_flash_file(a.flash, flash);
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) throw cli::InputError("--out: cannot create directory " + a.out + ": " + ec.message());
  const auto t0 = std::chrono::steady_clock::now();
  calrun::RunResult r;
  try {
    r = calrun::run_calibration(s, o);
  } catch (const calrun::CalibInputError& e) {
    throw cli::InputError(e.what());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  calrun::write_text(a.out + "/calibration.json", calrun::calibration_json(r, false).dump(2) + "\n");
  if (r.has_truth)
    calrun::write_text(a.out + "/truth.json", calrun::calibration_json(r, true).dump(2) + "\n");
  calrun::write_text(a.out + "/convergence.csv", calrun::convergence_csv(r));
  if (!a.quiet)
    std::printf("calibrate: model %s, %.1f s of data (path %.1f s with the filter), %u epochs, "
                "%u gated, %u recoveries; wrote %s/{calibration.json%s,convergence.csv} (%.2f s wall)\n",
                r.model.c_str(), r.duration_s, r.path_s, r.diag.epochs, r.diag.gated,
                r.diag.recoveries, a.out.c_str(), r.has_truth ? ",truth.json" : "", wall);
  if (!a.quiet && r.passes == 1 && !r.calibrated_start)
    std::printf("calibrate: note: one pass from nominal parameters: the linearisation about the "
                "uncalibrated start leaves some estimates several sigma off (docs/calibration-results.md "
                "section 2f); use --passes 2, or calibrate again from the stored set\n");
  if (!a.flash.empty()) {
    const paramflash::StoreOutcome so =
        paramflash::store_to_flash_file(a.flash, flash, r.estimate, r.duration_s, r.path_s);
    if (!a.quiet) {
      if (so.had_previous)
        std::printf("calibrate: stored parameter set seq %u (run %u) in %s; previous set seq %u kept as the "
                    "second copy\n", so.stored.seq, so.stored.meta.run_count, a.flash.c_str(), so.previous_seq);
      else
        std::printf("calibrate: stored parameter set seq %u (run %u) in %s (%s)\n", so.stored.seq,
                    so.stored.meta.run_count, a.flash.c_str(),
                    flash_had_image ? "the image held no valid set" : "new image");
    }
  }
}

void setup(CLI::App& sub) {
  auto* a = new CalibrateArgs();  // lives as long as the app (one per process)
  sub.add_option("--passes", a->passes,
                 "passes over the data, each relinearised about the previous estimates; 2 from an uncalibrated prior [1]");
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--out", a->out, "output directory")->required();
  sub.add_option("--model", a->model, "paper (43 states) | traditional (no Kw states) [paper]");
  sub.add_option("--imu-csv", a->imu_csv,
                 "process an IMU increment log (interfaces.md section 5) instead of synthesized frames");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.add_option("--flash", a->flash,
                 "flash image file of the emulated board (rins-emu run --flash): loaded if it exists, the "
                 "final estimates saved into its parameter store as the newest copy (the previous set stays "
                 "the second copy), then written back");
  sub.add_flag("--quiet", a->quiet, "no summary lines");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("calibrate", "Run the online self-calibration (alignment + 43-state filter)",
                         &setup);

}  // namespace
