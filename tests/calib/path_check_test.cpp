// rins-emu path-check (emu/path_check.h): its predicted sigmas are the firmware filter's own on the
// same path, and on an inner-axis-only path it names exactly what that motion cannot excite; a
// calibration on that path marks the same parameters in calibration.json; the 15-minute path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "emu/harness.h"
#include "emu/path_check.h"
#include "emu/results.h"

namespace {

using namespace rins;
using namespace rins::emu;

Scenario scenario_file(const std::string& name) { return load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/" + name); }

std::set<std::string> as_set(const std::vector<std::string>& v) { return {v.begin(), v.end()}; }

// With the inner (body z) axis vertical and the only one turning, the body x/y axes never rotate and
// never see gravity; z sees exactly +1 g. Not excited, so not determined:
//  - gyro.bias.z (the vertical rate is the earth rate plus the bias, nothing modulates it), the z-axis
//    response to x/y rates gyro.misalign.zx/zy (no x/y rate but the earth rate);
//  - accel.scale.x/y, accel.quad.x/y (no x/y force), accel.scale.z, accel.bias.z, accel.quad.z (one
//    constant force on z: one combination), accel.kw.x/y (no x/y rate);
//  - timing.accel_lag (dt_a (w x f) = 0 with w parallel to f), lever.total.z (w x (w x l) has no z part).
const std::set<std::string> kInnerOnlyUnobservable = {
    "gyro.bias.z",   "gyro.misalign.zx", "gyro.misalign.zy", "accel.scale.x",    "accel.scale.y",
    "accel.scale.z", "accel.bias.z",     "accel.quad.x",     "accel.quad.y",     "accel.quad.z",
    "accel.kw.x",    "accel.kw.y",       "timing.accel_lag", "lever.total.z"};
// ... while the rotation about z modulates these with the heading: determined.
const std::set<std::string> kInnerOnlyObservable = {"gyro.bias.x", "gyro.bias.y", "gyro.scale.z", "accel.kw.z",
                                                    "lever.total.x", "lever.total.y"};

TEST(PathCheck, Table2PredictsTheFiltersOwnSigmas) {
  // One boot from a calibrated set (the prior = the board's truth): F/H at the reference attitude,
  // linearised at the truth, as path-check.
  Scenario s = scenario_file("paper-table2.toml");
  s.prior = s.truth;
  const PathCheckResult pc = path_check(s, PathCheckOptions());
  EXPECT_TRUE(pc.poorly_observable.empty());
  HarnessOptions o;
  o.passes = 1;
  o.convergence = false;
  const RunResult r = run_calibration(s, o);
  ASSERT_EQ(pc.entries.size(), static_cast<std::size_t>(kNumImuParams + 3));
  for (int i = 0; i < kNumImuParams + 3; ++i) {
    const ObservabilityEntry& e = pc.entries[i];
    const double run = i < kNumImuParams ? r.sigma_si[i] / imu_param_info(i).si_per_unit
                                         : r.lever_sum_sigma_m[i - kNumImuParams] * 1e3;
    EXPECT_NEAR(e.sigma / run, 1.0, 0.01) << e.name << ": predicted " << e.sigma << ", filter " << run;
  }
  EXPECT_TRUE(r.poorly_observable.empty());
}

TEST(PathCheck, InnerOnlyPathNamesTheUnobservableParameters) {
  const PathCheckResult pc = path_check(scenario_file("poor-inner-only.toml"), PathCheckOptions());
  const std::set<std::string> poor = as_set(pc.poorly_observable);
  for (const std::string& n : kInnerOnlyUnobservable) EXPECT_EQ(poor.count(n), 1u) << n << " not named";
  for (const std::string& n : kInnerOnlyObservable) EXPECT_EQ(poor.count(n), 0u) << n << " named";
  // The weakest direction learns nothing: its sigma stays at the prior's.
  ASSERT_FALSE(pc.weakest.empty());
  EXPECT_GT(pc.weakest[0].sigma_ratio, 0.99);
  EXPECT_LT(pc.weakest[0].sigma_ratio, 1.01);  // above 1 only by the bias random walk
  const nlohmann::json j = path_check_json(pc);
  EXPECT_EQ(j["poorly_observable"].size(), pc.poorly_observable.size());
  ASSERT_EQ(j["warnings"].size(), 1u);
  EXPECT_NE(j["warnings"][0].get<std::string>().find("timing.accel_lag"), std::string::npos);
}

// scenarios/path-15min.toml (docs/calibration-model.md section 11): at most 900 s of path, nothing
// poorly observable, every predicted sigma within the 2.1x of Table 2's the design reaches (gyro.bias.z
// 2.05 with the bias random walk of docs/calibration-model.md section 5; the 1.5x target is not met;
// the table in the docs).
TEST(PathCheck, FifteenMinutePathAgainstTable2) {
  const PathCheckResult ref = path_check(scenario_file("paper-table2.toml"), PathCheckOptions());
  const PathCheckResult p15 = path_check(scenario_file("path-15min.toml"), PathCheckOptions());
  EXPECT_LE(p15.path_s, 900.0 + 1e-9);
  EXPECT_TRUE(p15.poorly_observable.empty());
  ASSERT_EQ(ref.entries.size(), p15.entries.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < ref.entries.size(); ++i) {
    if (!ref.entries[i].checked) continue;
    const double r = p15.entries[i].sigma / ref.entries[i].sigma;
    worst = std::max(worst, r);
    EXPECT_LT(r, 2.1) << ref.entries[i].name;
  }
  EXPECT_GT(worst, 1.0);  // half the time cannot beat the 18-stage path everywhere
}

TEST(PathCheck, CalibrateMarksTheUnobservableParametersOnTheInnerOnlyPath) {
  const Scenario s = scenario_file("poor-inner-only.toml");
  HarnessOptions o;
  o.passes = 1;
  o.convergence = false;
  const RunResult r = run_calibration(s, o);
  const std::set<std::string> poor = as_set(r.poorly_observable);
  for (const std::string& n : kInnerOnlyUnobservable) EXPECT_EQ(poor.count(n), 1u) << n << " not marked";
  for (const std::string& n : kInnerOnlyObservable) EXPECT_EQ(poor.count(n), 0u) << n << " marked";
  const nlohmann::json j = calibration_json(r);
  EXPECT_EQ(j["poorly_observable"].get<std::vector<std::string>>(), r.poorly_observable);
  bool warned = false;
  for (const auto& w : j["warnings"]) warned = warned || w.get<std::string>().rfind("poorly observable", 0) == 0;
  EXPECT_TRUE(warned);
}

}  // namespace
