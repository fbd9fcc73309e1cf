#include "calib_json.h"

#include <cmath>
#include <fstream>

#include "common/imu_params.h"

namespace rins::host {

using nlohmann::json;
using nlohmann::ordered_json;

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path + ": cannot open");
  try {
    return json::parse(f);
  } catch (const json::parse_error& e) {
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

ordered_json results_to_json(const link::Results& r) {
  ordered_json j;
  j["schema"] = "rins-calibration/1";
  j["model"] = r.model == 1 ? "traditional" : r.model == 2 ? "paper-size" : "paper";
  j["duration_s"] = r.duration_s;
  j["source"] = "board";
  j["cal_state"] = link::cal_state_name(r.cal_state);
  ordered_json p = ordered_json::object();
  for (int i = 0; i < link::kNumParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    p[info.name] = {{"value", r.params[i].value}, {"sigma", r.params[i].sigma}, {"unit", info.unit}};
  }
  j["parameters"] = p;
  j["alignment"] = {{"roll_deg", {{"value", r.roll_deg.value}, {"sigma", r.roll_deg.sigma}, {"unit", "deg"}}},
                    {"pitch_deg", {{"value", r.pitch_deg.value}, {"sigma", r.pitch_deg.sigma}, {"unit", "deg"}}},
                    {"heading_deg", {{"value", r.heading_deg.value}, {"sigma", r.heading_deg.sigma}, {"unit", "deg"}}}};
  if (r.have_filter) {  // a board that sends Results v2
    const char* ax[3] = {"x", "y", "z"};
    ordered_json d = ordered_json::object();
    for (int i = 0; i < 3; ++i)
      d[std::string("lever.total.") + ax[i]] = {
          {"value", r.lever_total_mm[i].value}, {"sigma", r.lever_total_mm[i].sigma}, {"unit", "mm"}};
    j["derived"] = d;
    j["filter"] = {{"epochs", r.epochs},
                   {"scalar_updates", r.scalar_updates},
                   {"gated", r.gated},
                   {"recoveries", r.recoveries},
                   {"covariance_resets", r.covariance_resets},
                   {"path_s", r.path_s},
                   {"start", r.calibrated_start ? "calibrated" : "nominal"},
                   {"reference_attitude", r.reference_attitude != 0},
                   {"relinearised_at_path_s", r.relinearised_at_path_s >= 0.0 ? ordered_json(r.relinearised_at_path_s)
                                                                             : ordered_json()}};
    j["warnings"] = ordered_json::array();
    if (nominal_start_untrusted(r)) j["warnings"].push_back(kNominalStartWarning);
  }
  return j;
}

ordered_json params_to_json(const link::ParamValues& pv) {
  ordered_json j;
  j["schema"] = "rins-params/1";
  ordered_json p = ordered_json::object();
  for (int i = 0; i < link::kNumParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    p[info.name] = {{"value", pv.value[i]}, {"unit", info.unit}};
  }
  j["parameters"] = p;
  return j;
}

std::vector<std::pair<int, double>> params_from_file(const std::string& path) {
  const json j = read_json_file(path);
  if (!j.is_object() || !j.contains("parameters") || !j["parameters"].is_object())
    throw InputError(path + ": field 'parameters' missing or not an object");
  std::vector<std::pair<int, double>> out;
  for (const auto& [name, v] : j["parameters"].items()) {
    const int idx = imu_param_index(name.c_str());
    const std::string field = path + ": parameters." + name;
    if (idx < 0) throw InputError(field + ": unknown parameter name");
    double value;
    if (v.is_number()) {
      value = v.get<double>();
    } else if (v.is_object() && v.contains("value") && v["value"].is_number()) {
      value = v["value"].get<double>();
      if (v.contains("unit")) {
        if (!v["unit"].is_string() || v["unit"].get<std::string>() != imu_param_info(idx).unit)
          throw InputError(field + ".unit: expected \"" + std::string(imu_param_info(idx).unit) + "\"");
      }
    } else {
      throw InputError(field + ": expected a number or {\"value\": number}");
    }
    if (!std::isfinite(value)) throw InputError(field + ": value is not finite");
    out.emplace_back(idx, value);
  }
  if (out.empty()) throw InputError(path + ": 'parameters' is empty");
  return out;
}

}  // namespace rins::host
