// Must-show 1: end to end over TCP. `rins-emu hil` (the firmware with its link service on the
// emulated board) + `rins calibrate --wait` (CAL_START in coarse alignment arms the path after fine
// alignment) + `rins results --json` give the same 34 parameters, sigmas and alignment, bit for bit,
// as the offline `rins-emu calibrate` on the same scenario and seed (one boot each; two boots:
// hil_link_test.cpp). Then `rins report` renders the offline directory.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "proc.h"

using namespace rins::host::test;
namespace fs = std::filesystem;

TEST(EndToEnd, HilCalibrationEqualsOfflineCalibration) {
  const std::string rins = RINS_BIN, emu = RINS_EMU_BIN;
  const std::string scenario = std::string(RINS_SOURCE_DIR) + "/scenarios/paper-table2.toml";
  const fs::path d = fs::temp_directory_path() / ("rins_e2e_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string seed = "7";

  ProcResult off = run(emu + " calibrate --scenario " + scenario + " --seed " + seed + " --passes 1 --out " + (d / "offline").string());
  ASSERT_EQ(off.status, 0) << off.out;
  {
    HilProcess hil(emu, "--scenario " + scenario + " --seed " + seed, (d / "hil.log").string());
    ASSERT_GT(hil.port, 0);
    ProcResult cal = run(rins + " --link " + hil.link() + " calibrate --wait");
    ASSERT_EQ(cal.status, 0) << cal.out;
    EXPECT_NE(cal.out.find("100.0%"), std::string::npos) << cal.out;
    ProcResult res = run(rins + " --link " + hil.link() + " results --json --out " + (d / "hil.json").string());
    ASSERT_EQ(res.status, 0) << res.out;
  }
  const nlohmann::json a = nlohmann::json::parse(std::ifstream(d / "offline" / "calibration.json"));
  const nlohmann::json b = nlohmann::json::parse(std::ifstream(d / "hil.json"));
  ASSERT_EQ(a["parameters"].size(), 34u);
  int compared = 0;
  for (const auto& [name, v] : a["parameters"].items()) {
    ASSERT_TRUE(b["parameters"].contains(name)) << name;
    EXPECT_EQ(v["value"].get<double>(), b["parameters"][name]["value"].get<double>()) << name;
    EXPECT_EQ(v["sigma"].get<double>(), b["parameters"][name]["sigma"].get<double>()) << name;
    EXPECT_EQ(v["unit"], b["parameters"][name]["unit"]) << name;
    ++compared;
  }
  EXPECT_EQ(compared, 34);
  for (const char* k : {"roll_deg", "pitch_deg", "heading_deg"}) {
    EXPECT_EQ(a["alignment"][k]["value"].get<double>(), b["alignment"][k]["value"].get<double>()) << k;
    EXPECT_EQ(a["alignment"][k]["sigma"].get<double>(), b["alignment"][k]["sigma"].get<double>()) << k;
  }
  EXPECT_EQ(a["duration_s"].get<double>(), b["duration_s"].get<double>());
  EXPECT_EQ(a["model"], b["model"]);

  ProcResult rep = run(rins + " report " + (d / "offline").string());
  ASSERT_EQ(rep.status, 0) << rep.out;
  EXPECT_TRUE(fs::exists(d / "offline" / "report.html"));
  EXPECT_EQ(std::distance(fs::directory_iterator(d / "offline" / "report_png"), fs::directory_iterator()) >= 11, true);
  fs::remove_all(d);
}
