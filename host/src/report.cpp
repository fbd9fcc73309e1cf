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

PassAxis pass_axis(const ConvergenceData& d, const std::string& path) {
  PassAxis a;
  const int cp = d.column("pass"), ct = d.column("t_path_s");
  a.from_columns = cp >= 0 && ct >= 0;
  int pass = 0;
  double t0 = 0.0, prev_t = -INFINITY;
  for (std::size_t i = 0; i < d.rows.size(); ++i) {
    const std::vector<double>& r = d.rows[i];
    const std::string where = path + ": data row " + std::to_string(i + 1);
    int p;
    double tp;
    if (a.from_columns) {
      const double pv = r[static_cast<std::size_t>(cp)];
      if (!(pv >= 1.0) || pv != std::floor(pv) || pv > 1000.0) throw InputError(where + ": pass is not 1, 2, ...");
      p = static_cast<int>(pv);
      if (p < pass) throw InputError(where + ": pass " + std::to_string(p) + " after pass " + std::to_string(pass));
      tp = r[static_cast<std::size_t>(ct)];
      if (!std::isfinite(tp)) throw InputError(where + ": t_path_s is not finite");
    } else {
      const double t = r[0];
      if (!std::isfinite(t)) throw InputError(where + ": t_s is not finite");
      if (pass == 0 || t < prev_t) {
        p = pass + 1;
        t0 = t;
      } else {
        p = pass;
      }
      prev_t = t;
      tp = t - t0;
    }
    while (pass < p) {  // a new pass starts where the previous one ended (passes without rows: length 0)
      const double start = a.start_x_s.empty() ? 0.0 : a.start_x_s.back() + a.length_s.back();
      a.start_x_s.push_back(start);
      a.length_s.push_back(0.0);
      ++pass;
    }
    a.length_s.back() = std::max(a.length_s.back(), tp);
    a.pass.push_back(p);
    a.x_s.push_back(a.start_x_s.back() + tp);
  }
  return a;
}

