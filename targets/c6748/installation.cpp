#include "installation.h"

#include "calib/filter.h"

namespace rins {
namespace c6748 {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kLat = 28.2 * kDeg, kLon = 112.99 * kDeg, kH = 50.0;
constexpr double kFrameRateHz = 4000.0;
constexpr double kPigaLsb = 1.0e-5;  // m/s per pulse
constexpr int kPigaBits = 24;
}  // namespace

app::FirmwareConfig installation_firmware_config() {
  app::FirmwareConfig c;
  c.front_end.piga_counter_bits = kPigaBits;
  c.front_end.fog_lsb_rad = 0.001 * kDeg / 3600.0;
  for (int i = 0; i < 3; ++i) c.front_end.piga_lsb_mps[i] = kPigaLsb;
  c.front_end.fog_delay_samples = 16;  // 4 ms at 4 kHz
  // Plausibility bound: 30 g per sample (below half the counter range).
  c.front_end.max_pulses_per_sample = static_cast<std::int32_t>(30.0 * 9.80665 / kFrameRateHz / kPigaLsb);
  c.lat_rad = kLat;
  c.lon_rad = kLon;
  c.h_m = kH;
  c.strapdown.h_ref_m = kH;
  c.coarse_s = 120.0;
  c.fine_s = 180.0;
  // The paper's Table 1: 18 stages, one per 90 s period after 180 s static, at 20 deg/s, 20 deg/s^2.
  struct S {
    bool outer;
    double deg;
  };
  const S stages[18] = {{true, 90}, {true, 180}, {true, 180}, {false, 90}, {false, 180}, {false, 180},
                        {true, 90}, {true, 180}, {true, 180}, {true, 90},  {true, 90},   {true, 90},
                        {false, 90}, {false, 90}, {false, 90}, {true, 90}, {true, 90},   {true, 90}};
  c.path.n_stages = 18;
  for (int i = 0; i < 18; ++i) {
    c.path.stages[i].axis = stages[i].outer ? hal::motion::AxisId::kOuter : hal::motion::AxisId::kInner;
    c.path.stages[i].angle_rad = stages[i].deg * kDeg;
    c.path.stages[i].t_start_s = 180.0 + 90.0 * i;
  }
  c.path.rate_radps = 20.0 * kDeg;
  c.path.accel_radps2 = 20.0 * kDeg;
  c.path.duration_s = 180.0 + 90.0 * 18;
  c.use_store = true;  // prior (nominal) only when the flash holds no valid set
  return c;
}

app::SelfCalConfig installation_selfcal_config() {
  app::SelfCalConfig s;
  s.filter = calib::default_calib_config(1e-4 * kDeg / 60.0, 2.0 * 9.80665e-6, 3e-4 * kDeg / 3600.0,
                                         0.5 * 9.80665e-6);
  s.filter.vel_meas_sigma_mps = kPigaLsb / 3.4641016151377544;  // pulse quantisation, lsb / sqrt(12)
  s.lat_rad = kLat;
  s.lon_rad = kLon;
  s.h_m = kH;
  s.relinearise_after_s = 0.5 * (180.0 + 90.0 * 18);  // a boot from nominal parameters: half the path
  return s;
}

}  // namespace c6748
}  // namespace rins
