// Observability of a rotation path (rins-emu path-check, docs/calibration-model.md section 11): the
// firmware's own filter (calib::CalibrationFilter, the scenario's model, Q, R and options) run over
// the scenario's nominal trajectory with the covariance recursion only (zero residuals, no noise, no
// estimate moves), F and H built per cycle as app::SelfCalibration builds them from the gimbal
// motion. The result: the predicted final sigma of every parameter and lever sum, the weakest
// directions of the prior-normalised posterior, and the parameters a path leaves poorly observable
// (final sigma above kPoorObservabilityRatio of the prior sigma). The same criterion marks a
// calibration's own result (calibration.json "poorly_observable").
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calib/filter.h"
#include "emu/scenario.h"

namespace rins::emu {

constexpr double kPoorObservabilityRatio = 0.5;  // final sigma / prior sigma above this: warned

// One parameter (the 34 of docs/interfaces.md section 3, then the lever sums lever.total.x/y/z).
struct ObservabilityEntry {
  std::string name, unit;
  double prior_sigma = 0.0;  // reporting unit
  double sigma = 0.0;        // reporting unit
  bool estimated = true;     // a filter state of the model (prior sigma > 0)
  // Checked against kPoorObservabilityRatio: estimated, and not an individual lever arm (the split
  // of the sum is unobservable by construction; the sums are checked).
  bool checked = true;
  bool poorly_observable = false;
  double ratio() const { return prior_sigma > 0.0 ? sigma / prior_sigma : 1.0; }
};

// The entries of a filter's current covariance.
std::vector<ObservabilityEntry> observability_entries(const calib::CalibrationFilter& f);
// Names of the poorly observable entries, and the warning sentence for them ("" when none).
std::vector<std::string> poorly_observable_names(const std::vector<ObservabilityEntry>& e);
std::string poorly_observable_warning(const std::vector<std::string>& names);

// A direction of the prior-normalised calibration covariance (coordinates: each checked parameter /
// its prior sigma, lever sums for the lever arms): sigma_ratio = posterior / prior sigma along it.
struct WeakDirection {
  double sigma_ratio = 0.0;
  std::vector<std::pair<std::string, double>> components;  // largest |weight| first (unit vector)
};

struct PathCheckOptions {
  // Parameter set F and H are linearised at: "truth" (the scenario's [truth]: the board's own
  // parameters, what the last pass of a calibration linearises at) or "prior" (the [prior] set the
  // firmware starts from).
  std::string at = "truth";
  int directions = 5;   // weakest directions reported
  int components = 3;   // named components per direction
  // The path as one boot from nominal parameters runs it: the filter relinearised at [filter]
  // relinearise_fraction of the path (its covariance restarts there; docs/calibration-model.md 8).
  bool one_boot = false;
};

struct PathCheckResult {
  std::string scenario, model, at;
  double path_s = 0.0;
  double relinearised_at_path_s = -1.0;  // one_boot: where the covariance restarted; < 0: none
  unsigned epochs = 0;
  std::vector<ObservabilityEntry> entries;
  std::vector<WeakDirection> weakest;  // weakest first
  std::vector<std::string> poorly_observable;
};

// Throws std::invalid_argument for an unknown options.at.
PathCheckResult path_check(const Scenario& s, const PathCheckOptions& o);
nlohmann::json path_check_json(const PathCheckResult& r);

}  // namespace rins::emu
