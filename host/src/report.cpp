#include "report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib_json.h"
#include "common/imu_params.h"

namespace rins::host {

namespace fs = std::filesystem;

int ConvergenceData::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

ConvergenceData read_convergence_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path + ": cannot open");
  ConvergenceData d;
  std::string line;
  int lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (d.columns.empty()) {
      d.columns = cells;
      if (d.columns.empty() || d.columns[0] != "t_s")
        throw InputError(path + ":" + std::to_string(lineno) + ": first column must be t_s");
      continue;
    }
    if (cells.size() != d.columns.size())
      throw InputError(path + ":" + std::to_string(lineno) + ": " + std::to_string(cells.size()) +
                       " columns, header has " + std::to_string(d.columns.size()));
    std::vector<double> row(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      char* end = nullptr;
      row[i] = std::strtod(cells[i].c_str(), &end);
      if (end == cells[i].c_str())
        throw InputError(path + ":" + std::to_string(lineno) + ": column " + d.columns[i] + ": not a number");
    }
    d.rows.push_back(std::move(row));
  }
  if (d.columns.empty()) throw InputError(path + ": empty file");
  return d;
}

const std::vector<ReportGroup>& report_groups() {
  static const std::vector<ReportGroup> g = {
      {"gyro_bias", "Gyro bias", {0, 1, 2}},
      {"gyro_scale", "Gyro scale factor", {3, 4, 5}},
      {"gyro_misalign", "Gyro misalignment", {6, 7, 8}},
      {"accel_bias", "Accelerometer bias", {9, 10, 11}},
      {"accel_scale", "Accelerometer scale factor", {12, 13, 14}},
      {"accel_misalign", "Accelerometer misalignment", {15, 16, 17, 18, 19, 20}},
      {"accel_quad", "Accelerometer quadratic coefficient", {21, 22, 23}},
      {"accel_kw", "Accelerometer angular-rate coupling", {24, 25, 26}},
      {"lever_outer", "Outer lever arm", {27, 28, 29}},
      {"lever_inner", "Inner lever arm (size effect)", {30, 31, 32}},
      {"timing", "Accelerometer time lag", {33}},
  };
  return g;
}

namespace {

std::string fmt(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  const double a = std::fabs(v);
  if (a != 0.0 && (a < 1e-3 || a >= 1e5)) std::snprintf(b, sizeof b, "%.4e", v);
  else std::snprintf(b, sizeof b, "%.5g", v);
  return b;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

// y range for a panel: covers the estimate band over the last 80 % of the run (the first part, with the
// prior's large sigma, may leave the plot) and the truth line.
void y_range(const ConvergenceData& d, int ce, int cs, bool has_truth, double truth, double* lo, double* hi) {
  double mn = INFINITY, mx = -INFINITY;
  const std::size_t start = d.rows.size() / 5;
  for (std::size_t i = start; i < d.rows.size(); ++i) {
    const double e = d.rows[i][ce], s = cs >= 0 ? d.rows[i][cs] : 0.0;
    if (!std::isfinite(e)) continue;
    const double sg = std::isfinite(s) ? 3.0 * s : 0.0;
    mn = std::min(mn, e - sg);
    mx = std::max(mx, e + sg);
  }
  if (has_truth) {
    mn = std::min(mn, truth);
    mx = std::max(mx, truth);
  }
  if (!std::isfinite(mn) || !std::isfinite(mx)) {
    mn = -1;
    mx = 1;
  }
  double span = mx - mn;
  if (span <= 0) span = std::max(std::fabs(mx), 1e-9);
  *lo = mn - 0.1 * span;
  *hi = mx + 0.1 * span;
}

}  // namespace

ReportSummary write_report(const ReportOptions& opt) {
  ReportSummary sum;
  const fs::path dir(opt.dir);
  const std::string cal_path = (dir / "calibration.json").string();
  const nlohmann::json cal = read_json_file(cal_path);
  if (!cal.contains("parameters") || !cal["parameters"].is_object())
    throw InputError(cal_path + ": field 'parameters' missing");
  nlohmann::json truth;
  const fs::path truth_path = dir / "truth.json";
  const bool have_truth = fs::exists(truth_path);
  if (have_truth) truth = read_json_file(truth_path.string());

  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    ReportRow r;
    r.name = info.name;
    r.unit = info.unit;
    const auto& p = cal["parameters"];
    if (!p.contains(info.name) || !p[info.name].is_object() || !p[info.name].contains("value") ||
        !p[info.name]["value"].is_number())
      throw InputError(cal_path + ": parameters." + info.name + ".value missing or not a number");
    r.estimate = p[info.name]["value"].get<double>();
    r.sigma = p[info.name].contains("sigma") && p[info.name]["sigma"].is_number() ? p[info.name]["sigma"].get<double>()
                                                                                  : NAN;
    if (have_truth && truth.contains("parameters") && truth["parameters"].contains(info.name)) {
      const auto& t = truth["parameters"][info.name];
      if (t.is_object() && t.contains("value") && t["value"].is_number()) {
        r.has_truth = true;
        r.truth = t["value"].get<double>();
      } else if (t.is_number()) {
        r.has_truth = true;
        r.truth = t.get<double>();
      }
    }
    if (r.has_truth && std::isfinite(r.sigma) && std::fabs(r.estimate - r.truth) > 3.0 * r.sigma) ++sum.outside_3sigma;
    sum.rows.push_back(r);
  }

