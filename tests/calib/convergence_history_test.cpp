// The convergence history the harness keeps (convergence.csv, docs/interfaces.md section 2): every
// boot's rotation path, one row per second, with the pass, the path time and the lever-arm sums.
// A shortened Table 2 scenario (30 s + 30 s alignment, 20 s static, 3 stages of 20 s), 2 boots.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "common/units.h"
#include "emu/harness.h"
#include "emu/results.h"
#include "table2_scenario.h"

using namespace rins;
using namespace rins::emu;

namespace {

Scenario short_table2() {
  Scenario s = rins::emu::testing::table2_scenario();
  s.timeline.coarse_alignment_s = 30.0;
  s.timeline.fine_alignment_s = 30.0;
  s.path.initial_static_s = 20.0;
  s.path.stage_period_s = 20.0;
  s.path.stages.resize(3);
  return s;
}

}  // namespace

TEST(ConvergenceHistory, EveryPassWithPathTimeAndLeverSums) {
  const Scenario s = short_table2();
  HarnessOptions o;
  o.passes = 2;
  const RunResult r = run_calibration(s, o);
  ASSERT_EQ(r.passes, 2);
  const std::size_t ncol = 1 + 2 * kNumImuParams + 6 + 2, c_pass = ncol - 2, c_tp = ncol - 1;
  const std::size_t c_lever = 1 + 2 * kNumImuParams;
  const int lo = imu_param_index("lever.outer.x"), li = imu_param_index("lever.inner.x");
  int rows_of[3] = {0, 0, 0};
  double path_start_s[3] = {0, 0, 0};
  for (std::size_t k = 0; k < r.convergence.size(); ++k) {
    const std::vector<double>& row = r.convergence[k];
    ASSERT_EQ(row.size(), ncol);
    const int pass = static_cast<int>(row[c_pass]);
    ASSERT_TRUE(pass == 1 || pass == 2) << row[c_pass];
    if (k > 0) {
      ASSERT_GE(pass, static_cast<int>(r.convergence[k - 1][c_pass]));
    }
    const double t = row[0], tp = row[c_tp];
    if (rows_of[pass] == 0) {
      // the first row one second (or less) after the path start at the end of fine alignment
      EXPECT_GT(tp, 0.0);
      EXPECT_LE(tp, 1.0);
      path_start_s[pass] = t - tp;
      EXPECT_NEAR(path_start_s[pass], s.path_start_s(), 0.1) << "pass " << pass;
    } else {
      EXPECT_NEAR(t - tp, path_start_s[pass], 1e-9);  // t_path_s counts from this pass's path start
      EXPECT_NEAR(tp - r.convergence[k - 1][c_tp], 1.0, 1e-9);
    }
    ++rows_of[pass];
    for (int a = 0; a < 3; ++a) {
      // the sum of the split estimates; its sigma at most the sum of theirs (mm)
      const double outer = row[1 + 2 * (lo + a)], inner = row[1 + 2 * (li + a)];
      const double so = row[2 + 2 * (lo + a)], si = row[2 + 2 * (li + a)];
      EXPECT_NEAR(row[c_lever + 2 * a], outer + inner, 1e-9 * (1 + std::fabs(outer) + std::fabs(inner)));
      EXPECT_GT(row[c_lever + 2 * a + 1], 0.0);
      EXPECT_LE(row[c_lever + 2 * a + 1], so + si + 1e-9);
    }
  }
  // a row per second of each 80 s path
  EXPECT_GE(rows_of[1], 79);
  EXPECT_LE(rows_of[1], 81);
  EXPECT_EQ(rows_of[2], rows_of[1]);
  // the last row is the result: the lever sums of calibration.json "derived"
  const std::vector<double>& last = r.convergence.back();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(last[c_lever + 2 * a], r.lever_sum_m[a] / units::kMm_m, 1e-9);
    EXPECT_NEAR(last[c_lever + 2 * a + 1], r.lever_sum_sigma_m[a] / units::kMm_m, 1e-9);
  }
  // the CSV: t_s first, the lever sums, pass and t_path_s last; one line per row
  const std::string csv = convergence_csv(r);
  std::istringstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t_s,gyro.bias.x,gyro.bias.x.sigma,", 0), 0u);
  const std::string tail = ",lever.total.x,lever.total.x.sigma,lever.total.y,lever.total.y.sigma,lever.total.z,"
                           "lever.total.z.sigma,pass,t_path_s";
  ASSERT_GE(header.size(), tail.size());
  EXPECT_EQ(header.substr(header.size() - tail.size()), tail);
  std::size_t lines = 0;
  std::string first;
  while (std::getline(in, line)) {
    if (lines == 0) first = line;
    ++lines;
  }
  EXPECT_EQ(lines, r.convergence.size());
  // the first data row ends with ",1,<t_path_s to 1 ms>"
  char end[32];
  std::snprintf(end, sizeof end, ",1,%.3f", r.convergence.front()[c_tp]);
  EXPECT_EQ(first.substr(first.size() - std::string(end).size()), end);
}
