// The firmware configuration of the app tests that navigate from the first full cycle: the front end
// of the synthetic frames (tests/io/synth_frames.h), the site, no self-calibration path.
#pragma once

#include "../io/synth_frames.h"
#include "app/firmware.h"

namespace rins::test {

inline app::FirmwareConfig nav_config(const SynthConfig& sc, double lat_rad, double lon_rad, double h_m) {
  app::FirmwareConfig cfg;
  cfg.front_end.piga_counter_bits = sc.counter_bits;
  cfg.front_end.fog_lsb_rad = sc.fog_lsb_rad;
  for (double& l : cfg.front_end.piga_lsb_mps) l = sc.piga_lsb_mps;
  cfg.front_end.max_pulses_per_sample = 5000;
  cfg.lat_rad = lat_rad;
  cfg.lon_rad = lon_rad;
  cfg.h_m = h_m;
  cfg.use_store = false;
  cfg.start_in_navigation = true;
  cfg.initial_state.lat_rad = lat_rad;
  cfg.initial_state.lon_rad = lon_rad;
  cfg.initial_state.h_m = h_m;
  cfg.strapdown.h_ref_m = h_m;
  cfg.output_decimation = 20;
  return cfg;
}

}  // namespace rins::test