  const fs::path out_html = opt.out_html.empty() ? dir / "report.html" : fs::path(opt.out_html);
  const fs::path img_dir = out_html.parent_path() / "report_png";
  const fs::path conv_path = dir / "convergence.csv";
  const bool have_conv = fs::exists(conv_path);
  std::vector<std::pair<ReportGroup, std::string>> images;
  if (opt.plots && have_conv) {
    const ConvergenceData d = read_convergence_csv(conv_path.string());
    fs::create_directories(img_dir);
    const fs::path script = img_dir / "plots.gp";
    std::ofstream gp(script);
    gp << "# generated by rins report\nset datafile separator ','\n";
    gp << "set style fill transparent solid 0.25 noborder\nset grid lc rgb '#dddddd'\nset key outside right top vertical font 'Sans,8' spacing 1.2\n";
    const double t_end = d.rows.empty() ? 1.0 : d.rows.back()[0];
    const double t_first = d.rows.empty() ? 0.0 : d.rows.front()[0];
    for (const ReportGroup& g : report_groups()) {
      const int n = static_cast<int>(g.params.size());
      const int cols = n > 3 ? 2 : 1, rows = (n + cols - 1) / cols;
      const std::string png = (img_dir / (g.id + ".png")).string();
      gp << "set terminal pngcairo size " << (cols == 2 ? 1300 : 900) << "," << 60 + 230 * rows
         << " enhanced font 'Sans,10'\n";
      gp << "set output '" << png << "'\n";
      gp << "set multiplot layout " << rows << "," << cols << " title '" << g.title
         << " - estimate, {/Symbol \\261}3{/Symbol s} envelope, truth' font 'Sans,12'\n";
      gp << "set xrange [" << t_first << ":" << (t_end > t_first ? t_end : t_first + 1.0) << "]\n";
      for (int k : g.params) {
        const ImuParamInfo& info = imu_param_info(k);
        const int ce = d.column(info.name), cs = d.column(std::string(info.name) + ".sigma");
        const ReportRow& r = sum.rows[static_cast<std::size_t>(k)];
        gp << "set title '" << info.name << "' noenhanced\nset ylabel '" << info.unit << "' noenhanced\n";
        gp << "set xlabel 't (s)'\n";
        if (ce < 0) {
          gp << "set label 1 'no column in convergence.csv' at graph 0.3,0.5\nplot NaN notitle\nunset label 1\n";
          continue;
        }
        double lo, hi;
        y_range(d, ce, cs, r.has_truth, r.truth, &lo, &hi);
        gp << "set yrange [" << lo << ":" << hi << "]\n";
        gp << "plot ";
        if (cs >= 0)
          gp << "'" << conv_path.string() << "' every ::1 using 1:($" << ce + 1 << "-3*$" << cs + 1 << "):($" << ce + 1
             << "+3*$" << cs + 1 << ") with filledcurves lc rgb '#4a90d9' title '{/Symbol \\261}3{/Symbol s}', ";
        gp << "'" << conv_path.string() << "' every ::1 using 1:" << ce + 1
           << " with lines lw 1.5 lc rgb '#1f3b73' title 'estimate'";
        if (r.has_truth) gp << ", " << r.truth << " with lines dt 2 lw 1.5 lc rgb '#d62728' title 'truth'";
        gp << "\n";
      }
      gp << "unset multiplot\nunset yrange\n";
      images.emplace_back(g, png);
    }
    gp.close();
    const std::string cmd = opt.gnuplot + " '" + script.string() + "' 2>'" + (img_dir / "gnuplot.log").string() + "'";
    if (std::system(cmd.c_str()) != 0)
      throw std::runtime_error("gnuplot failed, see " + (img_dir / "gnuplot.log").string());
    for (auto& im : images) sum.png_paths.push_back(im.second);
  }

