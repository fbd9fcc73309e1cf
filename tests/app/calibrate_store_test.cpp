// rins-emu calibrate --flash FILE: FILE is the emulated board's flash; the firmware stores the
// calibration results in its parameter store there.
//  - End to end on a 220 s scenario (tests/app/scenarios/calib-store-short.toml): calibrate, then
//    `rins-emu run --flash` boots with "stored parameters loaded", and app::Firmware booted from the
//    image uses exactly the calibration.json estimates (to the JSON's round-trip precision: the
//    store itself holds the SI doubles bit for bit). A second calibrate with another seed keeps two
//    valid copies with consecutive sequence numbers, the older one intact.
//  - A bad FILE (wrong size, a directory, no such directory) exits 2 with one line naming it, and
//    nothing is written.
// The save itself is the firmware's (app::ParamStore after a completed self-calibration); its power
// cuts at every flash operation are in param_store_test.cpp.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/firmware.h"
#include "app/param_store.h"
#include "common/units.h"
#include "hal_emu/emu_board.h"
#include "emu/harness.h"

using namespace rins;
namespace fs = std::filesystem;

namespace {

const std::string kBin = RINS_EMU_BIN;
const std::string kScn = std::string(RINS_SOURCE_DIR) + "/tests/app/scenarios/calib-store-short.toml";

std::string tmpdir() {
  static const std::string d = [] {
    const std::string p = ::testing::TempDir() + "calib_store_" + std::to_string(::getpid());
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

struct CmdResult {
  int status;
  std::string out, err;
};
std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
CmdResult run(const std::string& args) {
  const std::string o = tmpdir() + "/cmd.out", e = tmpdir() + "/cmd.err";
  const int rc = std::system((kBin + " " + args + " > " + o + " 2> " + e).c_str());
  return CmdResult{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(o), slurp(e)};
}

// The estimates of calibration.json, converted to SI with the name table.
ImuParams json_estimates(const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(slurp(path));
  ImuParams p;
  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    imu_param_si(p, i) = j.at("parameters").at(info.name).at("value").get<double>() * info.si_per_unit;
  }
  return p;
}

// JSON holds value_SI / si_per_unit as a round-trip double; back in SI that is within a few ulp.
void expect_equal_to_json_precision(const ImuParams& used, const ImuParams& json, const char* what) {
  int nonzero = 0;
  for (int i = 0; i < kNumImuParams; ++i) {
    const double a = imu_param_si(used, i), b = imu_param_si(json, i);
    EXPECT_LE(std::fabs(a - b), 4.0 * std::numeric_limits<double>::epsilon() * std::fabs(b))
        << what << ": " << imu_param_info(i).name << " " << a << " vs " << b;
    nonzero += a != 0.0;
  }
  EXPECT_EQ(nonzero, kNumImuParams) << what << ": every parameter is estimated (none exactly 0)";
}

std::vector<std::uint8_t> read_image(const std::string& path) {
  const std::string s = slurp(path);
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

// app::Firmware booted on a fresh emulated board from a flash image file, as `rins-emu run` does.
struct Booted {
  ImuParams used;
  bool loaded = false;
  std::uint32_t flags = 0;
};
Booted boot_from(const std::string& image_path) {
  hal_emu::EmuBoard board;
  EXPECT_TRUE(board.flash().load_image(read_image(image_path)));
  app::FirmwareConfig cfg;
  cfg.use_store = true;
  cfg.prior.b_g_radps = Vec3(1, 2, 3) * units::kDph_radps;  // distinct from any estimate
  app::Firmware fw(board.hal(), cfg, nullptr);
  board.stop_at(10'000'000);
  board.start();
  Booted b;
  EXPECT_TRUE(fw.boot());
  b.loaded = fw.stored_params_loaded();
  b.used = fw.compensation().params();
  return b;
}

}  // namespace

TEST(CalibrateStore, CalibrateThenRunBootsWithTheCalibratedEstimatesAndTwoRunsKeepTwoCopies) {
  const std::string F = tmpdir() + "/flash.bin", d1 = tmpdir() + "/cal1", d2 = tmpdir() + "/cal2";
  fs::remove(F);
  // One boot per calibrate (--passes 1): one stored set per command, which this test counts.
  const CmdResult c1 = run("calibrate --scenario " + kScn + " --out " + d1 + " --passes 1 --flash " + F);
  ASSERT_EQ(c1.status, 0) << c1.out << c1.err;
  EXPECT_NE(c1.out.find("stored parameter set seq 1 (run 1) in " + F), std::string::npos) << c1.out;
  const ImuParams e1 = json_estimates(d1 + "/calibration.json");
  ASSERT_EQ(fs::file_size(F), emu::make_board_flash().raw().size());

  // rins-emu run boots with it (and writes the image back at the end).
  const CmdResult r = run("run --scenario " + kScn + " --flash " + F + " --out " + tmpdir() + "/run1 --duration-s 2 --quiet");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_NE(slurp(tmpdir() + "/run1/log.txt").find("boot: stored parameters loaded"), std::string::npos);
  {
    const Booted b = boot_from(F);
    EXPECT_TRUE(b.loaded);
    expect_equal_to_json_precision(b.used, e1, "after calibrate 1 + run");
  }

  // Second calibration, other noise seed, booting from the stored set: seq 2 newest, seq 1 still
  // valid as the second copy.
  const CmdResult c2 = run("calibrate --scenario " + kScn + " --out " + d2 + " --seed 12 --passes 1 --flash " + F);
  ASSERT_EQ(c2.status, 0) << c2.out << c2.err;
  EXPECT_NE(c2.out.find("stored parameter set seq 2 (run 2)"), std::string::npos) << c2.out;
  EXPECT_NE(c2.out.find("previous set kept"), std::string::npos) << c2.out;
  const ImuParams e2 = json_estimates(d2 + "/calibration.json");
  EXPECT_NE(imu_param_si(e1, 0), imu_param_si(e2, 0)) << "the two runs must differ for this test to mean anything";
  {
    const Booted b = boot_from(F);
    EXPECT_TRUE(b.loaded);
    expect_equal_to_json_precision(b.used, e2, "after calibrate 2");
  }
  hal_emu::EmuFlash fl = emu::make_board_flash();
  ASSERT_TRUE(fl.load_image(read_image(F)));
  app::ParamStore st(fl);
  app::StoredParams sp;
  ASSERT_EQ(st.load(&sp), app::StoreStatus::kOk);
  EXPECT_EQ(st.valid_copies(), 2);
  EXPECT_EQ(sp.seq, 2u);
  EXPECT_EQ(sp.meta.run_count, 2u);
  EXPECT_EQ(sp.meta.source, 1u);
  // Meta: the end of the rotation path as the firmware's scheduler detected it (the scenario's
  // timeline ends at 220 s; the scheduler closes the path within a few 5 ms cycles of it) and the
  // path time with the filter, as calibration.json reports them.
  const nlohmann::json j2 = nlohmann::json::parse(slurp(d2 + "/calibration.json"));
  EXPECT_EQ(sp.meta.estimate_time_s, j2.at("duration_s").get<double>());
  EXPECT_EQ(sp.meta.duration_s, j2.at("filter").at("path_s").get<double>());
  EXPECT_NEAR(sp.meta.estimate_time_s, 220.0, 0.03);
  EXPECT_NEAR(sp.meta.duration_s, 100.0, 0.03);
  // The other slot (sector 0: the first save) still holds the first set, seq 1.
  app::StoredParams old;
  ASSERT_TRUE(app::ParamStore::decode(fl.raw().data(), &old));
  EXPECT_EQ(old.seq, 1u);
  EXPECT_EQ(old.meta.run_count, 1u);
  expect_equal_to_json_precision(old.params, e1, "slot A after calibrate 2");
}

TEST(CalibrateStore, BadFlashFileExitsTwoNamingItAndWritesNothing) {
  const std::string bad = tmpdir() + "/short.bin";
  {
    std::ofstream o(bad, std::ios::binary);
    o << std::string(1000, '\xff');
  }
  const std::string out = tmpdir() + "/bad_out";
  fs::remove_all(out);
  const CmdResult c = run("calibrate --scenario " + kScn + " --out " + out + " --flash " + bad);
  EXPECT_EQ(c.status, 2);
  EXPECT_NE(c.err.find(bad), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("1000 bytes"), std::string::npos) << c.err;
  EXPECT_EQ(std::count(c.err.begin(), c.err.end(), '\n'), 1) << c.err;
  EXPECT_FALSE(fs::exists(out)) << "nothing written for a bad --flash";
  EXPECT_EQ(fs::file_size(bad), 1000u);

  const CmdResult d = run("calibrate --scenario " + kScn + " --out " + out + " --flash " + tmpdir());
  EXPECT_EQ(d.status, 2);
  EXPECT_NE(d.err.find("not a regular file"), std::string::npos) << d.err;
  const CmdResult e = run("calibrate --scenario " + kScn + " --out " + out + " --flash " + tmpdir() + "/nodir/f.bin");
  EXPECT_EQ(e.status, 2);
  EXPECT_NE(e.err.find("does not exist"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(out));

  const CmdResult h = run("calibrate --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("--flash"), std::string::npos);
}
