// The board link inside the firmware, over TCP against `rins-emu hil` (emu::Harness + app::Firmware
// + app::LinkService): parameters written with `rins params set` are in the firmware's parameter
// store in flash (they survive `rins reboot` and a restart of the tool with --flash); a firmware
// image uploaded with `rins flash` boots after `rins reboot`, one that does not confirm itself is
// rolled back, a corrupt one is never booted; and the calibration through the link gives the same
// parameters, bit for bit, as `rins-emu calibrate --passes 2` and `rins-emu run --passes 2`; `rins
// key set` stores a new key in the board's flash: the old key is refused, also after a restart.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "proc.h"

using namespace rins::host::test;
namespace fs = std::filesystem;

namespace {

const std::string kRins = RINS_BIN, kEmu = RINS_EMU_BIN;
const std::string kScenario = std::string(RINS_SOURCE_DIR) + "/tests/app/scenarios/calib-store-short.toml";

fs::path tmpdir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("rins_hil_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

nlohmann::json params_get(const std::string& link) {
  const ProcResult r = run(kRins + " --link " + link + " params get -");
  EXPECT_EQ(r.status, 0) << r.out;
  return nlohmann::json::parse(r.out)["parameters"];
}

std::string status(const std::string& link) {
  const ProcResult r = run(kRins + " --link " + link + " status");
  EXPECT_EQ(r.status, 0) << r.out;
  return r.out;
}

}  // namespace

TEST(HilLink, ParamsSetSurviveRebootAndToolRestart) {
  const fs::path d = tmpdir("params");
  const std::string flash = (d / "board.img").string();
  const std::string args = "--scenario " + kScenario + " --flash " + flash;
  // (a value that is not 0 before, so a store that drops the write cannot pass)
  const std::vector<std::pair<std::string, double>> set = {
      {"gyro.bias.x", 0.0125}, {"accel.scale.y", 123.456}, {"timing.accel_lag", 0.3333}, {"accel.kw.z", -1.7}};
  std::string counter_line;
  nlohmann::json written;
  {
    HilProcess hil(kEmu, args, (d / "hil1.log").string());
    ASSERT_GT(hil.port, 0);
    nlohmann::json p = params_get(hil.link());
    ASSERT_EQ(p.size(), 34u);
    EXPECT_EQ(p["gyro.bias.x"]["value"].get<double>(), 0.0);
    nlohmann::json w;
    for (const auto& [name, v] : set) w["parameters"][name] = {{"value", v}, {"unit", p[name]["unit"]}};
    std::ofstream(d / "set.json") << w.dump();
    ProcResult r = run(kRins + " --link " + hil.link() + " params set " + (d / "set.json").string());
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("4 parameters written and verified"), std::string::npos) << r.out;
    written = params_get(hil.link());
    for (const auto& [name, v] : set) {  // SI doubles in the store: exact or within 1 ulp
      const double back = written[name]["value"].get<double>();
      EXPECT_LE(std::fabs(back - v), std::fabs(std::nextafter(v, 2.0 * v) - v)) << name;
    }
    // A set the firmware's compensation refuses (I + S_g singular): rejected, nothing changes.
    std::ofstream(d / "bad.json") << R"({"parameters": {"gyro.scale.x": -1000000.0}})";
    r = run(kRins + " --link " + hil.link() + " params set " + (d / "bad.json").string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("compensation matrix singular (I + S_g"), std::string::npos) << r.out;
    // Out of its range (1e30 deg/h): refused naming the parameter and the range.
    std::ofstream(d / "huge.json") << R"({"parameters": {"gyro.bias.x": 1e30}})";
    r = run(kRins + " --link " + hil.link() + " params set " + (d / "huge.json").string());
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("parameter gyro.bias.x out of range [-1000, 1000] deg/h"), std::string::npos) << r.out;
    EXPECT_EQ(params_get(hil.link())["gyro.scale.x"]["value"].get<double>(), 0.0);

