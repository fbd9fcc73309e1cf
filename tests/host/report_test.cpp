// rins report on a synthetic calibration directory whose convergence is a known analytic process
// (report_fixture.h). Asserts the table (values, error/sigma, the counts outside 3 sigma, the lever
// sums), the header (passes, start, gated updates, alignment), the plot data (error = estimate -
// truth, passes end to end in path time), one PNG per group, and input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib_json.h"
#include "common/imu_params.h"
#include "report.h"
#include "report_fixture.h"

using namespace rins;
using namespace rins::host;
using namespace rins::host::testing;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
}  // namespace

TEST(Report, TableAndPlotsFromAnalyticConvergence) {
  const fs::path d = make_report_dir(true, "full");
  ReportOptions o;
  o.dir = d.string();
  const ReportSummary s = write_report(o);
  ASSERT_EQ(s.rows.size(), 37u);
  EXPECT_EQ(s.outside_3sigma, 2);
  EXPECT_EQ(s.derived_outside_3sigma, 0);
  EXPECT_EQ(s.passes, 2);
  for (int i = 0; i < kNumImuParams; ++i) {
    const ReportRow& r = s.rows[static_cast<std::size_t>(i)];
    ASSERT_TRUE(r.has_truth);
    EXPECT_NEAR(r.truth, fixture_truth(i), 1e-12);
    EXPECT_NEAR((r.estimate - r.truth) / r.sigma, fixture_k(i), 1e-6) << r.name;
    EXPECT_EQ(r.unobservable, i >= 27 && i <= 32) << r.name;
  }
  for (int a = 0; a < 3; ++a) {  // the lever sums from "derived", truth = outer + inner
    const ReportRow& r = s.rows[static_cast<std::size_t>(kNumImuParams + a)];
    EXPECT_EQ(r.name, std::string("lever.total.") + "xyz"[a]);
    EXPECT_TRUE(r.derived);
    EXPECT_NEAR(r.truth, fixture_truth(27 + a) + fixture_truth(30 + a), 1e-12);
    EXPECT_NEAR(r.sigma, fixture_sum_sigma(300, a), 1e-9);
    EXPECT_NEAR((r.estimate - r.truth) / r.sigma, 0.5, 1e-6);
  }
  ASSERT_EQ(s.png_paths.size(), report_groups().size());
  for (const auto& png : s.png_paths) {
    std::ifstream f(png, std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << png;
    EXPECT_GT(fs::file_size(png), 10000u) << png;  // real plots, not an empty canvas
  }
  const std::string html = slurp(s.html_path);
  for (int i = 0; i < kNumImuParams; ++i) EXPECT_NE(html.find(imu_param_info(i).name), std::string::npos);
  EXPECT_NE(html.find("2 of 34 parameters have |error| &gt; 3&sigma;"), std::string::npos);
  EXPECT_NE(html.find("0 of 3 lever sums"), std::string::npos);
  // the header: passes with their path time, start, gated updates with their share, alignment
  EXPECT_NE(html.find("<th>passes</th><td>2 "), std::string::npos);
  EXPECT_NE(html.find("path time per pass in convergence.csv: 300 s, 300 s"), std::string::npos);
  EXPECT_NE(html.find("nominal parameters"), std::string::npos);
  EXPECT_NE(html.find("<b>7 gated</b> (0.70 %)"), std::string::npos);
  EXPECT_NE(html.find("coarse 120 s, fine 180 s"), std::string::npos);
  EXPECT_NE(html.find("seed 5"), std::string::npos);
  // heading 359.999 against truth 0.002: -0.003 deg = -10.8 arcsec across the wrap, 0.30 sigma
  EXPECT_NE(html.find("<td>-10.8</td><td>-0.30</td>"), std::string::npos) << html;
  std::size_t imgs = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1)) ++imgs;
  EXPECT_EQ(imgs, report_groups().size());
  // every parameter but the lever split is in exactly one group, the lever sums replace the split
  int n = 0;
  for (const auto& g : report_groups())
    for (const std::string& name : g.names) {
      ++n;
      EXPECT_EQ(name.find("lever.outer"), std::string::npos);
      EXPECT_EQ(name.find("lever.inner"), std::string::npos);
    }
  EXPECT_EQ(n, kNumImuParams - 6 + 3);
  // The plot data: x = path time with pass 2 after pass 1 (300 s), a blank line between the passes,
  // y = estimate - truth = k sigma for the first group (gyro bias x: 0.5 sigma).
  std::ifstream dat(d / "report_png" / "series.dat");
  std::string line;
  std::getline(dat, line);  // comment
  int rows = 0, blanks = 0;
  double x_last = -1;
  while (std::getline(dat, line)) {
    if (line.empty()) {
      ++blanks;
      continue;
    }
    std::istringstream ls(line);
    double x, pass, y, sig;
    ls >> x >> pass >> y >> sig;
    EXPECT_GE(x, x_last);  // pass 2 starts (t_path_s = 0) where pass 1 ended
    x_last = x;
    const double tp = x - (pass - 1) * 300.0;
    EXPECT_NEAR(sig, fixture_sigma(tp, 0), 1e-6 * sig);
    EXPECT_NEAR(y, 0.5 * sig, 1e-6 * sig + 1e-12);
    ++rows;
  }
  EXPECT_EQ(rows, 2 * 301);
  EXPECT_EQ(blanks, 1);
  EXPECT_DOUBLE_EQ(x_last, 600.0);
  // the pass boundary and both labels in the script
  const std::string gp = slurp(d / "report_png" / "plots.gp");
  EXPECT_NE(gp.find("set arrow 1 from 300, graph 0 to 300, graph 1 nohead"), std::string::npos);
  EXPECT_NE(gp.find("'pass 1' at "), std::string::npos);
  EXPECT_NE(gp.find("'pass 2' at "), std::string::npos);
  EXPECT_NE(gp.find("set logscale y"), std::string::npos);
  fs::remove_all(d);
}

