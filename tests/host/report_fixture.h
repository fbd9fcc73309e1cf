// A synthetic calibration directory for the report tests: the convergence of every parameter is a
// known analytic process, a random constant observed with white noise, whose Kalman sigma is
// s(t) = s0 / sqrt(1 + t s0^2 / q) (t = path time), over `passes` passes of 301 s each laid out as
// rins-emu writes them (pass, t_path_s, lever sums). The estimate sits at a chosen multiple of
// sigma from the truth: 5 sigma for gyro.scale.y and accel.misalign.zy, 0.5 sigma otherwise.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "common/imu_params.h"

namespace rins::host::testing {

inline double fixture_truth(int i) { return 0.1 * (i + 1); }
inline double fixture_k(int i) { return (i == 4 || i == 20) ? 5.0 : 0.5; }
inline double fixture_sigma(double t_path_s, int i) {
  const double s0 = 10.0, q = 50.0;
  return s0 / std::sqrt(1.0 + t_path_s * s0 * s0 / q) * (1 + i % 3);
}
// Lever sums: truth = outer + inner truth, estimate 0.5 sigma off, sigma a tenth of the split's.
inline double fixture_sum_sigma(double t_path_s, int axis) { return 0.1 * fixture_sigma(t_path_s, 27 + axis); }

// with_passes: the pass, t_path_s and lever.total columns (false: the layout of a single boot's file).
inline std::filesystem::path make_report_dir(bool truth, const std::string& tag, int passes = 2,
                                             bool with_passes = true) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("rins_report_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  nlohmann::json cal, tr;
  cal["schema"] = "rins-calibration/1";
  tr["schema"] = "rins-truth/1";
  cal["model"] = "paper";
  cal["duration_s"] = 600.0;
  cal["filter"] = {{"passes", passes}, {"start", "nominal"}, {"start_set", "nominal"}, {"gated", 7},
                   {"scalar_updates", 993}, {"epochs", 331}, {"seed", 5}, {"scenario", "synthetic.toml"},
                   {"coarse_alignment_s", 120.0}, {"fine_alignment_s", 180.0}, {"path_s", 301.0}};
  cal["alignment"]["heading_deg"] = {{"value", 359.999}, {"sigma", 0.01}, {"unit", "deg"}};
  tr["alignment"]["heading_deg"] = {{"value", 0.002}, {"unit", "deg"}};
  std::ofstream csv(d / "convergence.csv");
  csv.precision(12);
  csv << "t_s";
  for (int i = 0; i < kNumImuParams; ++i) csv << ',' << imu_param_info(i).name << ',' << imu_param_info(i).name << ".sigma";
  if (with_passes) csv << ",lever.total.x,lever.total.x.sigma,lever.total.y,lever.total.y.sigma,lever.total.z,"
                          "lever.total.z.sigma,pass,t_path_s";
  csv << '\n';
  for (int p = 1; p <= passes; ++p)
    for (int t = 300; t <= 600; ++t) {
      const double tp = t - 300;
      csv << t;
      for (int i = 0; i < kNumImuParams; ++i) {
        const double sig = fixture_sigma(tp, i);
        csv << ',' << fixture_truth(i) + fixture_k(i) * sig << ',' << sig;
        if (t == 600 && p == passes) {
          cal["parameters"][imu_param_info(i).name] = {
              {"value", fixture_truth(i) + fixture_k(i) * sig}, {"sigma", sig}, {"unit", imu_param_info(i).unit}};
          tr["parameters"][imu_param_info(i).name] = {{"value", fixture_truth(i)}, {"unit", imu_param_info(i).unit}};
        }
      }
      for (int a = 0; a < 3 && with_passes; ++a) {
        const double sig = fixture_sum_sigma(tp, a), truth_v = fixture_truth(27 + a) + fixture_truth(30 + a);
        csv << ',' << truth_v + 0.5 * sig << ',' << sig;
        if (t == 600 && p == passes)
          cal["derived"][std::string("lever.total.") + "xyz"[a]] = {
              {"value", truth_v + 0.5 * sig}, {"sigma", sig}, {"unit", "mm"}};
      }
      if (with_passes) csv << ',' << p << ',' << tp;
      csv << '\n';
    }
  std::ofstream(d / "calibration.json") << cal.dump(1);
  if (truth) std::ofstream(d / "truth.json") << tr.dump(1);
  return d;
}

}  // namespace rins::host::testing
