// Fast whole-chain fidelity check (also run under ASan): a 26 s timeline with two 90 deg rotations
// (20 deg/s, 20 deg/s^2), zero sensor errors and noise, stages 1-3 of chain_budget.h. The full
// 2100 s Table 1 budget is chain_budget_test (slow). Findings: docs/calibration-model.md.
#include <gtest/gtest.h>

#include "chain_budget.h"

namespace rins::itest {
namespace {

constexpr double kArcsec = units::kArcsec_rad;

// Fast variant (also under ASan): a 26 s timeline with two 90 deg rotations, stages 1-3.
emu::Scenario short_scenario() {
  emu::Scenario s = quiet_scenario();
  s.timeline.coarse_alignment_s = 1.0;
  s.timeline.fine_alignment_s = 1.0;
  s.path.initial_static_s = 2.0;
  s.path.stage_period_s = 11.0;
  s.path.stages.resize(2);
  s.path.stages[0] = {emu::GimbalAxis::kOuter, 90.0 * units::kDeg_rad};
  s.path.stages[1] = {emu::GimbalAxis::kInner, -90.0 * units::kDeg_rad};
  emu::validate_scenario(s);
  return s;
}

TEST(ChainBudgetShort, ExactAndFrameNavAndAlignment) {
  const emu::Scenario s = short_scenario();
  emu::TruthModel truth(s);
  const NavBudget b1 = run_nav(truth, truth_source(truth, s.total_duration_s()), 0.0);
  ASSERT_EQ(b1.stages.size(), 2u);
  EXPECT_LT(b1.max_v_err_h_mps, 1e-7);
  EXPECT_LT(b1.max_phi_h_rad, 1e-4 * kArcsec);
  FrameChain ch(s, 0.0);
  const NavBudget b2 = run_nav(ch.gen->truth(),
                               [&ch](Vec3* a, Vec3* v, double* t) { return ch.next(a, v, t); }, 1.0);
  ASSERT_EQ(b2.stages.size(), 2u);
  EXPECT_LT(b2.max_v_err_h_mps, 3e-5);
  EXPECT_LT(b2.max_phi_h_rad, 0.05 * kArcsec);  // FIR transient at rate onsets (0.025 arcsec)
  for (const StageRecord& r : b2.stages)
    EXPECT_LT((r.phi_after_rad - r.phi_before_rad).norm() / std::fabs(r.angle_rad), 0.02e-6);
  const AlignmentBudget a = run_alignment(s, 0.0);
  EXPECT_EQ(a.time_us_mismatch, 0);
  EXPECT_GT(a.moving_samples, 40000);
  EXPECT_LT(std::fabs(a.fog_tau_s), 1e-8);
  EXPECT_LT(std::fabs(a.piga_tau_s), 1e-9);
  EXPECT_LT(a.fog_max_running_angle_rad, 0.05 * kArcsec);
}

}  // namespace
}  // namespace rins::itest
