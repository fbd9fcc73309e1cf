// Increment logs through rins-emu export --increments and calibrate --imu-csv: no [path] needed (the
// data end the rotation path), 50 / 100 / 4000 Hz, a given [path] checked against the data, the
// filter's white noise from the log's alignment interval, and a noise-free 19-position
// three-axis-turntable calibration recovered to 0.1 ppm / 0.1 arcsec / 0.1 ug / 0.001 deg/h; the
// Allan fit and the frame-to-increment conversion on their own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "emu/increment_log.h"

namespace {
const std::string kBin = RINS_EMU_BIN;
const std::string kScn = std::string(RINS_SOURCE_DIR) + "/scenarios/";
const std::string kTmp = ::testing::TempDir() + "emu_imulog_" + std::to_string(::getpid());

using rins_test::CmdResult;
CmdResult run(const std::string& args) { return rins_test::run_emu(kBin, kTmp, args); }
nlohmann::json read_json(const std::string& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}
void write(const std::string& p, const std::string& text) { std::ofstream(p) << text; }

// A still base: 20 s coarse + 40 s fine alignment, paper-grade white noise, no bias instability,
// the default board (FOG 0.001 arcsec, PIGA 1e-5 m/s pulses, 4 ms FOG delay). No [path]: the
// export runs the default path, which starts at 240 s, after the 70 s exported.
const char* kStill =
    "schema = \"rins-scenario/1\"\n[site]\nlatitude_deg = 45.0\nlongitude_deg = 10.0\nheight_m = 100.0\n"
    "[timeline]\ncoarse_alignment_s = 20\nfine_alignment_s = 40\n"
    "[noise]\n\"gyro.arw\" = 1.0e-4\n\"gyro.bias_instability\" = 0.0\n\"accel.vrw\" = 2.0\n"
    "\"accel.bias_instability\" = 0.0\n";
}  // namespace

// Tolerances of the white-noise estimate (60 s static at 100 Hz, default board): 30 seeds gave
// relative sd 1.45 % (ARW, RMS of the axes) and 2.6 % (VRW, the PIGA quantisation dominates the
// short taus); 8 % and 13 % are 5.5 and 5 sd (docs/calibration-model.md "Noise from the data").
TEST(ImuLog, NoPathAtThreeRatesWithNoiseFromTheData) {
  const std::string scn = kTmp + "_still.toml";
  write(scn, kStill);
  for (int rate : {50, 100, 4000}) {
    const std::string csv = kTmp + "_still_" + std::to_string(rate) + ".csv", out = kTmp + "_still_out";
    const CmdResult e = run("export --increments --scenario " + scn + " --rate-hz " + std::to_string(rate) +
                            " --seed 7 --to-s 70 --out " + csv);
    ASSERT_EQ(e.status, 0) << e.out;
    const CmdResult c = run("calibrate --scenario " + scn + " --imu-csv " + csv + " --passes 1 --quiet --out " + out);
    ASSERT_EQ(c.status, 0) << rate << " Hz: " << c.out;
    const nlohmann::json j = read_json(out + "/calibration.json");
    const nlohmann::json& f = j["filter"];
    EXPECT_EQ(f["input"], "imu-csv");
    // The data end the path: 70 s of data - 60 s of alignment (one 5 ms filter cycle, or a row below 200 Hz).
    EXPECT_NEAR(f["path_s"].get<double>(), 10.0, 0.05) << rate;
    const nlohmann::json& g = f["noise"]["gyro_arw"];
    const nlohmann::json& a = f["noise"]["accel_vrw"];
    EXPECT_EQ(g["source"], "data");
    EXPECT_EQ(a["source"], "data");
    EXPECT_NEAR(g["value"].get<double>() / 1e-4, 1.0, 0.08) << rate << " Hz";
    EXPECT_NEAR(a["value"].get<double>() / 2.0, 1.0, 0.13) << rate << " Hz";
    EXPECT_NEAR(g["static_s"].get<double>(), 60.0, 0.05);
    EXPECT_LE(g["tau_max_s"].get<double>(), 1.0);
    // At 100 Hz the fitted quantisation is the FOG pulse's, lsb / sqrt(12) = 2.9e-4 arcsec, within 30 %
    // (at 4 kHz the FOG's 200 Hz low-pass shapes the shortest taus).
    if (rate == 100) {
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(g["quantisation"][i].get<double>() / (0.001 / std::sqrt(12.0)), 1.0, 0.3);
    }
    std::remove(csv.c_str());
  }
  // [filter] keys win over the data.
  const std::string scn2 = kTmp + "_still2.toml", csv = kTmp + "_still2.csv", out = kTmp + "_still2_out";
  write(scn2, std::string(kStill) + "[filter]\ngyro_arw_dpsh = 3.0e-4\n");
  ASSERT_EQ(run("export --increments --scenario " + scn + " --rate-hz 100 --to-s 65 --out " + csv).status, 0);
  ASSERT_EQ(run("calibrate --scenario " + scn2 + " --imu-csv " + csv + " --passes 1 --quiet --out " + out).status, 0);
  const nlohmann::json j = read_json(out + "/calibration.json");
  EXPECT_EQ(j["filter"]["noise"]["gyro_arw"]["source"], "scenario");
  EXPECT_DOUBLE_EQ(j["filter"]["noise"]["gyro_arw"]["value"].get<double>(), 3.0e-4);
  EXPECT_EQ(j["filter"]["noise"]["accel_vrw"]["source"], "data");
  std::remove(csv.c_str());
}

