// Scenario loading: strict keys with file:line:col messages, units, defaults, digest.
#include <gtest/gtest.h>

#include <string>

#include "common/units.h"
#include "emu/scenario.h"

using namespace rins;
using namespace rins::emu;

namespace {
const std::string kDir = std::string(RINS_SOURCE_DIR) + "/scenarios/";
const std::string kHead =
    "schema = \"rins-scenario/1\"\n"
    "[site]\nlatitude_deg = 28.2\nlongitude_deg = 112.99\nheight_m = 50\n";  // lines 1..5

std::string error_of(const std::string& text) {
  try {
    parse_scenario(text, "t.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Scenario, PaperTable2ValuesInSI) {
  const Scenario s = load_scenario(kDir + "paper-table2.toml");
  using namespace units;
  EXPECT_NEAR(s.truth.b_g_radps.x(), -0.0176 * kDph_radps, 1e-20);
  EXPECT_NEAR(s.truth.S_g(1, 1), 679.0e-6, 1e-18);
  EXPECT_NEAR(s.truth.S_g(2, 1), 668.94 * kArcsec_rad, 1e-18);  // gyro.misalign.zy
  EXPECT_NEAR(s.truth.S_a(0, 1), 547.32 * kArcsec_rad, 1e-18);  // accel.misalign.xy
  EXPECT_NEAR(s.truth.S_a(2, 2), 646.1e-6, 1e-18);
  EXPECT_NEAR(s.truth.b_a_mps2.y(), -808.47 * kUg_mps2, 1e-15);
  EXPECT_NEAR(s.truth.Kw_mps2_per_radps.y(), -3.301, 1e-15);
  EXPECT_NEAR(s.truth.lever_outer_m.z(), 0.040, 1e-15);
  EXPECT_NEAR(s.truth.accel_lag_s, 0.3e-3, 1e-18);
  EXPECT_EQ(s.path.stages.size(), 18u);
  EXPECT_DOUBLE_EQ(s.total_duration_s(), 2100.0);
  EXPECT_DOUBLE_EQ(s.path_start_s(), 300.0);
  // The written-out path equals the built-in Table 1 default, and so does the digest of the path part.
  const auto t1 = table1_stages();
  for (std::size_t k = 0; k < t1.size(); ++k) {
    EXPECT_EQ(s.path.stages[k].axis, t1[k].axis);
    EXPECT_DOUBLE_EQ(s.path.stages[k].angle_rad, t1[k].angle_rad);
  }
  EXPECT_NEAR(s.board.fog_lsb_rad, 0.001 * kArcsec_rad, 1e-22);
  EXPECT_EQ(s.board.piga_counter_bits, 24);
  for (int i = 0; i < kNumImuParams; ++i) EXPECT_EQ(imu_param_si(s.prior, i), 0.0);
}

TEST(Scenario, TypoFileIsRejectedWithPosition) {
  try {
    load_scenario(kDir + "bad-typo.toml");
    FAIL() << "typo accepted";
  } catch (const ScenarioError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad-typo.toml:12:1: "), std::string::npos) << m;
    EXPECT_NE(m.find("gyro.bais.x"), std::string::npos) << m;
  }
}

TEST(Scenario, ErrorsNameLineColumnAndProblem) {
  // Unknown key in a known table.
  std::string m = error_of(kHead + "[path]\nrate_dsp = 20\n");
  EXPECT_NE(m.find("t.toml:7:1: unknown key 'rate_dsp' in [path]"), std::string::npos) << m;
  // Unknown table.
  m = error_of(kHead + "[nosie]\n\"gyro.arw\" = 1e-4\n");
  EXPECT_NE(m.find("t.toml:6:2: unknown key 'nosie'"), std::string::npos) << m;
  // Wrong type.
  m = error_of(kHead + "[path]\nrate_dps = \"fast\"\n");
  EXPECT_NE(m.find("t.toml:7:12: 'path.rate_dps' must be a number"), std::string::npos) << m;
  // Out of range.
  m = error_of(kHead + "[board]\npiga_counter_bits = 40\n");
  EXPECT_NE(m.find("t.toml:7:21: 'board.piga_counter_bits' = 40 is out of range [8, 32]"), std::string::npos) << m;
  m = error_of(kHead + "[site]\n");  // duplicate table is a TOML error with a position
  EXPECT_NE(m.find("t.toml:6:"), std::string::npos) << m;
  // Unknown noise key and a truth value out of range.
  m = error_of(kHead + "[noise]\n\"gyro.awr\" = 1e-4\n");
  EXPECT_NE(m.find("t.toml:7:1: unknown key 'gyro.awr' in [noise]"), std::string::npos) << m;
  m = error_of(kHead + "[truth]\n\"gyro.scale.x\" = 1e7\n");
  EXPECT_NE(m.find("t.toml:7:"), std::string::npos) << m;
  EXPECT_NE(m.find("out of range"), std::string::npos) << m;
  // Stage that does not fit into its period: 720 deg at 20 deg/s = 37 s > 30 s.
  m = error_of(kHead + "[path]\nstage_period_s = 30\nstages = [{axis = \"inner\", angle_deg = 720}]\n");
  EXPECT_NE(m.find("t.toml:8:"), std::string::npos) << m;
  EXPECT_NE(m.find("longer than stage_period_s"), std::string::npos) << m;
  m = error_of(kHead + "[path]\nstages = [{axis = \"middle\", angle_deg = 90}]\n");
  EXPECT_NE(m.find("must be \"outer\", \"inner\" (gimbal) or \"x\", \"y\", \"z\" (body axis"), std::string::npos) << m;
  EXPECT_NE(m.find("not \"middle\""), std::string::npos) << m;
  // Missing site and schema.
  m = error_of("schema = \"rins-scenario/1\"\n");
  EXPECT_NE(m.find("missing table [site]"), std::string::npos) << m;
  m = error_of("[site]\nlatitude_deg = 1\nlongitude_deg = 2\nheight_m = 3\n");
  EXPECT_NE(m.find("missing key 'schema'"), std::string::npos) << m;
  m = error_of(kHead + "[board]\nnav_rate_hz = 300\n");
  EXPECT_NE(m.find("must be an integer"), std::string::npos) << m;
  EXPECT_THROW(load_scenario("/nonexistent.toml"), ScenarioError);
}

TEST(Scenario, DottedAndQuotedNamesAreEquivalentAndDefaultsApply) {
  const Scenario a = parse_scenario(kHead + "[truth]\n\"gyro.bias.x\" = 0.01\n", "a");
  const Scenario b = parse_scenario(kHead + "[truth]\ngyro.bias.x = 0.01\n", "b");
  EXPECT_EQ(a.truth.b_g_radps.x(), b.truth.b_g_radps.x());
  EXPECT_EQ(scenario_digest(a), scenario_digest(b));
  EXPECT_DOUBLE_EQ(a.total_duration_s(), 2100.0);
  EXPECT_DOUBLE_EQ(a.path.rate_dps, 20.0);
  EXPECT_DOUBLE_EQ(a.path.accel_dps2, 20.0);
  EXPECT_DOUBLE_EQ(a.board.fog_delay_s, 0.004);
  EXPECT_DOUBLE_EQ(a.noise.gyro_arw_dpsh, 1e-4);
}

TEST(Scenario, DigestTracksContentNotSeed) {
  const Scenario a = parse_scenario("seed = 1\n" + kHead, "a");
  Scenario b = a;
  b.seed = 99;
  EXPECT_EQ(scenario_digest(a), scenario_digest(b));
  b.truth.b_g_radps.z() += 1e-12;
  EXPECT_NE(scenario_digest(a), scenario_digest(b));
  Scenario c = a;
  c.path.stages[3].angle_rad = -c.path.stages[3].angle_rad;
  EXPECT_NE(scenario_digest(a), scenario_digest(c));
}

// Body-axis stages (three-axis turntable) and whether the file has a [path] at all.
TEST(Scenario, TurntableStagesAndPathPresence) {
  const Scenario t = load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/turntable-19pos.toml");
  ASSERT_EQ(t.path.stages.size(), 18u);
  EXPECT_TRUE(t.path.given);
  EXPECT_TRUE(t.path.has_body_stages());
  EXPECT_EQ(t.path.stages[0].axis, GimbalAxis::kBodyX);
  EXPECT_EQ(t.path.stages[4].axis, GimbalAxis::kBodyY);
  EXPECT_EQ(t.path.stages[9].axis, GimbalAxis::kBodyZ);
  EXPECT_DOUBLE_EQ(t.path.stages[13].angle_rad, -90.0 * rins::units::kDeg_rad);
  EXPECT_NE(canonical_text(t).find("path.stage=z,"), std::string::npos);
  const Scenario n = load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/turntable-19pos-log.toml");
  EXPECT_FALSE(n.path.given);
  EXPECT_FALSE(n.path.has_body_stages());  // the default (Table 1) path
  EXPECT_FALSE(load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/paper-table2.toml").path.has_body_stages());
}
