#include "emu/results.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "app/link_service.h"
#include "common/units.h"
#include "emu/path_check.h"
#include "nav/attitude.h"

namespace rins::emu {

RunResult selfcal_result(const app::SelfCalibration& sc, const app::CycleProcessor& proc) {
  RunResult r;
  const auto& f = sc.filter();  // the firmware's filter, read after the path
  r.model = f.config().model == calib::CalibModel::kTraditional ? "traditional"
            : f.config().model == calib::CalibModel::kPaperSize  ? "paper-size"
                                                                 : "paper";
  r.estimate = f.estimate_total();
  r.size_m = f.size_estimate_total();
  for (int k = 0; k < calib::kNumSizeParams; ++k) r.size_sigma_m[k] = f.size_sigma(k);
  for (int i = 0; i < kNumImuParams; ++i) r.sigma_si[i] = f.param_sigma(i);
  sc.lever_sum(&r.lever_sum_m, &r.lever_sum_sigma_m);
  r.poorly_observable = poorly_observable_names(observability_entries(f));
  r.alignment = app::attitude_sigma(proc.aligned_attitude(), proc.fine_alignment().attitude_covariance());
  r.duration_s = sc.last_time_s();
  r.path_s = sc.last_time_s() - sc.start_time_s();
  r.diag = f.diagnostics();
  r.residual = sc.residual_check();
  r.invalid_cycles = proc.counters().invalid_cycles;
  r.priming_cycles = proc.counters().priming_cycles;
  r.nav_rejected = proc.counters().nav_rejected;
  r.encoder_fallbacks = sc.gimbal().fallbacks();
  r.calibrated_start = sc.calibrated_start();
  r.reference_attitude = sc.reference_attitude();
  r.relinearised_at_path_s = sc.relinearised_at_path_s();
  r.relinearisation_skipped = sc.relinearisation_skipped();
  return r;
}

void fill_truth(const Scenario& s, const TruthModel& truth, double t_align, const Vec3& flicker_g_mean_radps,
                const Vec3& flicker_a_mean_mps2, RunResult* r) {
  r->has_truth = true;
  r->truth_nominal = s.truth;
  r->truth = s.truth;
  r->imu_layout = s.imu;
  r->bias_instability_gyro_radps = flicker_g_mean_radps;
  r->bias_instability_accel_mps2 = flicker_a_mean_mps2;
  r->truth.b_g_radps += flicker_g_mean_radps;
  r->truth.b_a_mps2 += flicker_a_mean_mps2;
  r->alignment_truth = app::attitude_sigma(Quat(truth.C_b_n(t_align)), Mat3::Zero());
}

namespace {

nlohmann::json attitude_json(const AttitudeResult& a, bool with_sigma) {
  auto one = [&](double v, double s) {
    nlohmann::json j;
    j["value"] = v / units::kDeg_rad;
    if (with_sigma) j["sigma"] = s / units::kDeg_rad;
    j["unit"] = "deg";
    return j;
  };
  nlohmann::json j;
  j["roll_deg"] = one(a.roll_rad, a.roll_sigma_rad);
  j["pitch_deg"] = one(a.pitch_rad, a.pitch_sigma_rad);
  j["heading_deg"] = one(a.heading_rad, a.heading_sigma_rad);
  return j;
}

nlohmann::json params_json(const RunResult& r, bool truth) {
  nlohmann::json p = nlohmann::json::object();
  const ImuParams& src = truth ? r.truth : r.estimate;
  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    nlohmann::json e;
    e["value"] = imu_param_si(src, i) / info.si_per_unit;
    if (!truth) e["sigma"] = r.sigma_si[i] / info.si_per_unit;
    if (truth) e["value_nominal"] = imu_param_si(r.truth_nominal, i) / info.si_per_unit;
    e["unit"] = info.unit;
    p[info.name] = e;
  }
  return p;
}

nlohmann::json noise_json(const NoiseLevel& n, const char* unit, const char* q_unit) {
  nlohmann::json j = {{"source", n.source}, {"value", n.value}, {"unit", unit}};
  if (n.source == "data") {
    j["axes"] = {n.axes[0], n.axes[1], n.axes[2]};
    j["quantisation"] = {n.quantisation[0], n.quantisation[1], n.quantisation[2]};
    j["quantisation_unit"] = q_unit;
    j["floor"] = n.floor;
    j["tau_min_s"] = n.tau_min_s;
    j["tau_max_s"] = n.tau_max_s;
    j["static_s"] = n.static_s;
  }
  return j;
}

const char* kAxisEnu[3] = {"E", "N", "U"};
const char* kRowNames[6] = {"v_E", "v_N", "v_U", "p_N", "p_E", "p_U"};

}  // namespace

