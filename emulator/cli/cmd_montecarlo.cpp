// rins-emu montecarlo: N independent noise seeds of the emulated self-calibration (N harnesses, each
// the firmware on its own emulated board, --passes boots each); per parameter the RMS error, mean
// sigma and the RMS / mean of the normalised error (error / sigma), as a table on stdout and JSON
// (--json FILE, default montecarlo.json in the working directory).
// --shard K/N runs only the runs i with i mod N = K-1 and writes their per-run errors and sigmas to a
// shard file; --merge FILE|DIR... computes the statistics from shard files, bit-identical to one
// unsharded run (the same per-run numbers, summed in run order). Cluster recipes: docs/emulator.md.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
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
namespace fs = std::filesystem;

constexpr int kLeverSums = 3;
constexpr int kSizeRows = calib::kNumSizeParams;
// 34 parameters, then lever.total.x/y/z, then size.xy ... size.zy
constexpr int kRows = kNumImuParams + kLeverSums + kSizeRows;

// The truth of the lever sum and of the six size-effect parameters ([imu] accel_offsets_m: the
// common point c joins the lever sum; docs/calibration-model.md section 10), m.
void size_truth(const ImuParams& t, const ImuLayout& imu, Vec3* lever_sum_m, calib::SizeVec* size_m) {
  Vec3 c;
  calib::size_effect_from_offsets(imu.accel_offset_m, &c, size_m);
  *lever_sum_m = t.lever_outer_m + t.lever_inner_m + c;
}

struct McArgs {
  std::string scenario, model, json, shard;
  std::vector<std::string> merge;
  int runs = 30, jobs = 1;
  std::uint64_t seed = 0;
  bool have_seed = false;
  std::string passes = "auto";
  bool quiet = false;
};

// One run's error (estimate - the run's truth) and sigma per row, display units.
struct McRun {
  int index = 0;
  std::uint64_t seed = 0;
  int passes = 0;
  std::vector<double> error, sigma;
  // The residual check (calibration.json residual_check): rejected, assumption, max mean NIS, max
  // at-rest base rate (deg/s).
  bool residual_rejected = false;
  std::string residual_assumption;
  double nis_max = 0.0, rate_rms_max_dps = 0.0;
};

// What every shard of one Monte Carlo shares; merge refuses shards that differ in any of it.
struct McSetup {
  std::string model;
  std::uint32_t scenario_digest = 0;
  int runs = 0;
  std::uint64_t first_seed = 0;
  nlohmann::json passes_requested;
  std::vector<double> truth;  // the scenario constant per row (table column)
  nlohmann::json json() const {
    return {{"model", model},           {"scenario_digest", scenario_digest}, {"runs", runs},
            {"first_seed", first_seed}, {"passes_requested", passes_requested}, {"truth", truth}};
  }
};

std::string row_name(int r) {
  static const char* ax[3] = {"x", "y", "z"};
  if (r < kNumImuParams) return imu_param_info(r).name;
  if (r < kNumImuParams + kLeverSums) return std::string("lever.total.") + ax[r - kNumImuParams];
  return std::string("size.") + kSizeParamNames[r - kNumImuParams - kLeverSums];
}
const char* row_unit(int r) { return r < kNumImuParams ? imu_param_info(r).unit : "mm"; }

McRun to_run(int index, std::uint64_t seed, const RunResult& r) {
  McRun m;
  m.index = index;
  m.seed = seed;
  m.passes = r.passes;
  m.residual_rejected = r.residual.rejected;
  m.residual_assumption = residual_check_json(r.residual).at("assumption").get<std::string>();
  m.nis_max = r.residual.nis_max;
  m.rate_rms_max_dps = r.residual.rate_rms_max_radps / units::kDeg_rad;
  for (int p = 0; p < kNumImuParams; ++p) {
    // The run's truth (truth.json): for the biases the scenario constant plus the mean emulated
    // bias instability of the run's last 100 s, the bias the sensors had when the calibration ended.
    const ImuParamInfo& info = imu_param_info(p);
    m.error.push_back((imu_param_si(r.estimate, p) - imu_param_si(r.truth, p)) / info.si_per_unit);
    m.sigma.push_back(r.sigma_si[p] / info.si_per_unit);
  }
  // The lever arms enter the data only through their sum (docs/calibration-model.md section 4): the
  // individual arms keep a prior-proportional split of it, the sum (calibration.json "derived") is the
  // statistic.
  Vec3 lever_truth;
  calib::SizeVec size_t_m;
  size_truth(r.truth, r.imu_layout, &lever_truth, &size_t_m);
  for (int i = 0; i < kLeverSums; ++i) {
    m.error.push_back((r.lever_sum_m[i] - lever_truth[i]) / units::kMm_m);
    m.sigma.push_back(r.lever_sum_sigma_m[i] / units::kMm_m);
  }
  for (int k = 0; k < kSizeRows; ++k) {
    m.error.push_back((r.size_m[k] - size_t_m[k]) / units::kMm_m);
    m.sigma.push_back(r.size_sigma_m[k] / units::kMm_m);
  }
  return m;
}

