// rins-emu montecarlo: N independent noise seeds of the emulated self-calibration (N harnesses, each
// the firmware on its own emulated board, --passes boots each); per parameter the RMS error, mean
// sigma and the RMS / mean of the normalised error (error / sigma), as a table on stdout and JSON
// (--json FILE, default montecarlo.json in the working directory).
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "common/units.h"
#include "emu/harness.h"
#include "emu/results.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct McArgs {
  std::string scenario, model, json = "montecarlo.json";
  int runs = 30, jobs = 1;
  std::uint64_t seed = 0;
  bool have_seed = false;
  int passes = 1;
  bool quiet = false;
};

void run(const McArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (a.runs < 2 || a.runs > 10000) throw cli::InputError("--runs: must be 2..10000");
  if (a.jobs < 1 || a.jobs > 256) throw cli::InputError("--jobs: must be 1..256");
  HarnessOptions o;
  if (a.passes < 1 || a.passes > 5) throw cli::InputError("--passes: must be 1..5");
  o.passes = a.passes;
  if (!a.model.empty()) {
    if (a.model != "paper" && a.model != "traditional")
      throw cli::InputError("--model: '" + a.model + "' is not paper or traditional");
    s.filter.model = a.model;
  }
  o.convergence = false;
  const std::uint64_t seed0 = a.have_seed ? a.seed : s.seed;
  std::vector<RunResult> res(static_cast<std::size_t>(a.runs));
  std::atomic<int> next{0};
  std::mutex err_m;
  std::string err;
  int finished = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const int i = next++;
      if (i >= a.runs) return;
      HarnessOptions oi = o;
      oi.seed = seed0 + static_cast<std::uint64_t>(i);
      try {
        res[static_cast<std::size_t>(i)] = run_calibration(s, oi);
        std::lock_guard<std::mutex> g(err_m);
        ++finished;
        if (!a.quiet)
          std::fprintf(stderr, "montecarlo: %d of %d runs done (seed %llu, %.0f s)\n", finished, a.runs,
                       static_cast<unsigned long long>(oi.seed),
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> g(err_m);
        if (err.empty()) err = "seed " + std::to_string(oi.seed) + ": " + e.what();
      }
    }
  };
  std::vector<std::thread> th;
  for (int j = 0; j < a.jobs; ++j) th.emplace_back(worker);
  for (auto& t : th) t.join();
  if (!err.empty()) throw std::runtime_error("a run failed: " + err);
  nlohmann::json j;
  j["schema"] = "rins-montecarlo/1";
  j["model"] = s.filter.model;
  j["passes"] = a.passes;
  j["runs"] = a.runs;
  j["first_seed"] = seed0;
  std::printf("%-20s %-16s %12s %12s %12s %10s %10s\n", "parameter", "unit", "truth", "rms_error",
              "mean_sigma", "rms(e/s)", "mean(e/s)");
  // One row: errors and sigmas (display units) of every run.
  struct Stats {
    double rms_e, mean_s, rms_n, mean_n;
  };
  auto stats = [&](auto error_sigma) {
    double se2 = 0, ss = 0, sn2 = 0, sn = 0;
    for (const auto& r : res) {
      double e = 0, sg = 0;
      error_sigma(r, &e, &sg);
      se2 += e * e;
      ss += sg;
      const double ne = sg > 0 ? e / sg : 0.0;
      sn2 += ne * ne;
      sn += ne;
    }
    const double n = a.runs;
    return Stats{std::sqrt(se2 / n), ss / n, std::sqrt(sn2 / n), sn / n};
  };
  auto row = [&](nlohmann::json* dst, const std::string& name, const char* unit, double truth,
                 const Stats& st) {
    std::printf("%-20s %-16s %12.5g %12.4g %12.4g %10.3f %10.3f\n", name.c_str(), unit, truth, st.rms_e,
                st.mean_s, st.rms_n, st.mean_n);
    (*dst)[name] = {{"unit", unit},          {"truth", truth},
                    {"rms_error", st.rms_e}, {"mean_sigma", st.mean_s},
                    {"rms_normalized_error", st.rms_n},
                    {"mean_normalized_error", st.mean_n}};
  };
  for (int p = 0; p < kNumImuParams; ++p) {
    const ImuParamInfo& info = imu_param_info(p);
    // The run's truth (truth.json): for the biases the scenario constant plus the mean emulated
    // bias instability of the run's last 100 s, the bias the sensors had when the calibration ended.
    const Stats st = stats([&](const RunResult& r, double* e, double* sg) {
      *e = (imu_param_si(r.estimate, p) - imu_param_si(r.truth, p)) / info.si_per_unit;
      *sg = r.sigma_si[p] / info.si_per_unit;
    });
    const double truth = imu_param_si(s.truth, p) / info.si_per_unit;  // the constant (table column)
    row(&j["parameters"], info.name, info.unit, truth, st);
  }
  // The lever arms enter the data only through their sum (docs/calibration-model.md section 4): the
  // individual arms keep a prior-proportional split of it in every run, so their error / sigma is
  // the same number in every run, not a statistic. The sum (calibration.json "derived") is.
  const char* ax[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const Stats st = stats([&](const RunResult& r, double* e, double* sg) {
      *e = (r.lever_sum_m[i] - r.truth.lever_outer_m[i] - r.truth.lever_inner_m[i]) / units::kMm_m;
      *sg = r.lever_sum_sigma_m[i] / units::kMm_m;
    });
    row(&j["derived"], std::string("lever.total.") + ax[i], "mm",
        (s.truth.lever_outer_m[i] + s.truth.lever_inner_m[i]) / units::kMm_m, st);
  }
  write_text(a.json, j.dump(2) + "\n");
  std::printf("wrote %s\n", a.json.c_str());
}

void setup(CLI::App& sub) {
  static McArgs args;  // one per process, outlives the app
  McArgs* a = &args;
  sub.add_option("--passes", a->passes,
                 "boots per run, the flash kept (boot k+1 starts from the set boot k stored); 2 from an uncalibrated prior [1]");
  sub.add_option("--scenario", a->scenario, "scenario TOML file")->required();
  sub.add_option("--runs", a->runs, "number of runs (seeds seed, seed+1, ...) [30]");
  sub.add_option("--jobs", a->jobs, "parallel runs [1]");
  sub.add_option("--model", a->model, "paper | traditional [scenario [filter] model, paper]");
  sub.add_option("--json", a->json, "JSON output file [montecarlo.json]");
  sub.add_flag("--quiet", a->quiet, "no progress line per finished run (stderr)");
  sub.add_option("--seed", a->seed, "first noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("montecarlo", "Monte Carlo statistics of the self-calibration", &setup);

}  // namespace
