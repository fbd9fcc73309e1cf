// `rins report DIR`: calibration report from DIR/calibration.json, DIR/truth.json (optional) and
// DIR/convergence.csv (optional; interfaces.md section 2): a Table-2 style table (truth, estimate, 1-sigma,
// error, error/sigma) and, per parameter group, convergence plots of the estimate with its +-3 sigma
// envelope and the truth line (gnuplot, PNG), in one HTML page.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace rins::host {

struct ConvergenceData {
  std::vector<std::string> columns;          // header names
  std::vector<std::vector<double>> rows;     // one per time step
  int column(const std::string& name) const;  // -1 when absent
};
// Reads a convergence.csv (header line, then numeric rows). Throws InputError naming file and line.
ConvergenceData read_convergence_csv(const std::string& path);

struct ReportRow {
  std::string name, unit;
  double estimate = 0, sigma = 0;
  bool has_truth = false;
  double truth = 0;
};

struct ReportGroup {
  std::string id, title;
  std::vector<int> params;  // indices into imu_params order
};
const std::vector<ReportGroup>& report_groups();

struct ReportOptions {
  std::string dir;
  std::string out_html;       // default DIR/report.html
  std::string gnuplot = "gnuplot";
  bool plots = true;
};
struct ReportSummary {
  std::string html_path;
  std::vector<std::string> png_paths;
  std::vector<ReportRow> rows;
  int outside_3sigma = 0;  // parameters whose |error| > 3 sigma (truth known)
};
ReportSummary write_report(const ReportOptions& opt);

}  // namespace rins::host
