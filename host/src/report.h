// `rins report DIR`: calibration report from DIR/calibration.json, DIR/truth.json (optional) and
// DIR/convergence.csv (optional; interfaces.md sections 2 and 4), one HTML page:
// - a header: model, scenario, seed, passes, starting set, filter counts (gated updates), alignment
//   (durations, attitude at its end);
// - a table per parameter and per lever-arm sum: truth, estimate, 1 sigma, error, error/sigma;
// - per parameter group a figure (gnuplot, PNG), one row per quantity: left the error
//   (estimate - truth) with the +-3 sigma band around zero (without truth: the estimate with its
//   band), right the sigma on a log axis; x = path time with every pass laid end to end, the pass
//   boundaries marked. The lever-arm panels show the sums outer + inner (the observable combination).
#pragma once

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

// The passes of a convergence history laid end to end in path time.
struct PassAxis {
  std::vector<double> x_s;            // per row: path time of the row's pass + the lengths of the passes before
  std::vector<int> pass;              // per row, 1-based
  std::vector<double> start_x_s;      // per pass: x where it starts (0 for pass 1)
  std::vector<double> length_s;       // per pass: its last path time
  bool from_columns = false;          // pass and t_path_s columns present (else inferred from t_s)
};
// With `pass` and `t_path_s` columns: those (pass numbers must not decrease, t_path_s must be finite).
// Without them (a file of a single boot's path): one pass, a new pass wherever t_s goes back, path
// time counted from the first row of each. Throws InputError naming the file and row.
PassAxis pass_axis(const ConvergenceData& d, const std::string& path);

// One row of the table: a parameter of interfaces.md section 3, or a lever sum lever.total.x/y/z.
struct ReportRow {
  std::string name, unit;
  double estimate = 0, sigma = 0;
  bool has_truth = false;
  double truth = 0;
  bool derived = false;      // a lever sum (calibration.json "derived")
  bool unobservable = false; // lever.outer / lever.inner: only their sum is determined
};

// A figure: its quantities by name (parameters, or lever.total.* for the lever sums).
struct ReportGroup {
  std::string id, title;
  std::vector<std::string> names;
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
  std::vector<std::string> png_paths;  // one per report_groups() entry, in that order
  std::vector<ReportRow> rows;         // the 34 parameters in imu_params order, then the 3 lever sums
  int outside_3sigma = 0;              // parameters (of the 34) whose |error| > 3 sigma (truth known)
  int derived_outside_3sigma = 0;      // lever sums whose |error| > 3 sigma
  int passes = 0;                      // passes in convergence.csv (0 without it)
};
ReportSummary write_report(const ReportOptions& opt);

}  // namespace rins::host