// The statistics table (stdout) and montecarlo.json from runs in run order.
void report(const McSetup& su, const std::vector<McRun>& runs, const std::string& json_path) {
  nlohmann::json j;
  j["schema"] = "rins-montecarlo/1";
  j["model"] = su.model;
  int boots = 0;  // the largest number of boots of a run (auto: 2 from nominal parameters)
  for (const auto& r : runs) boots = std::max(boots, r.passes);
  j["passes"] = boots;
  j["passes_requested"] = su.passes_requested;
  j["runs"] = su.runs;
  j["first_seed"] = su.first_seed;
  std::printf("%-20s %-16s %12s %12s %12s %10s %10s\n", "parameter", "unit", "truth", "rms_error",
              "mean_sigma", "rms(e/s)", "mean(e/s)");
  for (int row = 0; row < kRows; ++row) {
    double se2 = 0, ss = 0, sn2 = 0, sn = 0;
    for (const auto& r : runs) {
      const double e = r.error[static_cast<std::size_t>(row)], sg = r.sigma[static_cast<std::size_t>(row)];
      se2 += e * e;
      ss += sg;
      const double ne = sg > 0 ? e / sg : 0.0;
      sn2 += ne * ne;
      sn += ne;
    }
    const double n = su.runs;
    const double rms_e = std::sqrt(se2 / n), mean_s = ss / n, rms_n = std::sqrt(sn2 / n), mean_n = sn / n;
    const std::string name = row_name(row);
    const double truth = su.truth[static_cast<std::size_t>(row)];
    std::printf("%-20s %-16s %12.5g %12.4g %12.4g %10.3f %10.3f\n", name.c_str(), row_unit(row), truth, rms_e,
                mean_s, rms_n, mean_n);
    j[row < kNumImuParams ? "parameters" : "derived"][name] = {
        {"unit", row_unit(row)},  {"truth", truth},
        {"rms_error", rms_e},     {"mean_sigma", mean_s},
        {"rms_normalized_error", rms_n}, {"mean_normalized_error", mean_n}};
  }
  // The residual check per run and how many runs it rejected (docs/calibration-model.md section 12).
  int rejected = 0;
  nlohmann::json per = nlohmann::json::array();
  for (const auto& r : runs) {
    rejected += r.residual_rejected ? 1 : 0;
    per.push_back({{"seed", r.seed}, {"rejected", r.residual_rejected}, {"assumption", r.residual_assumption},
                   {"nis_max", r.nis_max}, {"base_rate_rms_max_dps", r.rate_rms_max_dps}});
  }
  j["residual_check"] = {{"rejected_runs", rejected}, {"runs", per}};
  std::printf("residual check: %d of %zu runs rejected\n", rejected, runs.size());
  write_text(json_path, j.dump(2) + "\n");
  std::printf("wrote %s\n", json_path.c_str());
}

// "K/N" with 1 <= K <= N <= 10000.
void parse_shard(const std::string& v, int* k, int* n) {
  const auto slash = v.find('/');
  std::size_t e1 = 0, e2 = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no /");
    *k = std::stoi(v.substr(0, slash), &e1);
    *n = std::stoi(v.substr(slash + 1), &e2);
  } catch (const std::exception&) {
    throw cli::InputError("--shard: '" + v + "' is not K/N");
  }
  if (e1 != slash || e2 != v.size() - slash - 1 || *n < 1 || *n > 10000 || *k < 1 || *k > *n)
    throw cli::InputError("--shard: '" + v + "' is not K/N with 1 <= K <= N <= 10000");
}

