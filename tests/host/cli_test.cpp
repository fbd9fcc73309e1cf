// build/bin/rins as users run it: every failure is one line and a non-zero status (2 bad usage/input,
// 1 other), against nothing, a foreign URL, and a live `rins-emu hil` (fresh boot): status, params
// get/set with the right and a wrong key (and the development key, warned about), images signed
// with the board's key only, flash with progress, keygen, the development key refused on a
// non-loopback listen address, report on a directory.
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

  // default (development) key and a wrong key: refused, one line, status 1, store unchanged; the
  // development key is also warned about (one more line, before the command)
  for (const std::string& key : {std::string(), " --key " + (d / "wrong.key").string()}) {
    r = run(kRins + key + " --link " + hil.link() + " params set " + (d / "p2.json").string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("authentication failed"), std::string::npos) << r.out;
    const bool dev = key.empty();
    EXPECT_EQ(r.out.find("rins: WARNING: using the public development link key") != std::string::npos, dev) << r.out;
    EXPECT_EQ(count_lines(r.out), dev ? 2 : 1) << r.out;
  }
  // calibration start/abort and reboot are signed too: refused without the board's key
  for (const std::string& cmd : {std::string("calibrate"), std::string("calibrate --abort"), std::string("reboot")}) {
    r = run(kRins + " --key " + (d / "wrong.key").string() + " --link " + hil.link() + " " + cmd);
    EXPECT_EQ(r.status, 1) << cmd << ": " << r.out;
    EXPECT_NE(r.out.find("authentication failed"), std::string::npos) << cmd << ": " << r.out;
  }
  r = run(rins + "status");
  EXPECT_NE(r.out.find("calibration   none"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(d / "hil.log").find("hil: reboot"), std::string::npos);  // not rebooted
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
  // signed with the development key (warned), not this board's: refused at the commit, never booted
  r = run(kRins + " mkimage " + (d / "fw.bin").string() + " --out " + (d / "dev.img").string() + " --version 9.9.9");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("WARNING: using the public development link key"), std::string::npos) << r.out;
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " flash " + (d / "dev.img").string());
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("image MAC does not verify"), std::string::npos) << r.out;
  r = run(kRins + " --key " + (d / "board.key").string() + " mkimage " + (d / "fw.bin").string() + " --out " +
          (d / "fw.img").string() + " --version 1.2.3");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(fs::file_size(d / "fw.img"), 10096u);  // header 64 + body + MAC 32
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " flash " + (d / "fw.img").string());
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("100.0%"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("SHA-256 and MAC verified"), std::string::npos) << r.out;
  // a corrupted image is refused locally (bad input)
  {
    std::fstream f(d / "fw.img", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(5000);
    f.put('X');
  }
  r = run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " flash " + (d / "fw.img").string());
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("SHA-256"), std::string::npos) << r.out;
  EXPECT_EQ(run(kRins + " --key " + (d / "board.key").string() + " --link " + hil.link() + " reboot").status, 0);
  r = run(rins + "status");
  EXPECT_NE(r.out.find("firmware      1.2.3"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(d / "hil.log").find("WARNING"), std::string::npos);  // the board has its own key
  // results before any calibration: a clear failure
  r = run(rins + "results --json");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no calibration results"), std::string::npos) << r.out;
  fs::remove_all(d);
}

TEST(RinsCli, KeygenWritesAFreshSecretKeyAndNeverOverwrites) {
  const fs::path d = tmpdir("keygen");
  const fs::path k = d / "board.key";
  ProcResult r = run(kRins + " keygen --out " + k.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(fs::file_size(k), 65u);  // 64 hex digits + newline
  EXPECT_EQ(fs::status(k).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  const std::string first = read_text(k);
  r = run(kRins + " keygen --out " + k.string());
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("exists"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(k), first);
  ASSERT_EQ(run(kRins + " keygen --out " + (d / "second.key").string()).status, 0);
  EXPECT_NE(read_text(d / "second.key"), first);  // random
  // the key works as --key (an image signed with it)
  std::ofstream(d / "fw.bin") << "firmware";
  EXPECT_EQ(run(kRins + " --key " + k.string() + " mkimage " + (d / "fw.bin").string() + " --out " +
                (d / "fw.img").string()).status, 0);
  fs::remove_all(d);
}

TEST(RinsCli, HilRefusesTheDevelopmentKeyOnANonLoopbackAddress) {
  const fs::path d = tmpdir("devkey");
  ProcResult r = run(kEmu + " hil --scenario " + kScenario + " --listen 0.0.0.0:0");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("refusing a non-loopback address with the public development key"), std::string::npos) << r.out;
  {
    HilProcess hil(kEmu, "--scenario " + kScenario, (d / "hil.log").string());
    ASSERT_GT(hil.port, 0);
  }
  EXPECT_NE(read_text(d / "hil.log").find("hil: WARNING: the board uses the public development link key"),
            std::string::npos);
  fs::remove_all(d);
}