TEST(Report, PassesInferredFromTimeWithoutPassColumns) {
  // a file without pass/t_path_s columns: a new pass where t_s goes back, path time from its first row
  const fs::path d = make_report_dir(true, "nopass", 2, false);
  const ConvergenceData c = read_convergence_csv((d / "convergence.csv").string());
  const PassAxis ax = pass_axis(c, "c.csv");
  EXPECT_FALSE(ax.from_columns);
  ASSERT_EQ(ax.start_x_s.size(), 2u);
  EXPECT_DOUBLE_EQ(ax.start_x_s[1], 300.0);
  EXPECT_DOUBLE_EQ(ax.length_s[0], 300.0);
  EXPECT_EQ(ax.pass[300], 1);
  EXPECT_EQ(ax.pass[301], 2);
  EXPECT_DOUBLE_EQ(ax.x_s[301], 300.0);
  ReportOptions o;
  o.dir = d.string();
  const ReportSummary s = write_report(o);
  EXPECT_EQ(s.passes, 2);
  EXPECT_EQ(s.png_paths.size(), report_groups().size());
  const std::string html = slurp(s.html_path);
  EXPECT_NE(html.find("passes are inferred where t_s goes back"), std::string::npos);
  // no lever.total columns: the panel says so
  EXPECT_NE(slurp(d / "report_png" / "plots.gp").find("no column lever.total.x in convergence.csv"), std::string::npos);
  fs::remove_all(d);
}

TEST(Report, WithoutTruthAndBadInput) {
  const fs::path d = make_report_dir(false, "notruth");
  ReportOptions o;
  o.dir = d.string();
  o.plots = false;
  const ReportSummary s = write_report(o);
  EXPECT_EQ(s.outside_3sigma, 0);
  for (const auto& r : s.rows) EXPECT_FALSE(r.has_truth);
  EXPECT_NE(slurp(s.html_path).find("no truth.json: errors unknown"), std::string::npos);
  // a convergence.csv with a header only: no plots, said on the page
  {
    std::ofstream(d / "convergence.csv") << "t_s,gyro.bias.x,gyro.bias.x.sigma,pass,t_path_s\n";
    ReportOptions po = o;
    po.plots = true;
    const ReportSummary e = write_report(po);
    EXPECT_TRUE(e.png_paths.empty());
    EXPECT_NE(slurp(e.html_path).find("convergence.csv has no data rows"), std::string::npos);
  }
  // a truth.json of another schema is refused, naming the file
  std::ofstream(d / "truth.json") << R"({"schema": "rins-montecarlo/1", "parameters": {}})";
  try {
    write_report(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truth.json: schema"), std::string::npos) << e.what();
  }
  fs::remove(d / "truth.json");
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
  // a pass number that goes back names the row
  std::ofstream(d / "pass.csv") << "t_s,pass,t_path_s\n1,1,1\n2,2,1\n3,1,2\n";
  try {
    pass_axis(read_convergence_csv((d / "pass.csv").string()), "pass.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pass.csv: data row 3: pass 1 after pass 2"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

// A result calibration.json flags (one pass from nominal parameters) is flagged at the top of the page.
TEST(Report, WarningsOfTheResultAreShownAtTheTop) {
  const fs::path d = make_report_dir(true, "warn", 1);
  nlohmann::json cal = nlohmann::json::parse(slurp(d / "calibration.json"));
  cal["warnings"] = {kNominalStartWarning};
  std::ofstream(d / "calibration.json") << cal.dump(1);
  ReportOptions o;
  o.dir = d.string();
  o.plots = false;
  const std::string html = slurp(write_report(o).html_path);
  const auto w = html.find("<p class='warning'><b>Warning:</b> self-calibration from nominal");
  ASSERT_NE(w, std::string::npos);
  EXPECT_LT(w, html.find("<table class='meta'>"));
  fs::remove_all(d);
}