std::string residual_warning(const calib::ResidualSummary& s) {
  char b[320];
  if (s.verdict == calib::ResidualVerdict::kBaseMotion) {
    const int k = s.dominant_axis;
    std::snprintf(b, sizeof b,
                  "residual check rejects the stationary base: at rest the gyros measure base rotation "
                  "(RMS %.3g deg/s about %s, bound %.2g), period ~%.1f s; max mean NIS %.3g (bound %.3g): "
                  "the calibration is not valid on this base",
                  s.rate_rms_radps[k] / units::kDeg_rad, kAxisEnu[k], s.rate_bound_radps / units::kDeg_rad,
                  s.rate_period_s[k], s.nis_max, s.nis_max_bound);
    return b;
  }
  if (s.verdict == calib::ResidualVerdict::kInnovations) {
    std::snprintf(b, sizeof b,
                  "residual check rejects the filter's model or noise assumption: max mean NIS %.3g "
                  "(bound %.3g, %s) with no base rotation at rest: the sigmas are not trustworthy",
                  s.nis_max, s.nis_max_bound, kRowNames[s.nis_max_row]);
    return b;
  }
  return "";
}

nlohmann::json residual_check_json(const calib::ResidualSummary& s) {
  nlohmann::json rows = nlohmann::json::object();
  for (int i = 0; i < 6; ++i)
    if (s.nis_n[i] > 0u)
      rows[kRowNames[i]] = {{"epochs", s.nis_n[i]},
                             {"nis_mean", s.nis_mean[i]},
                             {"lag1_autocorrelation", s.lag1_corr[i]},
                             {"effective_dof", s.nis_dof[i]},
                             {"nis_bound", s.nis_bound_row[i]}};
  nlohmann::json rate = {{"available", s.rate_available},
                         {"windows", s.rate_windows},
                         {"window_s", calib::ResidualCheck::kRateWindow_s},
                         {"unit", "deg/s"},
                         {"bound", s.rate_bound_radps / units::kDeg_rad},
                         {"rejected", s.rate_rejected}};
  for (int k = 0; k < 3; ++k) {
    rate["rms"][kAxisEnu[k]] = s.rate_rms_radps[k] / units::kDeg_rad;
    rate["period_s"][kAxisEnu[k]] = s.rate_period_s[k];
  }
  const char* assumption = s.verdict == calib::ResidualVerdict::kBaseMotion    ? "stationary base"
                           : s.verdict == calib::ResidualVerdict::kInnovations ? "measurement and noise model"
                                                                                : "";
  return {{"rejected", s.rejected},
          {"assumption", assumption},
          {"message", residual_warning(s)},
          {"innovations", {{"rows", rows}, {"nis_max", s.nis_max}, {"nis_max_row", kRowNames[s.nis_max_row]}, {"nis_max_bound", s.nis_max_bound}, {"rejected", s.nis_rejected}}},
          {"base_rate_at_rest", rate}};
}

