// rins-emu path-check: the observability report of a scenario's rotation path (emu/path_check.h):
// the predicted final sigma of every parameter and lever sum from the firmware filter's covariance
// recursion along the nominal trajectory (no noise, no estimates), the weakest directions, and a
// warning naming the parameters the path leaves poorly observable (docs/calibration-model.md
// section 11). Text table to stdout (or JSON with --json), the warning to stderr.
#include <chrono>
#include <cstdio>
#include <string>

#include "commands.h"
#include "emu/path_check.h"
#include "emu/results.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct PathCheckArgs {
  std::string scenario, json, model, at = "truth";
  int directions = 5;
  bool quiet = false, one_boot = false;
};

void run(const PathCheckArgs& a) {
  Scenario s = cli::load_scenario_arg(a.scenario, a.model);
  if (a.at != "truth" && a.at != "prior") throw cli::InputError("--at: '" + a.at + "' is not truth or prior");
  PathCheckOptions o;
  o.at = a.at;
  o.directions = a.directions;
  o.one_boot = a.one_boot;
  const auto t0 = std::chrono::steady_clock::now();
  const PathCheckResult r = path_check(s, o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.json.empty()) {
    const std::string text = path_check_json(r).dump(2) + "\n";
    if (a.json == "-")
      std::fputs(text.c_str(), stdout);
    else
      write_text(a.json, text);
  }
  if (a.json != "-" && !a.quiet) {
    std::printf("path-check: %s, model %s, path %.0f s, %u epochs, F/H at the %s set (%.2f s wall)\n",
                r.scenario.c_str(), r.model.c_str(), r.path_s, r.epochs, r.at.c_str(), wall);
    if (a.one_boot && r.relinearised_at_path_s >= 0.0)
      std::printf("one boot from nominal parameters: relinearised at %.3f s of the path\n", r.relinearised_at_path_s);
    else if (a.one_boot)
      std::printf("one boot from nominal parameters: not relinearised ([filter] relinearise_fraction = 0)\n");
    std::printf("%-18s %-16s %12s %12s %8s\n", "parameter", "unit", "prior sigma", "sigma", "ratio");
    for (const ObservabilityEntry& e : r.entries)
      std::printf("%-18s %-16s %12.4g %12.4g %8.4f%s\n", e.name.c_str(), e.unit.c_str(), e.prior_sigma, e.sigma,
                  e.ratio(), !e.estimated ? "  not estimated" : (e.poorly_observable ? "  POORLY OBSERVABLE"
                                                                    : (!e.checked ? "  (split of the sum)" : "")));
    std::printf("weakest directions (sigma / prior sigma along the direction; components of the unit vector in "
                "prior-sigma units):\n");
    for (const WeakDirection& d : r.weakest) {
      std::printf("  %8.4f:", d.sigma_ratio);
      for (const auto& c : d.components) std::printf(" %+.2f %s", c.second, c.first.c_str());
      std::printf("\n");
    }
  }
  std::fflush(stdout);
  if (!r.poorly_observable.empty())
    std::fprintf(stderr, "path-check: warning: %s\n", poorly_observable_warning(r.poorly_observable).c_str());
}

void setup(CLI::App& sub) {
  static PathCheckArgs args;  // one per process, outlives the app
  PathCheckArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md): its [path], [noise], [filter]")
      ->required();
  sub.add_option("--json", a->json, "write the report as JSON to FILE ('-': stdout, no table)");
  sub.add_option("--model", a->model, "paper | traditional [scenario [filter] model, paper]");
  sub.add_option("--at", a->at,
                 "parameter set F and H are linearised at: truth (the scenario's [truth], the board's own "
                 "parameters, as in the last pass of a calibration) | prior (the [prior] set the firmware starts "
                 "from) [truth]");
  sub.add_option("--directions", a->directions, "weakest directions reported [5]")->check(CLI::Range(0, 40));
  sub.add_flag("--one-boot", a->one_boot,
               "the sigmas of one boot from nominal parameters (a new board, one path): the filter relinearised "
               "at [filter] relinearise_fraction of the path, as the firmware does; default: the full path, as a "
               "boot from a calibrated set (the second of two boots) uses it");
  sub.add_flag("--quiet", a->quiet, "no table (the warning still goes to stderr)");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("path-check",
                         "Observability report of a rotation path: predicted sigmas, weakest directions, warnings",
                         &setup);

}  // namespace