    r = run(kRins + " --link " + hil.link() + " reboot");
    ASSERT_EQ(r.status, 0) << r.out;
    const std::string st = status(hil.link());
    EXPECT_NE(st.find("uptime        0.0"), std::string::npos) << st;  // a new boot
    p = params_get(hil.link());
    EXPECT_EQ(p, written);  // every value, bit for bit, from the flash
    EXPECT_EQ(p["gyro.scale.x"]["value"].get<double>(), 0.0);
    const auto at = st.find("auth counter");
    ASSERT_NE(at, std::string::npos);
    counter_line = st.substr(at, st.find('\n', at) - at);
    EXPECT_NE(counter_line, "auth counter  0") << st;
  }
  ASSERT_TRUE(fs::exists(flash));
  EXPECT_NE(read_text(d / "hil1.log").find("hil: reboot"), std::string::npos);
  {
    HilProcess hil(kEmu, args, (d / "hil2.log").string());  // the tool restarted, same flash file
    ASSERT_GT(hil.port, 0);
    EXPECT_EQ(params_get(hil.link()), written);
    // The replay counter is in flash too: an old command cannot be replayed after a restart.
    const std::string st = status(hil.link());
    EXPECT_NE(st.find(counter_line), std::string::npos) << st;
  }
  fs::remove_all(d);
}

TEST(HilLink, KeySetReplacesTheFactoryKeyAcrossAToolRestart) {
  const fs::path d = tmpdir("keyset");
  const std::string factory = (d / "factory.key").string(), fresh = (d / "new.key").string();
  ASSERT_EQ(run(kRins + " keygen --out " + factory).status, 0);
  ASSERT_EQ(run(kRins + " keygen --out " + fresh).status, 0);
  std::ofstream(d / "set.json") << R"({"parameters": {"gyro.bias.x": {"value": 0.5, "unit": "deg/h"}}})";
  const std::string set = " params set " + (d / "set.json").string();
  const std::string args = "--scenario " + kScenario + " --flash " + (d / "board.img").string() + " --key " + factory;
  {
    HilProcess hil(kEmu, args, (d / "hil1.log").string());
    ASSERT_GT(hil.port, 0);
    const std::string rins = kRins + " --link " + hil.link();
    ProcResult r = run(rins + " key set --key-file " + fresh);  // signed with the development key: refused
    EXPECT_EQ(r.status, 1) << r.out;
    // The public development key is never offered as a board key (bad input, nothing sent).
    const std::string dev = (d / "dev.key").string();
    ASSERT_EQ(run("printf 'rins development link key v1' | sha256sum | cut -c1-64 > " + dev).status, 0);
    r = run(rins + " --key " + factory + " key set --key-file " + dev);
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("public development key"), std::string::npos) << r.out;
    r = run(rins + " --key " + factory + " key set --key-file " + fresh);
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("board key replaced"), std::string::npos) << r.out;
    r = run(rins + " --key " + factory + set);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("authentication failed"), std::string::npos) << r.out;
    EXPECT_EQ(run(rins + " --key " + fresh + set).status, 0);
  }
  HilProcess hil(kEmu, args, (d / "hil2.log").string());  // the same --key: the stored key wins
  ASSERT_GT(hil.port, 0);
  const std::string rins = kRins + " --link " + hil.link();
  EXPECT_EQ(run(rins + " --key " + factory + set).status, 1);
  EXPECT_EQ(run(rins + " --key " + fresh + set).status, 0);
  std::ifstream f(hil.log);
  const std::string log((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("link key: stored (KEY_SET)"), std::string::npos) << log;
  fs::remove_all(d);
}