nlohmann::json calibration_json(const RunResult& r) {
  nlohmann::json j;
  j["schema"] = "rins-calibration/1";
  j["model"] = r.model;
  j["duration_s"] = r.duration_s;
  j["parameters"] = params_json(r, false);
  j["alignment"] = attitude_json(r.alignment, true);
  nlohmann::json ls;
  const char* ax[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i)
    ls[std::string("lever.total.") + ax[i]] = {{"value", r.lever_sum_m[i] / units::kMm_m},
                                               {"sigma", r.lever_sum_sigma_m[i] / units::kMm_m},
                                               {"unit", "mm"}};
  if (r.model == "paper-size")
    for (int k = 0; k < calib::kNumSizeParams; ++k)
      ls[std::string("size.") + kSizeParamNames[k]] = {{"value", r.size_m[k] / units::kMm_m},
                                                       {"sigma", r.size_sigma_m[k] / units::kMm_m},
                                                       {"unit", "mm"}};
  j["derived"] = ls;
  j["warnings"] = nlohmann::json::array();
  if (nominal_start_untrusted(r)) j["warnings"].push_back(kNominalStartWarning);
  if (!r.poorly_observable.empty()) j["warnings"].push_back(poorly_observable_warning(r.poorly_observable));
  if (r.residual.rejected) j["warnings"].push_back(residual_warning(r.residual));
  j["poorly_observable"] = r.poorly_observable;
  j["residual_check"] = residual_check_json(r.residual);
  const FilterOptions& o = r.filter;
  j["filter"] = {{"epochs", r.diag.epochs},
                 {"scalar_updates", r.diag.updates},
                 {"gated", r.diag.gated},
                 {"recoveries", r.diag.recoveries},
                 {"covariance_resets", r.diag.covariance_resets},
                 {"late_slices", r.diag.late_slices},
                 {"bad_inputs", r.diag.bad_inputs},
                 {"divergence_inflations", r.diag.divergence_inflations},
                 {"invalid_cycles", r.invalid_cycles},
                 {"nav_rejected_cycles", r.nav_rejected},
                 {"encoder_fallbacks", r.encoder_fallbacks},
                 {"path_s", r.path_s},
                 {"passes", r.passes},
                 {"passes_requested", r.passes_requested > 0 ? nlohmann::json(r.passes_requested) : nlohmann::json("auto")},
                 {"start", r.calibrated_start ? "calibrated" : "nominal"},
                 {"start_set", r.start_set},
                 {"reference_attitude_from_pass", r.reference_attitude_from_pass},
                 {"relinearised_at_path_s",
                  r.relinearised_at_path_s >= 0.0 ? nlohmann::json(r.relinearised_at_path_s) : nlohmann::json()},
                 {"relinearisation_skipped", r.relinearisation_skipped},
                 {"input", r.input},
                 {"seed", r.seed},
                 {"scenario", r.scenario},
                 {"coarse_alignment_s", r.coarse_alignment_s},
                 {"fine_alignment_s", r.fine_alignment_s},
                 {"noise",
                  {{"gyro_arw", noise_json(r.gyro_noise, "deg/sqrt(h)", "arcsec")},
                   {"accel_vrw", noise_json(r.accel_noise, "ug/sqrt(Hz)", "m/s")}}},
                 {"options",
                  {{"model", o.model},
                   {"gyro_arw_dpsh", o.gyro_arw_dpsh},
                   {"accel_vrw_ugpsHz", o.accel_vrw_ugpsHz},
                   {"reference_attitude", o.reference_attitude},
                   {"reference_attitude_tau_s", o.reference_attitude_tau_s},
                   {"feedback_sigma_ratio", o.feedback_sigma_ratio},
                   {"velocity_rows", o.velocity_rows},
                   {"lever_split_unobservable", o.lever_split_unobservable},
                   {"midpoint_linearisation", o.midpoint_linearisation},
                   {"cycles_per_step", o.cycles_per_step},
                   {"size_prior_sigma_mm", o.size_prior_sigma_mm},
                   {"relinearise_fraction", o.relinearise_fraction}}}};
  return j;
}

nlohmann::json truth_json(const RunResult& r) {
  nlohmann::json j;
  j["schema"] = "rins-truth/1";
  j["model"] = r.model;
  j["duration_s"] = r.duration_s;
  j["parameters"] = params_json(r, true);
  j["alignment"] = attitude_json(r.alignment_truth, false);
  if (r.imu_layout.any()) {
    nlohmann::json off = nlohmann::json::array();
    for (const Vec3& d : r.imu_layout.accel_offset_m) off.push_back({d.x(), d.y(), d.z()});
    j["accel_offsets_m"] = off;
  }
  j["bias_truth"] = "value = value_nominal (scenario constant) + mean of the emulated bias instability over the last " +
                    std::to_string(static_cast<int>(kBiasTruthWindow_s)) +
                    " s of the run: the bias the sensor had when the calibration ended";
  return j;
}

std::string convergence_csv(const RunResult& r) {
  std::string s = "t_s";
  for (int i = 0; i < kNumImuParams; ++i) {
    s += ",";
    s += imu_param_info(i).name;
    s += ",";
    s += imu_param_info(i).name;
    s += ".sigma";
  }
  for (const char* ax : {"x", "y", "z"}) {
    s += std::string(",lever.total.") + ax + ",lever.total." + ax + ".sigma";
  }
  s += ",pass,t_path_s\n";
  char b[40];
  for (const auto& row : r.convergence) {
    const std::size_t n = row.size();
    for (std::size_t k = 0; k < n; ++k) {
      const char* f = k == 0 ? "%.1f" : (k + 2 == n ? ",%.0f" : (k + 1 == n ? ",%.3f" : ",%.9g"));
      std::snprintf(b, sizeof b, f, row[k]);
      s += b;
    }
    s += "\n";
  }
  return s;
}

void write_text(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot write");
    f << text;
    f.flush();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write (" + ec.message() + ")");
  }
}

}  // namespace rins::emu