TEST(ImuLog, GivenPathIsCheckedAgainstTheDataAndBadRatesAreRefused) {
  const std::string scn = kTmp + "_still.toml", csv = kTmp + "_short.csv", out = kTmp + "_short_out";
  write(scn, kStill);
  ASSERT_EQ(run("export --increments --scenario " + scn + " --rate-hz 100 --to-s 70 --out " + csv).status, 0);
  const std::string with_path = kTmp + "_with_path.toml";
  write(with_path, std::string(kStill) + "[path]\ninitial_static_s = 30\n");
  const CmdResult c = run("calibrate --scenario " + with_path + " --imu-csv " + csv + " --quiet --out " + out);
  EXPECT_EQ(c.status, 2) << c.out;
  EXPECT_NE(c.out.find("the log ends at t = 69.990 s but [path] needs 1710.000 s"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("shorten [path] or drop it to calibrate to the log's end"), std::string::npos) << c.out;
  // A [path] that fits: the path closes at its end (here 10 s into the data after alignment).
  const std::string fits = kTmp + "_fits.toml";
  write(fits, std::string(kStill) + "[path]\ninitial_static_s = 5\nstages = []\n");
  const CmdResult ok = run("calibrate --scenario " + fits + " --imu-csv " + csv + " --passes 1 --quiet --out " + out);
  ASSERT_EQ(ok.status, 0) << ok.out;
  EXPECT_NEAR(read_json(out + "/calibration.json")["filter"]["path_s"].get<double>(), 5.0, 0.05);
  // Rates outside 50 .. 4000 Hz.
  const std::string slow = kTmp + "_25hz.csv";
  write(slow, "t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps\n0.04,0,0,0,0,0,0.39\n0.08,0,0,0,0,0,0.39\n");
  const CmdResult r = run("calibrate --scenario " + scn + " --imu-csv " + slow + " --quiet --out " + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("the rate must be 50 .. 4000 Hz"), std::string::npos) << r.out;
  // A log that ends inside the alignment.
  const std::string tiny = kTmp + "_tiny.csv";
  ASSERT_EQ(run("export --increments --scenario " + scn + " --rate-hz 100 --to-s 30 --out " + tiny).status, 0);
  const CmdResult t = run("calibrate --scenario " + scn + " --imu-csv " + tiny + " --quiet --out " + out);
  EXPECT_EQ(t.status, 2);
  EXPECT_NE(t.out.find("before the end of fine alignment at 60.000 s"), std::string::npos) << t.out;
  // Board input cannot drive body-axis stages.
  const CmdResult b = run("calibrate --scenario " + kScn + "turntable-19pos.toml --quiet --out " + out);
  EXPECT_EQ(b.status, 2);
  EXPECT_NE(b.out.find("export them as an increment log"), std::string::npos) << b.out;
  for (const std::string& p : {csv, slow, tiny}) std::remove(p.c_str());
}

// The row parser (std::from_chars): spaces around the numbers, a '+' sign, exponents and CRLF line
// ends read as the same numbers as the plain form (identical calibration); a bad number, a '+'
// before a '-', too few or too many columns and a number beyond a double's range are refused with
// the file, the line and what is wrong.
TEST(ImuLog, RowParserAcceptsCsvVariantsAndRefusesBadNumbers) {
  const std::string scn = kTmp + "_pstill.toml", csv = kTmp + "_plain.csv", out = kTmp + "_pout";
  write(scn, kStill);
  ASSERT_EQ(run("export --increments --scenario " + scn + " --rate-hz 100 --to-s 70 --out " + csv).status, 0);
  std::vector<std::string> lines;
  {
    std::ifstream f(csv);
    std::string l;
    while (std::getline(f, l)) lines.push_back(l);
  }
  ASSERT_GT(lines.size(), 6500u);
  // Variant: " +x , y" spacing with '+' on every non-negative number, CRLF.
  const auto variant = [](const std::string& l) {
    std::string o, cell;
    std::stringstream ss(l);
    bool first = true;
    while (std::getline(ss, cell, ',')) {
      o += first ? "" : " , ";
      first = false;
      o += (cell[0] != '-' ? " +" : " ") + cell;
    }
    return o + "\r";
  };
  const std::string var = kTmp + "_variant.csv";
  {
    std::ofstream f(var);
    f << lines[0] << "\n";
    for (std::size_t i = 1; i < lines.size(); ++i) f << variant(lines[i]) << "\n";
  }
  const std::string out2 = kTmp + "_pout2";
  ASSERT_EQ(run("calibrate --scenario " + scn + " --imu-csv " + csv + " --passes 1 --quiet --out " + out).status, 0);
  const CmdResult v = run("calibrate --scenario " + scn + " --imu-csv " + var + " --passes 1 --quiet --out " + out2);
  ASSERT_EQ(v.status, 0) << v.out;
  const nlohmann::json a = read_json(out + "/calibration.json"), b = read_json(out2 + "/calibration.json");
  ASSERT_FALSE(a["parameters"].empty());
  EXPECT_EQ(a["parameters"], b["parameters"]);
  EXPECT_EQ(a["alignment"], b["alignment"]);
  // Refused rows: line 3 of the file (the header is line 1).
  const struct {
    const char* row;
    const char* message;
  } bad[] = {
      {"0.02,0,0,0,0,0,0.0981x", "expected 7 numeric columns"},
      {"0.02,0,0,0,0,0", "expected 7 numeric columns"},
      {"0.02,0,0,0,0,0,0.0981,0", "expected 7 numeric columns"},
      {"0.02,0,+-1e-6,0,0,0,0.0981", "expected 7 numeric columns"},
      {"0.02,0,0,0,0,0,1e999", "number out of the range of a double"},
      {"0.02,0,0,0,nan,0,0.0981", "non-finite value"},
  };
  const std::string badf = kTmp + "_bad.csv";
  for (const auto& c : bad) {
    write(badf, lines[0] + "\n0.01,0,0,0,0,0,0.0981\n" + c.row + "\n0.03,0,0,0,0,0,0.0981\n");
    const CmdResult r = run("calibrate --scenario " + scn + " --imu-csv " + badf + " --quiet --out " + out);
    EXPECT_EQ(r.status, 2) << c.row;
    EXPECT_NE(r.out.find(badf + ":3: " + c.message), std::string::npos) << c.row << ": " << r.out;
  }
  for (const std::string& p : {csv, var, badf}) std::remove(p.c_str());
}

// The noise-free 19-position file: every scale, misalignment and bias of the model within 0.1 ppm /
// 0.1 arcsec / 0.1 ug / 0.001 deg/h of the truth; the noise levels at their floors.
TEST(ImuLog, NoiseFreeTurntable19PositionsRecoversEveryParameter) {
  const std::string csv = kTmp + "_tt.csv", out = kTmp + "_tt_out";
  const CmdResult e = run("export --increments --scenario " + kScn + "turntable-19pos.toml --rate-hz 100 --noise-free --out " + csv);
  ASSERT_EQ(e.status, 0) << e.out;
  const CmdResult c = run("calibrate --scenario " + kScn + "turntable-19pos-log.toml --imu-csv " + csv + " --quiet --out " + out);
  ASSERT_EQ(c.status, 0) << c.out;
  const nlohmann::json j = read_json(out + "/calibration.json");
  EXPECT_EQ(j["filter"]["noise"]["gyro_arw"]["source"], "data");
  EXPECT_DOUBLE_EQ(j["filter"]["noise"]["gyro_arw"]["value"].get<double>(), j["filter"]["noise"]["gyro_arw"]["floor"].get<double>());
  EXPECT_DOUBLE_EQ(j["filter"]["noise"]["accel_vrw"]["value"].get<double>(), j["filter"]["noise"]["accel_vrw"]["floor"].get<double>());
  // The truth of turntable-19pos.toml, from the file itself (toml names = parameter names).
  std::map<std::string, double> truth;
  {
    std::ifstream f(kScn + "turntable-19pos.toml");
    std::string line;
    bool in_truth = false;
    while (std::getline(f, line)) {
      if (!line.empty() && line[0] == '[') in_truth = line.rfind("[truth]", 0) == 0;
      if (!in_truth || line.empty() || line[0] != '"') continue;
      const std::size_t q = line.find('"', 1), eq = line.find('=');
      truth[line.substr(1, q - 1)] = std::stod(line.substr(eq + 1));
    }
  }
  ASSERT_EQ(truth.size(), 21u);
  const std::map<std::string, double> tol = {{"gyro.bias", 0.001}, {"gyro.scale", 0.1}, {"gyro.misalign", 0.1},
                                             {"accel.bias", 0.1},  {"accel.scale", 0.1}, {"accel.misalign", 0.1}};
  int checked = 0;
  for (const auto& [name, p] : j["parameters"].items()) {
    const std::string group = name.substr(0, name.rfind('.'));
    const auto t = tol.find(group);
    if (t == tol.end()) continue;
    const double want = truth.count(name) ? truth.at(name) : 0.0;
    EXPECT_NEAR(p["value"].get<double>(), want, t->second) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 21);
  std::remove(csv.c_str());
}

// The Allan fit against its model, Monte Carlo: white rate noise N through a pulse output with
// carried remainder (quantisation lsb, 3x the per-sample white noise, as the FOG's at 4 kHz is 10x)
// on top of a constant rate. 20 seeds of 300 s at 100 Hz: the mean of N within 3 standard errors
// of the truth, the spread of one estimate below 3 % (the Allan variance of 60 000 samples
// over these taus), Q = lsb / sqrt(12) within 10 %.
TEST(ImuLog, AllanFitRecoversWhiteNoiseAndQuantisation) {
  const double dt = 0.01, N = 1e-3, lsb = 3.0 * N * std::sqrt(dt), rate = 0.05;
  const int seeds = 20, n = 30000;
  std::vector<double> est;
  for (int seed = 1; seed <= seeds; ++seed) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
    std::normal_distribution<double> g(0.0, N * std::sqrt(dt));
    std::vector<double> inc(n);
    double acc = 0.0;
    for (int k = 0; k < n; ++k) {
      acc += rate * dt + g(rng);
      const double pulses = std::floor(acc / lsb);
      acc -= pulses * lsb;
      inc[k] = pulses * lsb;
    }
    const rins::emu::WhiteNoiseFit f = rins::emu::fit_white_noise(inc, dt);
    EXPECT_NEAR(f.tau_min_s, 0.02, 1e-12);
    EXPECT_NEAR(f.tau_max_s, 1.0, 1e-12);
    EXPECT_NEAR(f.quantisation / (lsb / std::sqrt(12.0)), 1.0, 0.1) << seed;
    est.push_back(f.white / N);
  }
  double mean = 0.0, var = 0.0;
  for (double e : est) mean += e / seeds;
  for (double e : est) var += (e - mean) * (e - mean) / (seeds - 1);
  const double sd = std::sqrt(var);
  std::printf("Allan fit, %d seeds: N / truth mean %.4f sd %.4f\n", seeds, mean, sd);
  EXPECT_LT(sd, 0.03);
  EXPECT_LT(std::fabs(mean - 1.0), 3.0 * sd / std::sqrt(static_cast<double>(seeds)));
  // A noise-free constant: no white noise.
  const std::vector<double> flat(n, rate * dt);
  EXPECT_EQ(rins::emu::fit_white_noise(flat, dt).white, 0.0);
}