void run_merge(const McArgs& a) {
  std::vector<std::string> files;
  for (const auto& m : a.merge) {
    std::error_code ec;
    if (fs::is_directory(m, ec)) {
      std::vector<std::string> in_dir;
      for (const auto& e : fs::directory_iterator(m, ec)) {
        const std::string f = e.path().filename().string();
        if (f.rfind("montecarlo-shard-", 0) == 0 && e.path().extension() == ".json") in_dir.push_back(e.path().string());
      }
      if (in_dir.empty()) throw cli::InputError("--merge " + m + ": no montecarlo-shard-*.json in the directory");
      std::sort(in_dir.begin(), in_dir.end());
      files.insert(files.end(), in_dir.begin(), in_dir.end());
    } else {
      files.push_back(m);
    }
  }
  McSetup su;
  std::string su_from;
  nlohmann::json su_json;
  int shards_n = 0;
  std::map<int, McRun> by_index;
  std::map<int, std::string> shard_file;
  for (const auto& f : files) {
    std::ifstream in(f);
    if (!in) throw cli::InputError("--merge: cannot read " + f);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
      if (j.at("schema") != "rins-montecarlo-shard/1") throw cli::InputError(f + ": not a montecarlo shard file (schema)");
      const int k = j.at("shard").at(0), n = j.at("shard").at(1);
      if (su_from.empty()) {
        su_json = j.at("setup");
        su.model = su_json.at("model");
        su.scenario_digest = su_json.at("scenario_digest");
        su.runs = su_json.at("runs");
        su.first_seed = su_json.at("first_seed");
        su.passes_requested = su_json.at("passes_requested");
        su.truth = su_json.at("truth").get<std::vector<double>>();
        if (su.truth.size() != static_cast<std::size_t>(kRows) || su.runs < 2)
          throw cli::InputError(f + ": setup.truth must have " + std::to_string(kRows) + " rows, runs >= 2");
        su_from = f;
        shards_n = n;
      } else if (j.at("setup") != su_json || n != shards_n) {
        throw cli::InputError(f + ": another Monte Carlo than " + su_from +
                              " (scenario, model, runs, first seed, passes or shard count differ)");
      }
      if (shard_file.count(k)) throw cli::InputError(f + ": shard " + std::to_string(k) + " also in " + shard_file[k]);
      shard_file[k] = f;
      for (const auto& r : j.at("results")) {
        McRun m;
        m.index = r.at("index");
        m.seed = r.at("seed");
        m.passes = r.at("passes");
        m.error = r.at("error").get<std::vector<double>>();
        m.sigma = r.at("sigma").get<std::vector<double>>();
        if (r.contains("residual_rejected")) {
          m.residual_rejected = r.at("residual_rejected");
          m.residual_assumption = r.at("residual_assumption");
          m.nis_max = r.at("nis_max");
          m.rate_rms_max_dps = r.at("base_rate_rms_max_dps");
        }
        if (m.index < 0 || m.index >= su.runs || m.index % n != k - 1 || m.error.size() != static_cast<std::size_t>(kRows) ||
            m.sigma.size() != static_cast<std::size_t>(kRows) || m.seed != su.first_seed + static_cast<std::uint64_t>(m.index))
          throw cli::InputError(f + ": run " + std::to_string(m.index) + " does not belong to shard " +
                                std::to_string(k) + "/" + std::to_string(n) + " or is malformed");
        by_index[m.index] = m;
      }
    } catch (const nlohmann::json::exception& e) {
      throw cli::InputError(f + ": not a valid montecarlo shard file (" + std::string(e.what()) + ")");
    }
  }
  std::string missing;
  for (int k = 1; k <= shards_n; ++k)
    if (!shard_file.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  if (!missing.empty())
    throw std::runtime_error("--merge: shard(s) " + missing + " of " + std::to_string(shards_n) + " missing");
  if (static_cast<int>(by_index.size()) != su.runs)
    throw std::runtime_error("--merge: " + std::to_string(by_index.size()) + " of " + std::to_string(su.runs) +
                             " runs in the shards");
  std::vector<McRun> runs;
  for (auto& [i, m] : by_index) runs.push_back(std::move(m));
  report(su, runs, a.json.empty() ? "montecarlo.json" : a.json);
}

