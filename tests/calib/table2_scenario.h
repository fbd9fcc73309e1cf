// The Table 2 scenario (scenarios/paper-table2.toml) for the calibration tests, found from this
// source file's path.
#pragma once

#include <string>

#include "emu/scenario.h"

namespace rins::emu::testing {

inline Scenario table2_scenario() {
  const std::string file = __FILE__;
  const std::string root = file.substr(0, file.rfind("/tests/calib/"));
  return load_scenario(root + "/scenarios/paper-table2.toml");
}

}  // namespace rins::emu::testing
