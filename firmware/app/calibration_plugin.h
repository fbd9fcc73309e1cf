// The seam between the 200 Hz loop and the online self-calibration filter (firmware/calib
// implements it). The app calls, in this order:
//   begin()              once, when self-calibration starts (end of fine alignment), ISR context;
//                        returns true when the plug-in calibrates this path (it then measures the
//                        height: the firmware lets the vertical channel run free), false when it
//                        stays inactive (the firmware keeps its configured height mode)
//   on_cycle()           every navigation cycle of the self-calibration mode, ISR context: must be
//                        bounded and cheap (store the cycle, cheap propagation bookkeeping)
//   take_nav_correction()/take_params()  right after on_cycle(), ISR context: closed-loop feedback
//                        to the strapdown and to the sensor compensation (full current estimates)
//   background_slice()   once per main-loop pass outside the ISR, with a time budget; the heavy work
//                        (covariance propagation, measurement updates) goes here, time-sliced
//   end()                once, when the rotation path is finished or aborted; returns the final
//                        parameters to store (return false to keep the stored ones)
#pragma once

#include <cstdint>

#include "common/imu_params.h"
#include "common/types.h"
#include "nav/strapdown.h"

namespace rins {
namespace app {

struct CalCycle {
  double t_s = 0.0;        // end of the cycle (scenario time axis)
  double T_s = 0.0;        // cycle length
  bool valid = true;       // false: bridged beyond the rule / resync; do not use as a measurement
  std::uint16_t flags = 0; // io::CycleFlag bits
  int n_samples = 0;
  const Vec3* dtheta_rad = nullptr;  // compensated increments of the cycle (n_samples)
  const Vec3* dv_mps = nullptr;
  const nav::CycleData* nav = nullptr;   // strapdown summary of this cycle
  const nav::NavState* state = nullptr;  // state at t_s
  double enc_outer_rad = 0.0, enc_inner_rad = 0.0;  // encoder angles at t_s (delay-aligned)
  bool gimbal_moving = false;
};

// The plug-in's current (or, after end(), final) estimates for reports (the board link).
struct CalEstimates {
  ImuParams estimate;                 // total estimates, SI
  double sigma_si[kNumImuParams] = {};
  double t_s = 0.0;                   // time of the last filter cycle
  std::uint8_t model = 0;             // 0 paper, 1 traditional, 2 paper-size
  // lever.outer + lever.inner (the combination the data determine) and its sigma, m
  Vec3 lever_sum_m = Vec3::Zero(), lever_sum_sigma_m = Vec3::Zero();
  double path_s = 0.0;                // rotation-path time with the filter
  std::uint32_t epochs = 0, scalar_updates = 0, gated = 0, recoveries = 0, covariance_resets = 0;
  bool calibrated_start = false;      // began from a calibrated set
  bool reference_attitude = false;    // F/H at the reference attitude
  double relinearised_at_path_s = -1.0;  // path time (s) of the relinearisation; < 0: none
};

struct NavCorrection {
  Vec3 phi_n_rad = Vec3::Zero();
  Vec3 dv_n_mps = Vec3::Zero();
  double dlat_rad = 0.0, dlon_rad = 0.0, dh_m = 0.0;
};

class CalibrationPlugin {
 public:
  virtual bool begin(const nav::NavState& state, double t_s, const ImuParams& current) = 0;
  virtual void on_cycle(const CalCycle& cycle) = 0;
  virtual bool take_nav_correction(NavCorrection* out) = 0;
  virtual bool take_params(ImuParams* out) = 0;
  // Right after a take_params() that returned true: size-effect estimates (m, calib::SizeParam
  // order, docs/calibration-model.md section 10) to apply with that set; false: none.
  virtual bool take_size_effect(VecN<6>* out) {
    (void)out;
    return false;
  }
  // Returns true while work is pending.
  virtual bool background_slice(std::uint32_t budget_us) = 0;
  virtual bool end(bool path_completed, ImuParams* final_params) = 0;
  // Current estimates while active, the final ones after a completed end(); false when none.
  virtual bool estimates(CalEstimates* out) const {
    (void)out;
    return false;
  }

 protected:
  ~CalibrationPlugin() = default;
};

}  // namespace app
}  // namespace rins