  std::ofstream h(out_html);
  if (!h) throw std::runtime_error(out_html.string() + ": cannot write");
  h << "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>rins calibration report</title>\n<style>\n"
       "body{font-family:sans-serif;margin:2em;max-width:1150px}table{border-collapse:collapse;font-size:90%}"
       "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}td:first-child,th:first-child{text-align:left}"
       "tr.bad td{background:#fdd}th{background:#eef}img{max-width:100%;border:1px solid #ddd;margin:6px 0}"
       "</style></head><body>\n";
  h << "<h1>IMU self-calibration report</h1>\n<p>Source: <code>" << html_escape(fs::absolute(dir).string())
    << "</code>";
  if (cal.contains("model") && cal["model"].is_string()) h << ", model <b>" << html_escape(cal["model"].get<std::string>()) << "</b>";
  if (cal.contains("duration_s") && cal["duration_s"].is_number())
    h << ", duration " << fmt(cal["duration_s"].get<double>()) << " s";
  h << ".</p>\n";
  if (cal.contains("alignment") && cal["alignment"].is_object()) {
    h << "<p>Attitude at the end of fine alignment: ";
    for (const char* k : {"roll_deg", "pitch_deg", "heading_deg"}) {
      const auto& a = cal["alignment"];
      if (a.contains(k) && a[k].contains("value"))
        h << k << " = " << fmt(a[k]["value"].get<double>())
          << (a[k].contains("sigma") ? " &plusmn; " + fmt(a[k]["sigma"].get<double>()) : "") << "; ";
    }
    h << "</p>\n";
  }
  h << "<h2>Estimated parameters (Table 2 style)</h2>\n";
  if (have_truth)
    h << "<p>" << sum.outside_3sigma << " of " << kNumImuParams
      << " parameters have |error| &gt; 3&sigma; (highlighted). Error = estimate &minus; truth.</p>\n";
  h << "<table><tr><th>parameter</th><th>unit</th><th>truth</th><th>estimate</th><th>1&sigma;</th><th>error</th>"
       "<th>|error|/&sigma;</th></tr>\n";
  for (const ReportRow& r : sum.rows) {
    const double err = r.has_truth ? r.estimate - r.truth : NAN;
    const double ratio = std::isfinite(err) && r.sigma > 0 ? std::fabs(err) / r.sigma : NAN;
    h << "<tr" << (std::isfinite(ratio) && ratio > 3 ? " class='bad'" : "") << "><td>" << r.name << "</td><td>"
      << html_escape(r.unit) << "</td><td>" << (r.has_truth ? fmt(r.truth) : "-") << "</td><td>" << fmt(r.estimate)
      << "</td><td>" << fmt(r.sigma) << "</td><td>" << fmt(err) << "</td><td>" << fmt(ratio) << "</td></tr>\n";
  }
  h << "</table>\n";
  if (!images.empty()) {
    h << "<h2>Convergence (like the paper's Figures 7-10)</h2>\n<p>Estimate (line), estimate &plusmn; 3&sigma; "
         "(band) and truth (dashed) against time.</p>\n";
    for (const auto& im : images)
      h << "<h3>" << im.first.title << "</h3>\n<img src='" << fs::relative(im.second, out_html.parent_path()).string()
        << "' alt='" << im.first.title << "'>\n";
  } else if (!have_conv) {
    h << "<p>No convergence.csv in the directory: no plots.</p>\n";
  }
  h << "</body></html>\n";
  sum.html_path = out_html.string();
  return sum;
}

}  // namespace rins::host