// Frames to increments: PIGA counter differences across the counter's wrap, the PIGA delayed by the
// FOG group delay so that both describe the same interval.
TEST(ImuLog, FrameIncrementsUnwrapCountersAndAlignTheFogDelay) {
  const int bits = 8, delay = 3;
  rins::emu::FrameIncrements fi(2.0, 0.5, bits, delay);
  rins::FpgaFrame f{};
  std::uint32_t c = 250;  // wraps at 256 after a few frames
  int out = 0;
  for (int k = 0; k < 12; ++k) {
    // Frame k: PIGA k pulses (interval k), FOG of interval k - delay (its value = that index).
    c = (c + static_cast<std::uint32_t>(k)) & 0xFFu;
    for (int i = 0; i < 3; ++i) {
      f.piga_count[i] = c;
      f.fog_counts[i] = std::max(0, k - delay);
    }
    rins::Vec3 th, dv;
    if (!fi.push(f, &th, &dv)) continue;
    ++out;
    EXPECT_DOUBLE_EQ(th.x() / 2.0, dv.x() / 0.5) << k;  // same interval
    EXPECT_DOUBLE_EQ(dv.y(), 0.5 * (k - delay)) << k;
  }
  EXPECT_EQ(out, 12 - 1 - delay);
}

// The same frames give the same log: a recording exported with --increments equals the export of
// the scenario it was generated from (same seed); the rows are the frame rate / rate-hz sums.
TEST(ImuLog, RecordingAndScenarioExportTheSameLog) {
  const std::string rec = kTmp + "_ss.rec", a = kTmp + "_ss_rec.csv", b = kTmp + "_ss_scn.csv";
  const std::string scn = kScn + "short-static.toml";
  ASSERT_EQ(run("generate --scenario " + scn + " --out " + rec + " --duration-s 3 --quiet").status, 0);
  ASSERT_EQ(run("export --increments " + rec + " --rate-hz 200 --out " + a).status, 0);
  ASSERT_EQ(run("export --increments --scenario " + scn + " --rate-hz 200 --to-s 3 --out " + b).status, 0);
  std::ifstream fa(a), fb(b);
  const std::string ta((std::istreambuf_iterator<char>(fa)), {}), tb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_EQ(ta, tb);
  // 12000 frames less the first (it starts the counters) and the 16-sample FOG delay, 20 per row: 599 rows.
  EXPECT_EQ(std::count(ta.begin(), ta.end(), '\n'), 1 + 599);
  const CmdResult bad = run("export --increments --scenario " + scn + " --rate-hz 300 --out " + b);
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.out.find("must be 50 .. 4000 Hz and divide the frame rate"), std::string::npos) << bad.out;
  for (const std::string& p : {rec, a, b}) std::remove(p.c_str());
}