TEST(HilLink, FlashedImageBootsAfterRebootCorruptOneNever) {
  const fs::path d = tmpdir("image");
  const std::string flash = (d / "board.img").string();
  const std::string args = "--scenario " + kScenario + " --flash " + flash;
  auto mkimage = [&](const std::string& name, const std::string& version, int salt) {
    {
      std::ofstream bin(d / (name + ".bin"), std::ios::binary);
      for (int i = 0; i < 30000; ++i) bin.put(static_cast<char>(i * 13 + salt));
    }
    const ProcResult r = run(kRins + " mkimage " + (d / (name + ".bin")).string() + " --out " +
                             (d / (name + ".img")).string() + " --version " + version);
    EXPECT_EQ(r.status, 0) << r.out;
    return (d / (name + ".img")).string();
  };
  const std::string v1 = mkimage("v1", "1.2.3", 1), v2 = mkimage("v2", "2.0.0", 2), v3 = mkimage("v3", "3.0.0", 3);
  {
    // Real time: a signed REBOOT is two requests (GET_AUTH_INFO, then REBOOT), between which emulated
    // time would run on as fast as the PC allows; "rebooted before it confirms" needs a clock.
    HilProcess hil(kEmu, args + " --realtime", (d / "hil1.log").string());
    ASSERT_GT(hil.port, 0);
    const std::string L = " --link " + hil.link() + " ";
    EXPECT_NE(status(hil.link()).find("firmware      0.2.0"), std::string::npos);
    ProcResult r = run(kRins + L + "flash " + v1);
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(status(hil.link()).find("firmware      0.2.0"), std::string::npos);  // active after reboot only
    ASSERT_EQ(run(kRins + L + "reboot").status, 0);
    EXPECT_NE(status(hil.link()).find("firmware      1.2.3"), std::string::npos);
    // Let it run healthy (3 s of board time): the new image confirms itself.
    r = run(kRins + L + "watch --rate-hz 1 --count 3");
    ASSERT_EQ(r.status, 0) << r.out;
    ASSERT_EQ(run(kRins + L + "reboot").status, 0);
    EXPECT_NE(status(hil.link()).find("firmware      1.2.3"), std::string::npos);

    // An image that never confirms itself (rebooted before its first healthy second): rolled back.
    ASSERT_EQ(run(kRins + L + "flash " + v3).status, 0);
    ASSERT_EQ(run(kRins + L + "reboot").status, 0);  // boots 3.0.0 on trial ...
    ASSERT_EQ(run(kRins + L + "reboot").status, 0);  // ... and resets before it confirms
    EXPECT_NE(status(hil.link()).find("firmware      1.2.3"), std::string::npos);

    r = run(kRins + L + "flash " + v2);  // staged, then the board is switched off
    ASSERT_EQ(r.status, 0) << r.out;
  }
  const std::string log1 = read_text(d / "hil1.log");
  EXPECT_NE(log1.find("firmware 3.0.0 (new image on trial)"), std::string::npos) << log1;
  EXPECT_NE(log1.find("firmware 1.2.3 (rolled back"), std::string::npos) << log1;
  // One bit of the staged 2.0.0 body flips in flash (image slot 1: sectors 36.., body at +256).
  {
    std::fstream f(flash, std::ios::in | std::ios::out | std::ios::binary);
    const std::streamoff at = 36 * 4096 + 256 + 20000;
    f.seekg(at);
    const char c = static_cast<char>(f.get());
    f.seekp(at);
    f.put(static_cast<char>(c ^ 0x04));
  }
  {
    HilProcess hil(kEmu, args, (d / "hil2.log").string());  // boots with the corrupt pending image
    ASSERT_GT(hil.port, 0);
    EXPECT_NE(status(hil.link()).find("firmware      1.2.3"), std::string::npos);
    ASSERT_EQ(run(kRins + " --link " + hil.link() + " reboot").status, 0);
    EXPECT_NE(status(hil.link()).find("firmware      1.2.3"), std::string::npos);
  }
  const std::string log2 = read_text(d / "hil2.log");
  EXPECT_NE(log2.find("firmware 1.2.3 (new image rejected"), std::string::npos) << log2;
  EXPECT_EQ(log2.find("firmware 2.0.0"), std::string::npos) << log2;
  fs::remove_all(d);
}