void run(const McArgs& a) {
  if (!a.merge.empty()) {
    if (!a.scenario.empty() || !a.shard.empty()) throw cli::InputError("--merge: takes no --scenario or --shard");
    run_merge(a);
    return;
  }
  if (a.scenario.empty()) throw cli::InputError("--scenario is required (or --merge FILE|DIR...)");
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (a.runs < 2 || a.runs > 10000) throw cli::InputError("--runs: must be 2..10000");
  if (a.jobs < 1 || a.jobs > 256) throw cli::InputError("--jobs: must be 1..256");
  int shard_k = 1, shard_n = 1;
  if (!a.shard.empty()) parse_shard(a.shard, &shard_k, &shard_n);
  HarnessOptions o;
  o.passes = cli::parse_passes(a.passes);
  if (!a.model.empty()) {
    if (a.model != "paper" && a.model != "traditional" && a.model != "paper-size")
      throw cli::InputError("--model: '" + a.model + "' is not paper, traditional or paper-size");
    s.filter.model = a.model;
  }
  o.convergence = false;
  try {  // what the harness refuses (e.g. a zero-length scenario) is bad input, found before any run
    Harness probe(s, o);
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  }
  if (s.path.stages.empty())
    throw cli::InputError(s.source + ": [path] has no stages: a Monte Carlo of the self-calibration needs a rotation path");
  McSetup su;
  su.model = s.filter.model;
  su.scenario_digest = scenario_digest(s);
  su.runs = a.runs;
  su.first_seed = a.have_seed ? a.seed : s.seed;
  su.passes_requested = o.passes > 0 ? nlohmann::json(o.passes) : nlohmann::json("auto");
  for (int p = 0; p < kNumImuParams; ++p) su.truth.push_back(imu_param_si(s.truth, p) / imu_param_info(p).si_per_unit);
  Vec3 lever_truth;
  calib::SizeVec size_t_m;
  size_truth(s.truth, s.imu, &lever_truth, &size_t_m);
  for (int i = 0; i < kLeverSums; ++i) su.truth.push_back(lever_truth[i] / units::kMm_m);
  for (int k = 0; k < kSizeRows; ++k) su.truth.push_back(size_t_m[k] / units::kMm_m);
  std::vector<int> mine;  // run indices of this shard
  for (int i = shard_k - 1; i < a.runs; i += shard_n) mine.push_back(i);
  std::vector<McRun> res(mine.size());
  std::atomic<std::size_t> next{0};
  std::mutex err_m;
  std::string err, damage;  // the first failed run; the first run on damaged input
  std::size_t finished = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const std::size_t q = next++;
      if (q >= mine.size()) return;
      HarnessOptions oi = o;
      oi.seed = su.first_seed + static_cast<std::uint64_t>(mine[q]);
      try {
        Harness h(s, oi);
        h.run();
        h.require_result();
        res[q] = to_run(mine[q], oi.seed, h.result());
        std::lock_guard<std::mutex> g(err_m);
        if (!h.input_damage().empty() && damage.empty())
          damage = "seed " + std::to_string(oi.seed) + ": " + h.input_damage();
        ++finished;
        if (!a.quiet)
          std::fprintf(stderr, "montecarlo: %zu of %zu runs done (seed %llu, %.0f s)\n", finished, mine.size(),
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
  const auto damaged = [&damage] {
    if (!damage.empty()) throw cli::DamagedInput("montecarlo: the runs completed on damaged input: " + damage);
  };
  if (a.shard.empty()) {
    report(su, res, a.json.empty() ? "montecarlo.json" : a.json);
    damaged();
    return;
  }
  nlohmann::json j;
  j["schema"] = "rins-montecarlo-shard/1";
  j["shard"] = {shard_k, shard_n};
  j["setup"] = su.json();
  j["results"] = nlohmann::json::array();
  for (const auto& r : res)
    j["results"].push_back({{"index", r.index}, {"seed", r.seed}, {"passes", r.passes}, {"error", r.error}, {"sigma", r.sigma},
                              {"residual_rejected", r.residual_rejected}, {"residual_assumption", r.residual_assumption},
                              {"nis_max", r.nis_max}, {"base_rate_rms_max_dps", r.rate_rms_max_dps}});
  const std::string out = a.json.empty() ? "montecarlo-shard-" + std::to_string(shard_k) + "-of-" +
                                               std::to_string(shard_n) + ".json"
                                         : a.json;
  write_text(out, j.dump(1) + "\n");
  if (!a.quiet) std::printf("wrote %s (shard %d of %d: %zu runs)\n", out.c_str(), shard_k, shard_n, res.size());
  damaged();
}

void setup(CLI::App& sub) {
  static McArgs args;  // one per process, outlives the app
  McArgs* a = &args;
  sub.add_option("--passes", a->passes, cli::kPassesHelp);
  sub.add_option("--scenario", a->scenario, "scenario TOML file (required unless --merge)");
  sub.add_option("--runs", a->runs, "number of runs (seeds seed, seed+1, ...) [30]");
  sub.add_option("--jobs", a->jobs, "parallel runs [1]");
  sub.add_option("--model", a->model, "paper | traditional | paper-size [scenario [filter] model, paper]");
  sub.add_option("--json", a->json,
                 "JSON output file [montecarlo.json; with --shard K/N: montecarlo-shard-K-of-N.json]");
  sub.add_option("--shard", a->shard,
                 "K/N: only the runs i with i mod N = K-1 (1 <= K <= N); writes a shard file for --merge");
  sub.add_option("--merge", a->merge,
                 "shard files, or directories of montecarlo-shard-*.json: the statistics of all runs, as one "
                 "unsharded run gives them")
      ->expected(1, -1);
  sub.add_flag("--quiet", a->quiet, "no progress line per finished run (stderr)");
  sub.add_option("--seed", a->seed, "first noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("montecarlo", "Monte Carlo statistics of the self-calibration (sharded: --shard, --merge)",
                         &setup);

}  // namespace
