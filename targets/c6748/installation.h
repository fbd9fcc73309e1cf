// The installation the C6748 image is configured for: the laboratory site and turntable of the
// paper (Zhang et al. 2022: Changsha, Table 1 rotation path, 120 s coarse + 180 s fine alignment),
// the board's sensor front end (FOG 0.001 arcsec per count with a 4 ms output delay, PIGA 1e-5 m/s
// per pulse on 24-bit counters) and the filter's noise model from the paper-grade sensor specs
// (ARW 1e-4 deg/sqrt(h), VRW 2 ug/sqrt(Hz), bias instabilities 3e-4 deg/h and 0.5 ug). The same
// values as scenarios/paper-table2.toml, from which the emulator configures the same firmware.
// Firmware rules: C++14, no heap.
#pragma once

#include "app/firmware.h"
#include "app/self_calibration.h"

namespace rins {
namespace c6748 {

app::FirmwareConfig installation_firmware_config();
app::SelfCalConfig installation_selfcal_config();

}  // namespace c6748
}  // namespace rins