TEST(HilLink, CalibrationThroughTheLinkEqualsCalibrateAndRunBitForBit) {
  const fs::path d = tmpdir("cal");
  const std::string seed = " --seed 5";
  ProcResult r = run(kEmu + " calibrate --scenario " + kScenario + seed + " --passes 2 --out " + (d / "cal").string());
  ASSERT_EQ(r.status, 0) << r.out;
  r = run(kEmu + " run --scenario " + kScenario + seed + " --passes 2 --quiet --out " + (d / "run").string());
  ASSERT_EQ(r.status, 0) << r.out;
  {
    HilProcess hil(kEmu, "--scenario " + kScenario + seed + " --flash " + (d / "board.img").string(),
                   (d / "hil.log").string());
    ASSERT_GT(hil.port, 0);
    const std::string L = " --link " + hil.link() + " ";
    // Boot 1 from the empty store: CAL_START in coarse alignment arms the path after fine alignment.
    r = run(kRins + L + "calibrate --wait");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("100.0%"), std::string::npos) << r.out;
    r = run(kRins + L + "status");
    EXPECT_NE(r.out.find("mode          navigating"), std::string::npos) << r.out;  // it runs on
    ASSERT_EQ(run(kRins + L + "results --json --out " + (d / "boot1.json").string()).status, 0);
    // Boot 2 from the stored set.
    ASSERT_EQ(run(kRins + L + "reboot").status, 0);
    r = run(kRins + L + "calibrate --wait");
    ASSERT_EQ(r.status, 0) << r.out;
    ASSERT_EQ(run(kRins + L + "results --json --out " + (d / "hil.json").string()).status, 0);
  }
  const nlohmann::json c = nlohmann::json::parse(std::ifstream(d / "cal" / "calibration.json"));
  const nlohmann::json n = nlohmann::json::parse(std::ifstream(d / "run" / "calibration.json"));
  const nlohmann::json h = nlohmann::json::parse(std::ifstream(d / "hil.json"));
  const nlohmann::json h1 = nlohmann::json::parse(std::ifstream(d / "boot1.json"));
  ASSERT_EQ(c["parameters"].size(), 34u);
  int compared = 0, moved = 0;
  for (const auto& [name, v] : c["parameters"].items()) {
    ASSERT_TRUE(h["parameters"].contains(name)) << name;
    EXPECT_EQ(v["value"].get<double>(), h["parameters"][name]["value"].get<double>()) << name;
    EXPECT_EQ(v["sigma"].get<double>(), h["parameters"][name]["sigma"].get<double>()) << name;
    EXPECT_EQ(v["value"].get<double>(), n["parameters"][name]["value"].get<double>()) << name;
    EXPECT_EQ(v["sigma"].get<double>(), n["parameters"][name]["sigma"].get<double>()) << name;
    if (h1["parameters"][name]["value"].get<double>() != v["value"].get<double>()) ++moved;
    ++compared;
  }
  EXPECT_EQ(compared, 34);
  EXPECT_GT(moved, 30);  // boot 2 really started from boot 1's stored set
  for (const char* k : {"roll_deg", "pitch_deg", "heading_deg"}) {
    EXPECT_EQ(c["alignment"][k]["value"].get<double>(), h["alignment"][k]["value"].get<double>()) << k;
    EXPECT_EQ(c["alignment"][k]["sigma"].get<double>(), h["alignment"][k]["sigma"].get<double>()) << k;
  }
  EXPECT_EQ(c["duration_s"].get<double>(), h["duration_s"].get<double>());
  EXPECT_EQ(c["model"], h["model"]);
  // The lever-arm sums and the filter summary come over the link too (Results v2).
  ASSERT_TRUE(h.contains("derived"));
  for (const char* k : {"lever.total.x", "lever.total.y", "lever.total.z"}) {
    EXPECT_EQ(c["derived"][k]["value"].get<double>(), h["derived"][k]["value"].get<double>()) << k;
    EXPECT_EQ(c["derived"][k]["sigma"].get<double>(), h["derived"][k]["sigma"].get<double>()) << k;
  }
  for (const char* k : {"epochs", "scalar_updates", "gated", "recoveries", "covariance_resets"})
    EXPECT_EQ(c["filter"][k].get<std::uint32_t>(), h["filter"][k].get<std::uint32_t>()) << k;
  EXPECT_EQ(c["filter"]["path_s"].get<double>(), h["filter"]["path_s"].get<double>());
  EXPECT_EQ(h["filter"]["start"], "calibrated");
  EXPECT_EQ(h1["filter"]["start"], "nominal");
  fs::remove_all(d);
}

