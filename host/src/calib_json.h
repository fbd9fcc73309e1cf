// JSON forms of what the board reports: calibration results in the calibration.json schema of
// docs/interfaces.md section 4 ("rins-calibration/1"), and parameter-store files
// ("rins-params/1": {"parameters": {"NAME": {"value": V, "unit": U}}}). Input errors throw InputError
// with the file, field and what is wrong.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "link/messages.h"

namespace rins::host {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The board's results carry kNominalStartWarning: its filter began from nominal parameters and was
// not relinearised (the results JSON's warnings, the stderr line of `rins results`).
inline bool nominal_start_untrusted(const link::Results& r) {
  return r.have_filter && !r.calibrated_start && r.relinearised_at_path_s < 0.0;
}
nlohmann::ordered_json results_to_json(const link::Results& r);
nlohmann::ordered_json params_to_json(const link::ParamValues& p);
// Reads a params file (or a calibration.json: its "parameters" values are taken). Names must be
// known, units must match the table; returns (index, value in reporting unit) pairs.
std::vector<std::pair<int, double>> params_from_file(const std::string& path);
nlohmann::json read_json_file(const std::string& path);

}  // namespace rins::host
