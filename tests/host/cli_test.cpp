// build/bin/rins as users run it: every failure is one line and a non-zero status (2 bad usage/input,
// 1 other), against nothing, a foreign URL, and a live `rins-emu hil` (fresh boot): status, params
// get/set with the right and a wrong key, flash with progress, report on a directory.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "proc.h"

using namespace rins::host::test;
namespace fs = std::filesystem;

namespace {
const std::string kRins = RINS_BIN;
const std::string kEmu = RINS_EMU_BIN;
const std::string kScenario = std::string(RINS_SOURCE_DIR) + "/scenarios/paper-table2.toml";
fs::path tmpdir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("rins_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(RinsCli, FailuresAreOneLineWithStatus) {
  struct Case {
    std::string args;
    int status;
    std::string needle;
  };
  const Case cases[] = {
      {"--link tcp://127.0.0.1:1 status", 1, "no board there"},
      {"--link nonsense status", 2, "bad link URL"},
      {"--link usb://dead:beef status", 1, "no USB device"},
      {"--link can://vcan0 status", 1, "can://vcan0"},
      {"--link tcp://127.0.0.1:1 params set /nonexistent.json", 2, "nonexistent"},
      {"report /nonexistent_dir", 2, "nonexistent_dir"},
      {"frobnicate", 2, ""},
  };
  for (const Case& c : cases) {
    const ProcResult r = run(kRins + " " + c.args);
    EXPECT_EQ(r.status, c.status) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find(c.needle), std::string::npos) << c.args << ": " << r.out;
    if (!c.needle.empty()) {
      EXPECT_EQ(count_lines(r.out), 1) << c.args << ": " << r.out;
    }
  }
  EXPECT_EQ(run(kRins + " --help").status, 0);
  EXPECT_EQ(run(kRins + " calibrate --help").status, 0);
}

TEST(RinsCli, LiveHilBoardParamsAuthAndFlash) {
  const fs::path d = tmpdir("live");
  {
    std::ofstream(d / "board.key") << std::string(64, 'a') << "\n";  // hex key
    std::ofstream(d / "wrong.key") << std::string(64, 'b') << "\n";
  }
  HilProcess hil(kEmu, "--scenario " + kScenario + " --key " + (d / "board.key").string(), (d / "hil.log").string());
  ASSERT_GT(hil.port, 0) << "rins-emu hil did not start";
  const std::string rins = kRins + " --link " + hil.link() + " ";
  ProcResult r = run(rins + "status");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("mode          coarse-align"), std::string::npos) << r.out;  // booted at start

  r = run(rins + "params get " + (d / "p.json").string());
  ASSERT_EQ(r.status, 0) << r.out;
  nlohmann::json p = nlohmann::json::parse(std::ifstream(d / "p.json"));
  EXPECT_EQ(p["parameters"].size(), 34u);
  EXPECT_EQ(p["parameters"]["gyro.bias.x"]["unit"], "deg/h");
  p["parameters"]["gyro.bias.x"]["value"] = 0.0125;
  std::ofstream(d / "p2.json") << p.dump();

  // default (development) key and a wrong key: refused, one line, status 1, store unchanged
  for (const std::string& key : {std::string(), " --key " + (d / "wrong.key").string()}) {
    r = run(kRins + key + " --link " + hil.link() + " params set " + (d / "p2.json").string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("authentication failed"), std::string::npos) << r.out;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
  }
  r = run(rins + "params get -");
  EXPECT_EQ(nlohmann::json::parse(r.out)["parameters"]["gyro.bias.x"]["value"].get<double>(), 0.0);
  // the board's key: written and verified by read-back
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " params set " +
          (d / "p2.json").string());
  EXPECT_EQ(r.status, 0) << r.out;
  r = run(rins + "params get -");  // SI doubles in the board's store: 0.0125 deg/h within an ulp
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(r.out)["parameters"]["gyro.bias.x"]["value"].get<double>(), 0.0125);
  // a typo in a parameter name is bad input (2) naming the field
  std::ofstream(d / "typo.json") << R"({"parameters": {"gyro.bias.q": 1.0}})";
  r = run(rins + "params set " + (d / "typo.json").string());
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("parameters.gyro.bias.q: unknown parameter"), std::string::npos) << r.out;

  // firmware image: mkimage, flash with progress, then reboot activates the new version
  {
    std::ofstream bin(d / "fw.bin", std::ios::binary);
    for (int i = 0; i < 10000; ++i) bin.put(static_cast<char>(i * 7));
  }
  r = run(kRins + " mkimage " + (d / "fw.bin").string() + " --out " + (d / "fw.img").string() + " --version 1.2.3");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(fs::file_size(d / "fw.img"), 10064u);
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " flash " + (d / "fw.img").string());
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("100.0%"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("digest verified"), std::string::npos) << r.out;
  // a corrupted image is refused locally (bad input)
  {
    std::fstream f(d / "fw.img", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(5000);
    f.put('X');
  }
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " flash " + (d / "fw.img").string());
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("SHA-256"), std::string::npos) << r.out;
  EXPECT_EQ(run(rins + "reboot").status, 0);
  r = run(rins + "status");
  EXPECT_NE(r.out.find("firmware      1.2.3"), std::string::npos) << r.out;
  // results before any calibration: a clear failure
  r = run(rins + "results --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no calibration results"), std::string::npos) << r.out;
  fs::remove_all(d);
}