TEST(HilLink, AbortRestoresTheStartingSetAndNavigationStartsANewPath) {
  const fs::path d = tmpdir("abort");
  // The short scenario with 300 s stages (a 910 s path): the board's time runs while any client is
  // connected, so the path must outlast the commands between the start and the abort below.
  std::ifstream in(kScenario);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = "stage_period_s = 30";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "stage_period_s = 300");
  const fs::path scn = d / "long-path.toml";
  std::ofstream(scn) << text;
  HilProcess hil(kEmu, "--scenario " + scn.string(), (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  const std::string L = " --link " + hil.link() + " ";
  // Alignment: CAL_START arms the path, CAL_ABORT disarms it; fine alignment then goes to navigation.
  ASSERT_EQ(run(kRins + L + "calibrate").status, 0);
  EXPECT_NE(status(hil.link()).find("calibration   running"), std::string::npos);
  ProcResult r = run(kRins + L + "calibrate --abort");
  ASSERT_EQ(r.status, 0) << r.out;
  ASSERT_EQ(run(kRins + L + "watch --rate-hz 1 --count 130").status, 0);  // past coarse 60 s + fine 60 s
  std::string st = status(hil.link());
  EXPECT_NE(st.find("mode          navigating"), std::string::npos) << st;
  EXPECT_NE(st.find("calibration   aborted"), std::string::npos) << st;
  // Navigation: a new path from the navigation state; aborted on the way, the compensation is the
  // starting set again (the filter fed its intermediate estimates to it during the path).
  ASSERT_EQ(run(kRins + L + "calibrate").status, 0);
  ASSERT_EQ(run(kRins + L + "watch --rate-hz 1 --count 40").status, 0);
  st = status(hil.link());
  EXPECT_NE(st.find("mode          calibrating"), std::string::npos) << st;
  r = run(kRins + L + "watch --rate-hz 1 --count 1 --all");
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;  // estimates and sigmas on the path
  const nlohmann::json during = params_get(hil.link());
  int fed = 0;
  for (const auto& [name, v] : during.items()) fed += v["value"].get<double>() != 0.0;
  EXPECT_GT(fed, 0);
  r = run(kRins + L + "calibrate --abort");
  ASSERT_EQ(r.status, 0) << r.out;
  ASSERT_EQ(run(kRins + L + "watch --rate-hz 1 --count 2").status, 0);
  st = status(hil.link());
  EXPECT_NE(st.find("mode          navigating"), std::string::npos) << st;
  EXPECT_NE(st.find("calibration   aborted"), std::string::npos) << st;
  const nlohmann::json after = params_get(hil.link());
  for (const auto& [name, v] : after.items()) EXPECT_EQ(v["value"].get<double>(), 0.0) << name;
  r = run(kRins + L + "calibrate --abort");  // nothing running
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("not allowed in the current state"), std::string::npos) << r.out;
  // And a new path from navigation runs to the end.
  r = run(kRins + L + "calibrate --wait");
  EXPECT_EQ(r.status, 0) << r.out;
  r = run(kRins + L + "results --json");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("\"cal_state\": \"done\""), std::string::npos) << r.out;
  fs::remove_all(d);
}
