// rins report on a synthetic calibration directory whose convergence is a known analytic process: a
// random constant observed with white noise, for which the Kalman sigma is s(t) = s0 / sqrt(1 + t s0^2/q)
// and the estimate is placed at chosen multiples of sigma from the truth. Asserts the table (values,
// error/sigma, the count outside 3 sigma), the plots (one PNG per group) and input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib_json.h"
#include "common/imu_params.h"
#include "report.h"

using namespace rins;
using namespace rins::host;
namespace fs = std::filesystem;

namespace {
fs::path make_dir(bool truth, const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("rins_report_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  nlohmann::json cal, tr;
  cal["schema"] = "rins-calibration/1";
  tr["schema"] = "rins-truth/1";
  cal["model"] = "paper";
  cal["duration_s"] = 600.0;
  std::ofstream csv(d / "convergence.csv");
  csv << "t_s";
  for (int i = 0; i < kNumImuParams; ++i) csv << ',' << imu_param_info(i).name << ',' << imu_param_info(i).name << ".sigma";
  csv << '\n';
  const double s0 = 10.0, q = 50.0;
  for (int t = 300; t <= 600; ++t) {
    csv << t;
    for (int i = 0; i < kNumImuParams; ++i) {
      const double truth_v = 0.1 * (i + 1);
      const double sig = s0 / std::sqrt(1.0 + (t - 300) * s0 * s0 / q) * (1 + i % 3);
      const double k = (i == 4 || i == 20) ? 5.0 : 0.5;  // two parameters end 5 sigma off
      csv << ',' << truth_v + k * sig << ',' << sig;
      if (t == 600) {
        cal["parameters"][imu_param_info(i).name] = {{"value", truth_v + k * sig}, {"sigma", sig}, {"unit", imu_param_info(i).unit}};
        tr["parameters"][imu_param_info(i).name] = {{"value", truth_v}, {"unit", imu_param_info(i).unit}};
      }
    }
    csv << '\n';
  }
  std::ofstream(d / "calibration.json") << cal.dump(1);
  if (truth) std::ofstream(d / "truth.json") << tr.dump(1);
  return d;
}
}  // namespace

TEST(Report, TableAndPlotsFromAnalyticConvergence) {
  const fs::path d = make_dir(true, "full");
  ReportOptions o;
  o.dir = d.string();
  const ReportSummary s = write_report(o);
  ASSERT_EQ(s.rows.size(), 34u);
  EXPECT_EQ(s.outside_3sigma, 2);
  for (int i = 0; i < kNumImuParams; ++i) {
    const ReportRow& r = s.rows[static_cast<std::size_t>(i)];
    ASSERT_TRUE(r.has_truth);
    EXPECT_NEAR(r.truth, 0.1 * (i + 1), 1e-12);
    const double ratio = std::fabs(r.estimate - r.truth) / r.sigma;
    EXPECT_NEAR(ratio, (i == 4 || i == 20) ? 5.0 : 0.5, 1e-6) << r.name;
  }
  ASSERT_EQ(s.png_paths.size(), report_groups().size());
  for (const auto& png : s.png_paths) {
    std::ifstream f(png, std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << png;
    EXPECT_GT(fs::file_size(png), 10000u) << png;  // real plots, not an empty canvas
  }
  std::ifstream h(s.html_path);
  std::stringstream ss;
  ss << h.rdbuf();
  const std::string html = ss.str();
  for (int i = 0; i < kNumImuParams; ++i) EXPECT_NE(html.find(imu_param_info(i).name), std::string::npos);
  EXPECT_NE(html.find("2 of 34 parameters have |error| &gt; 3&sigma;"), std::string::npos);
  std::size_t imgs = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1)) ++imgs;
  EXPECT_EQ(imgs, report_groups().size());
  // every parameter is in exactly one group
  int n = 0;
  for (const auto& g : report_groups()) n += static_cast<int>(g.params.size());
  EXPECT_EQ(n, kNumImuParams);
  fs::remove_all(d);
}

TEST(Report, WithoutTruthAndBadInput) {
  const fs::path d = make_dir(false, "notruth");
  ReportOptions o;
  o.dir = d.string();
  o.plots = false;
  const ReportSummary s = write_report(o);
  EXPECT_EQ(s.outside_3sigma, 0);
  for (const auto& r : s.rows) EXPECT_FALSE(r.has_truth);
  // a missing parameter names the file and the field
  nlohmann::json cal = nlohmann::json::parse(std::ifstream(d / "calibration.json"));
  cal["parameters"].erase("accel.kw.y");
  std::ofstream(d / "calibration.json") << cal.dump();
  try {
    write_report(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("parameters.accel.kw.y"), std::string::npos) << e.what();
  }
  // a ragged CSV row names its line
  std::ofstream(d / "bad.csv") << "t_s,a,a.sigma\n1,2,3\n2,3\n";
  try {
    read_convergence_csv((d / "bad.csv").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}