const std::vector<ReportGroup>& report_groups() {
  static const std::vector<ReportGroup> g = {
      {"gyro_bias", "Gyro bias", {"gyro.bias.x", "gyro.bias.y", "gyro.bias.z"}},
      {"gyro_scale", "Gyro scale factor", {"gyro.scale.x", "gyro.scale.y", "gyro.scale.z"}},
      {"gyro_misalign", "Gyro misalignment", {"gyro.misalign.yx", "gyro.misalign.zx", "gyro.misalign.zy"}},
      {"accel_bias", "Accelerometer bias", {"accel.bias.x", "accel.bias.y", "accel.bias.z"}},
      {"accel_scale", "Accelerometer scale factor", {"accel.scale.x", "accel.scale.y", "accel.scale.z"}},
      {"accel_misalign",
       "Accelerometer misalignment",
       {"accel.misalign.xy", "accel.misalign.xz", "accel.misalign.yx", "accel.misalign.yz", "accel.misalign.zx",
        "accel.misalign.zy"}},
      {"accel_quad", "Accelerometer quadratic coefficient", {"accel.quad.x", "accel.quad.y", "accel.quad.z"}},
      {"accel_kw", "Accelerometer angular-rate coupling", {"accel.kw.x", "accel.kw.y", "accel.kw.z"}},
      {"lever_total", "Lever-arm sum (outer + inner)", {"lever.total.x", "lever.total.y", "lever.total.z"}},
      {"timing", "Accelerometer time lag", {"timing.accel_lag"}},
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

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char b[40];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  const std::string s = b;  // no "-0.000": a value that rounds to zero prints without a sign
  return s.find_first_not_of("-0.") == std::string::npos && s[0] == '-' ? s.substr(1) : s;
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

// A gnuplot single-quoted string (a quote is doubled).
std::string gq(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("''") : std::string(1, c);
  return o + "'";
}

// A POSIX shell single-quoted word.
std::string shq(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

const char* kLeverAxes[3] = {"x", "y", "z"};

bool number_at(const nlohmann::json& j, const char* key, double* v) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return false;
  *v = j[key].get<double>();
  return true;
}

// Truth of a parameter from truth.json: {"value": V} or a bare number.
bool truth_value(const nlohmann::json& truth, const std::string& name, double* v) {
  if (!truth.is_object() || !truth.contains("parameters") || !truth["parameters"].contains(name)) return false;
  const auto& t = truth["parameters"][name];
  if (t.is_number()) {
    *v = t.get<double>();
    return true;
  }
  return number_at(t, "value", v);
}

double ratio_of(const ReportRow& r) {
  return r.has_truth && r.sigma > 0 ? (r.estimate - r.truth) / r.sigma : NAN;
}

// The plotted quantity of one panel: its columns in convergence.csv and its final row.
struct Quantity {
  std::string name;
  int col_value = -1, col_sigma = -1;
  const ReportRow* row = nullptr;
};

// y range of an error/estimate panel: the +-3 sigma band and the curve over the last 40 % of every
// pass (the first part, with the prior's large sigma, may leave the panel).
void y_range(const ConvergenceData& d, const PassAxis& ax, const Quantity& q, double* lo, double* hi) {
  const bool err = q.row->has_truth;
  double mn = INFINITY, mx = -INFINITY;
  for (std::size_t i = 0; i < d.rows.size(); ++i) {
    const std::size_t p = static_cast<std::size_t>(ax.pass[i] - 1);
    if (ax.x_s[i] - ax.start_x_s[p] < 0.6 * ax.length_s[p]) continue;
    const double y = d.rows[i][static_cast<std::size_t>(q.col_value)] - (err ? q.row->truth : 0.0);
    const double s = q.col_sigma >= 0 ? d.rows[i][static_cast<std::size_t>(q.col_sigma)] : NAN;
    if (!std::isfinite(y)) continue;
    const double b = std::isfinite(s) ? 3.0 * s : 0.0;
    mn = std::min({mn, y, err ? -b : y - b});
    mx = std::max({mx, y, err ? b : y + b});
  }
  if (!std::isfinite(mn) || !std::isfinite(mx)) {
    mn = -1;
    mx = 1;
  }
  if (err) {  // symmetric about zero: the band is centred on the panel
    mx = std::max(std::fabs(mn), std::fabs(mx));
    mn = -mx;
  }
  double span = mx - mn;
  if (span <= 0) span = std::max(std::fabs(mx), 1e-9);
  *lo = mn - 0.12 * span;
  *hi = mx + 0.12 * span;
}

// Writes the plot data (x, pass, then y and sigma per quantity; a blank line between passes, so no
// line joins two passes), the gnuplot script, and runs gnuplot. Returns the PNG paths.
std::vector<std::string> write_plots(const ReportOptions& opt, const ConvergenceData& d, const PassAxis& ax,
                                     const std::vector<ReportRow>& rows, const fs::path& img_dir) {
  std::vector<Quantity> qs;
  for (const ReportGroup& g : report_groups())
    for (const std::string& n : g.names) {
      Quantity q;
      q.name = n;
      q.col_value = d.column(n);
      q.col_sigma = d.column(n + ".sigma");
      for (const ReportRow& r : rows)
        if (r.name == n) q.row = &r;
      qs.push_back(q);
    }
  fs::create_directories(img_dir);
  const fs::path dat = img_dir / "series.dat";
  {
    std::ofstream f(dat);
    if (!f) throw std::runtime_error(dat.string() + ": cannot write");
    f << "# x_s pass, then per quantity: y (error, or estimate without truth) sigma\n";
    char b[40];
    for (std::size_t i = 0; i < d.rows.size(); ++i) {
      if (i > 0 && ax.pass[i] != ax.pass[i - 1]) f << "\n";
      std::snprintf(b, sizeof b, "%.3f %d", ax.x_s[i], ax.pass[i]);
      f << b;
      for (const Quantity& q : qs) {
        const double v = q.col_value >= 0 ? d.rows[i][static_cast<std::size_t>(q.col_value)] : NAN;
        const double y = q.row->has_truth ? v - q.row->truth : v;
        const double s = q.col_sigma >= 0 ? d.rows[i][static_cast<std::size_t>(q.col_sigma)] : NAN;
        for (double x : {y, s}) {
          if (std::isfinite(x)) std::snprintf(b, sizeof b, " %.9g", x);
          else std::snprintf(b, sizeof b, " NaN");
          f << b;
        }
      }
      f << "\n";
    }
  }
  const double x_end = ax.start_x_s.empty() ? 1.0 : std::max(ax.start_x_s.back() + ax.length_s.back(), 1.0);
  const fs::path script = img_dir / "plots.gp";
  std::ofstream gp(script);
  gp << "# generated by rins report\nset encoding utf8\nset grid lc rgb '#dddddd'\n"
        "set style fill transparent solid 0.25 noborder\nset lmargin 12\nset rmargin 3\nset tmargin 1.6\n"
        "set bmargin 2.4\n";
  gp << "set xrange [0:" << x_end << "]\n";
  // pass boundaries (dashed), on every panel
  for (std::size_t p = 1; p < ax.start_x_s.size(); ++p)
    gp << "set arrow " << p << " from " << ax.start_x_s[p] << ", graph 0 to " << ax.start_x_s[p]
       << ", graph 1 nohead dt 2 lw 1.5 lc rgb '#555555' front\n";
  // pass labels at a height in graph units (boxed, so curves do not hide them)
  gp << "set style textbox opaque noborder\n";
  auto pass_labels = [&](double y_graph) {
    for (std::size_t p = 0; p < ax.start_x_s.size(); ++p)
      gp << "set label " << p + 1 << " 'pass " << p + 1 << "' at " << ax.start_x_s[p] + 0.01 * x_end << ", graph "
         << y_graph << " left front boxed tc rgb '#333333' font 'Sans,9'\n";
  };
  std::vector<std::string> pngs;
  std::size_t qi = 0;
  const double left_w = 0.64;
  for (const ReportGroup& g : report_groups()) {
    const int n = static_cast<int>(g.names.size());
    const int width = 1300, row_h = 200, title_h = 36, xlabel_h = 18, height = title_h + row_h * n + xlabel_h;
    const std::string png = (img_dir / (g.id + ".png")).string();
    bool any_truth = false;
    for (int k = 0; k < n; ++k) any_truth = any_truth || qs[qi + static_cast<std::size_t>(k)].row->has_truth;
    gp << "set terminal pngcairo size " << width << "," << height << " font 'Sans,9'\n";
    gp << "set output " << gq(png) << "\n";
    gp << "set multiplot title " << gq(g.title + (any_truth ? ": error = estimate − truth with the ±3σ band"
                                                           : ": estimate with its ±3σ band") +
                                        "  |  σ, log axis")
       << " font 'Sans,12'\n";
    const double top = 1.0 - static_cast<double>(title_h) / height, h = static_cast<double>(row_h) / height;
    for (int k = 0; k < n; ++k, ++qi) {
      const Quantity& q = qs[qi];
      const ReportRow& r = *q.row;
      const bool last_row = k == n - 1;
      // the last row is taller by the x label
      const double y0 = top - (k + 1) * h - (last_row ? static_cast<double>(xlabel_h) / height : 0.0);
      const double hk = h + (last_row ? static_cast<double>(xlabel_h) / height : 0.0);
      gp << "set xlabel " << gq(last_row ? "path time (s) since the start of the path, passes end to end" : "")
         << "\nset bmargin " << (last_row ? 3.6 : 2.4) << "\n";
      // left: error (or estimate) with the band
      gp << "set origin 0," << y0 << "\nset size " << left_w << "," << hk << "\n";
      pass_labels(0.88);
      gp << "unset logscale y\nset format y '%g'\n";
      gp << "set title " << gq(q.name + (r.unobservable ? " (split unobservable)" : "")) << " noenhanced\n";
      gp << "set ylabel " << gq((r.has_truth ? "error (" : "estimate (") + r.unit + ")") << " noenhanced\n";
      if (k == 0) gp << "set key top right opaque font 'Sans,8' samplen 2\n";
      else gp << "unset key\n";
      if (q.col_value < 0) {
        gp << "set yrange [-1:1]\nset label 99 " << gq("no column " + q.name + " in convergence.csv")
           << " at graph 0.3,0.5 noenhanced\nplot NaN notitle\nunset label 99\n";
      } else {
        double lo, hi;
        y_range(d, ax, q, &lo, &hi);
        gp << "set yrange [" << lo << ":" << hi << "]\nplot ";
        const int cy = 3 + 2 * static_cast<int>(qi), cs = cy + 1;
        const std::string ds = gq(dat.string());
        if (q.col_sigma >= 0) {
          if (r.has_truth)
            gp << ds << " using 1:(-3*$" << cs << "):(3*$" << cs << ") with filledcurves lc rgb '#4a90d9' title '±3σ', ";
          else
            gp << ds << " using 1:($" << cy << "-3*$" << cs << "):($" << cy << "+3*$" << cs
               << ") with filledcurves lc rgb '#4a90d9' title '±3σ', ";
        }
        if (r.has_truth) gp << "0 with lines lc rgb '#000000' lw 0.8 notitle, ";
        gp << ds << " using 1:" << cy << " with lines lw 1.5 lc rgb '#1f3b73' title "
           << (r.has_truth ? "'error'" : "'estimate'") << "\n";
      }
      // right: sigma on a log axis (with |error| when truth is known)
      gp << "set origin " << left_w << "," << y0 << "\nset size " << 1.0 - left_w << "," << hk << "\n";
      pass_labels(0.1);
      gp << "set title " << gq(q.name + ": σ") << " noenhanced\nset ylabel " << gq("σ (" + r.unit + ")")
         << " noenhanced\nset logscale y\nset format y '%.0e'\n";
      if (q.col_sigma < 0) {
        gp << "unset logscale y\nset label 99 " << gq("no column " + q.name + ".sigma") << " at graph 0.2,0.5 noenhanced\n"
           << "plot NaN notitle\nunset label 99\n";
      } else {
        const int cy = 3 + 2 * static_cast<int>(qi), cs = cy + 1;
        const std::string ds = gq(dat.string());
        // from 1/30 of the smallest sigma (|error| dips below it stay in view) to twice the largest 3 sigma
        double smin = INFINITY, smax = 0.0;
        for (const auto& row : d.rows) {
          const double sg = row[static_cast<std::size_t>(q.col_sigma)];
          if (std::isfinite(sg) && sg > 0) {
            smin = std::min(smin, sg);
            smax = std::max(smax, sg);
          }
        }
        if (smax > 0) gp << "set yrange [" << smin / 30.0 << ":" << 6.0 * smax << "]\n";
        else gp << "set yrange [*:*]\n";
        gp << "plot ";
        if (r.has_truth)
          gp << ds << " using 1:(abs($" << cy << ") > 0 ? abs($" << cy
             << ") : NaN) with lines lw 0.8 lc rgb '#aaaaaa' title '|error|', ";
        gp << ds << " using 1:(3*$" << cs << ") with lines dt 2 lw 1.2 lc rgb '#4a90d9' title '3σ', ";
        gp << ds << " using 1:" << cs << " with lines lw 1.5 lc rgb '#1f3b73' title 'σ'\n";
      }
    }
    gp << "unset multiplot\n";
    pngs.push_back(png);
  }
  gp.close();
  const std::string log = (img_dir / "gnuplot.log").string();
  const std::string cmd = opt.gnuplot + " " + shq(script.string()) + " 2>" + shq(log);
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("gnuplot failed, see " + log);
  return pngs;
}

// Heading difference in (-180, 180] deg.
double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

void write_header(std::ostream& h, const fs::path& dir, const nlohmann::json& cal, const nlohmann::json& truth,
                  const ReportSummary& sum, const PassAxis* ax) {
  const nlohmann::json fl = cal.contains("filter") && cal["filter"].is_object() ? cal["filter"] : nlohmann::json::object();
  auto str = [&](const nlohmann::json& j, const char* k) -> std::string {
    return j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : std::string();
  };
  auto num = [&](const nlohmann::json& j, const char* k) -> double {
    double v = NAN;
    number_at(j, k, &v);
    return v;
  };
  auto count = [&](const char* k) -> std::string {
    const double v = num(fl, k);
    return std::isfinite(v) ? std::to_string(static_cast<long long>(v)) : "-";
  };
  // calibration.json "warnings" (e.g. one pass from nominal parameters): above everything else.
  if (cal.contains("warnings") && cal["warnings"].is_array())
    for (const auto& w : cal["warnings"])
      if (w.is_string()) h << "<p class='warning'><b>Warning:</b> " << html_escape(w.get<std::string>()) << "</p>\n";
  h << "<table class='meta'>\n<tr><th>source</th><td><code>" << html_escape(fs::absolute(dir).string())
    << "</code></td></tr>\n";
  h << "<tr><th>model</th><td>" << html_escape(str(cal, "model").empty() ? "-" : str(cal, "model")) << "</td></tr>\n";
  const std::string scen = str(fl, "scenario");
  h << "<tr><th>scenario, seed, input</th><td>" << (scen.empty() ? "-" : "<code>" + html_escape(scen) + "</code>")
    << ", seed " << count("seed") << ", input " << html_escape(str(fl, "input").empty() ? "-" : str(fl, "input"))
    << "</td></tr>\n";
  const double passes = num(fl, "passes");
  h << "<tr><th>passes</th><td>" << (std::isfinite(passes) ? std::to_string(static_cast<int>(passes)) : "-")
    << " (boots of the board, flash kept: pass k+1 starts from the set pass k stored)";
  if (ax != nullptr && !ax->length_s.empty()) {
    h << "; path time per pass in convergence.csv:";
    for (std::size_t p = 0; p < ax->length_s.size(); ++p) h << (p ? ", " : " ") << fixed(ax->length_s[p], 0) << " s";
  }
  h << "</td></tr>\n";
  const std::string set = str(fl, "start_set"), start = str(fl, "start");
  std::string start_text = "-";
  if (set == "nominal" || (set.empty() && start == "nominal")) start_text = "nominal parameters (an uncalibrated board)";
  else if (set == "stored") start_text = "a stored parameter set (the board's parameter store, e.g. <code>--flash</code>)";
  else if (set == "prior") start_text = "the scenario's <code>[prior]</code>";
  else if (start == "calibrated") start_text = "a calibrated set (stored set or prior)";
  h << "<tr><th>start (pass 1)</th><td>" << start_text;
  const double ref = num(fl, "reference_attitude_from_pass");
  if (std::isfinite(ref))
    h << "; F/H at the reference attitude "
      << (ref > 0 ? "from pass " + std::to_string(static_cast<int>(ref)) : std::string("in no pass"));
  h << "</td></tr>\n";
  const double upd = num(fl, "scalar_updates"), gated = num(fl, "gated");
  h << "<tr><th>filter (last pass)</th><td>" << count("epochs") << " epochs, " << count("scalar_updates")
    << " scalar updates, <b>" << count("gated") << " gated</b>";
  if (std::isfinite(upd) && std::isfinite(gated) && upd + gated > 0)
    h << " (" << fixed(100.0 * gated / (upd + gated), 2) << " %)";
  h << ", " << count("recoveries") << " recoveries, " << count("covariance_resets") << " covariance resets, "
    << count("divergence_inflations") << " divergence inflations, path " << fmt(num(fl, "path_s")) << " s</td></tr>\n";
  const double coarse = num(fl, "coarse_alignment_s"), fine = num(fl, "fine_alignment_s");
  h << "<tr><th>alignment</th><td>coarse " << (std::isfinite(coarse) ? fmt(coarse) + " s" : "-") << ", fine "
    << (std::isfinite(fine) ? fmt(fine) + " s" : "-") << "; attitude at its end (last pass) below</td></tr>\n";
  h << "<tr><th>consistency</th><td>";
  if (sum.rows.front().has_truth)
    h << "<b>" << sum.outside_3sigma << " of " << kNumImuParams << " parameters have |error| &gt; 3&sigma;</b>; "
      << sum.derived_outside_3sigma << " of 3 lever sums (rows highlighted)";
  else
    h << "no truth.json: errors unknown";
  h << "</td></tr>\n</table>\n";

  // Alignment attitude with its truth (truth.json) where known; errors in arcsec.
  if (cal.contains("alignment") && cal["alignment"].is_object()) {
    const auto& a = cal["alignment"];
    const nlohmann::json ta = truth.is_object() && truth.contains("alignment") ? truth["alignment"] : nlohmann::json();
    h << "<h2>Attitude at the end of fine alignment</h2>\n<table><tr><th>angle</th><th>estimate (deg)</th>"
         "<th>1&sigma; (arcsec)</th><th>truth (deg)</th><th>error (arcsec)</th><th>error/&sigma;</th></tr>\n";
    for (const char* k : {"roll_deg", "pitch_deg", "heading_deg"}) {
      if (!a.contains(k)) continue;
      const double v = num(a[k], "value"), s = num(a[k], "sigma");
      const double t = ta.is_object() && ta.contains(k) ? num(ta[k], "value") : NAN;
      const double e = std::isfinite(t) ? angle_diff_deg(v, t) * 3600.0 : NAN;
      const double r = std::isfinite(e) && s > 0 ? e / (s * 3600.0) : NAN;
      h << "<tr" << (std::isfinite(r) && std::fabs(r) > 3 ? " class='bad'" : "") << "><td>" << k << "</td><td>"
        << fixed(v, 6) << "</td><td>" << fmt(s * 3600.0) << "</td><td>" << fixed(t, 6) << "</td><td>" << fmt(e)
        << "</td><td>" << fixed(r, 2) << "</td></tr>\n";
    }
    h << "</table>\n<p>&sigma; is the fine alignment's (sensor noise over the alignment time); the sensor errors "
         "not yet calibrated in that pass add to the error (a pass from nominal parameters: accelerometer bias "
         "and misalignment tilt the level, gyro bias turns the heading).</p>\n";
  }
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
  if (have_truth) {
    truth = read_json_file(truth_path.string());
    // rins-truth/1; files written before it carry the calibration schema id
    if (truth.contains("schema") && truth["schema"] != "rins-truth/1" && truth["schema"] != "rins-calibration/1")
      throw InputError(truth_path.string() + ": schema " + truth["schema"].dump() +
                       " is not rins-truth/1 (or rins-calibration/1)");
  }

  const auto& p = cal["parameters"];
  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    ReportRow r;
    r.name = info.name;
    r.unit = info.unit;
    if (!p.contains(info.name) || !number_at(p[info.name], "value", &r.estimate))
      throw InputError(cal_path + ": parameters." + info.name + ".value missing or not a number");
    if (!number_at(p[info.name], "sigma", &r.sigma)) r.sigma = NAN;
    r.has_truth = have_truth && truth_value(truth, info.name, &r.truth);
    r.unobservable = r.name.rfind("lever.", 0) == 0;
    const double k = ratio_of(r);
    if (std::isfinite(k) && std::fabs(k) > 3.0) ++sum.outside_3sigma;
    sum.rows.push_back(r);
  }
  // The lever sums: calibration.json "derived" (value and sigma); without it the sum of the split, no sigma.
  for (int a = 0; a < 3; ++a) {
    const std::string ax = kLeverAxes[a];
    ReportRow r;
    r.name = "lever.total." + ax;
    r.unit = "mm";
    r.derived = true;
    const double outer = p["lever.outer." + ax]["value"].get<double>(), inner = p["lever.inner." + ax]["value"].get<double>();
    r.estimate = outer + inner;
    r.sigma = NAN;
    if (cal.contains("derived") && cal["derived"].contains(r.name)) {
      const auto& dj = cal["derived"][r.name];
      if (!number_at(dj, "value", &r.estimate)) throw InputError(cal_path + ": derived." + r.name + ".value not a number");
      if (!number_at(dj, "sigma", &r.sigma)) r.sigma = NAN;
    }
    double to, ti;
    if (have_truth && truth_value(truth, "lever.outer." + ax, &to) && truth_value(truth, "lever.inner." + ax, &ti)) {
      r.has_truth = true;
      r.truth = to + ti;
    }
    const double k = ratio_of(r);
    if (std::isfinite(k) && std::fabs(k) > 3.0) ++sum.derived_outside_3sigma;
    sum.rows.push_back(r);
  }

  const fs::path out_html = opt.out_html.empty() ? dir / "report.html" : fs::path(opt.out_html);
  const fs::path img_dir = out_html.parent_path() / "report_png";
  const fs::path conv_path = dir / "convergence.csv";
  const bool have_conv = fs::exists(conv_path);
  ConvergenceData conv;
  PassAxis ax;
  if (have_conv) {
    conv = read_convergence_csv(conv_path.string());
    ax = pass_axis(conv, conv_path.string());
    sum.passes = static_cast<int>(ax.start_x_s.size());
  }
  if (opt.plots && have_conv && !conv.rows.empty()) sum.png_paths = write_plots(opt, conv, ax, sum.rows, img_dir);

  std::ofstream h(out_html);
  if (!h) throw std::runtime_error(out_html.string() + ": cannot write");
  h << "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>rins calibration report</title>\n<style>\n"
       "body{font-family:sans-serif;margin:2em;max-width:1320px}table{border-collapse:collapse;font-size:90%}"
       "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}td:first-child,th:first-child{text-align:left}"
       "table.meta td{text-align:left}tr.bad td{background:#fdd}tr.split td{color:#888}th{background:#eef}"
       "tr.sub th{background:#f6f6f6;text-align:left}p.warning{background:#fdd;border:1px solid #c00;padding:6px}img{max-width:100%;border:1px solid #ddd;margin:6px 0}"
       "</style></head><body>\n<h1>IMU self-calibration report</h1>\n";
  write_header(h, dir, cal, truth, sum, have_conv ? &ax : nullptr);
  h << "<h2>Estimated parameters (Table 2 style)</h2>\n";
  if (have_truth)
    h << "<p>" << sum.outside_3sigma << " of " << kNumImuParams
      << " parameters have |error| &gt; 3&sigma; (highlighted), " << sum.derived_outside_3sigma
      << " of 3 lever sums. Error = estimate &minus; truth; error/&sigma; is signed. The data determine the lever "
         "arms only as their sum: the split rows (grey) carry the prior's sigma, read the sums.</p>\n";
  h << "<table><tr><th>parameter</th><th>unit</th><th>truth</th><th>estimate</th><th>1&sigma;</th><th>error</th>"
       "<th>error/&sigma;</th></tr>\n";
  for (const ReportRow& r : sum.rows) {
    if (r.derived && &r == &sum.rows[kNumImuParams])
      h << "<tr class='sub'><th colspan='7'>lever-arm sums lever.outer + lever.inner (calibration.json "
           "<code>derived</code>)</th></tr>\n";
    const double err = r.has_truth ? r.estimate - r.truth : NAN;
    const double k = ratio_of(r);
    const char* cls = std::isfinite(k) && std::fabs(k) > 3 ? " class='bad'" : (r.unobservable ? " class='split'" : "");
    h << "<tr" << cls << "><td>" << r.name << "</td><td>" << html_escape(r.unit) << "</td><td>"
      << (r.has_truth ? fmt(r.truth) : "-") << "</td><td>" << fmt(r.estimate) << "</td><td>" << fmt(r.sigma)
      << "</td><td>" << fmt(err) << "</td><td>" << fixed(k, 2) << "</td></tr>\n";
  }
  h << "</table>\n";
  if (!sum.png_paths.empty()) {
    h << "<h2>Convergence</h2>\n<p>x: path time in s since the start of the rotation path, the passes laid end to "
         "end (dashed lines: pass boundaries). Left: "
      << (have_truth ? "the error (estimate &minus; truth, dark line) and the &plusmn;3&sigma; band around zero; "
                       "the filter is consistent where the line stays inside the band"
                     : "the estimate and its &plusmn;3&sigma; band (no truth.json)")
      << ". Right: &sigma; and 3&sigma; on a log axis"
      << (have_truth ? ", with |error| (grey): |error| mostly below 3&sigma; is consistent" : "")
      << ". The y range of the left panels covers the last 40 % of every pass; the prior's large band at the "
         "start of a pass leaves it.";
    if (!ax.from_columns)
      h << " convergence.csv has no <code>pass</code>/<code>t_path_s</code> columns: passes are inferred where "
           "t_s goes back, path time is counted from each pass's first row.";
    h << "</p>\n";
    const auto& groups = report_groups();
    for (std::size_t i = 0; i < groups.size(); ++i)
      h << "<h3>" << groups[i].title << "</h3>\n<img src='"
        << fs::relative(sum.png_paths[i], out_html.parent_path()).string() << "' alt='" << groups[i].title << "'>\n";
  } else if (!have_conv) {
    h << "<p>No convergence.csv in the directory: no plots.</p>\n";
  } else if (conv.rows.empty()) {
    h << "<p>convergence.csv has no data rows: no plots.</p>\n";
  }
  h << "</body></html>\n";
  sum.html_path = out_html.string();
  return sum;
}

}  // namespace rins::host
