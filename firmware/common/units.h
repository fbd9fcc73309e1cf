// Unit conversions. Internal computations are SI (rad, m, s, m/s, m/s^2); the reporting units of
// docs/interfaces.md (deg/h, ppm, arcsec, ug, mm, ms) appear only at the I/O boundary.
#pragma once

namespace rins {
namespace units {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg_rad = kPi / 180.0;             // one degree in rad
constexpr double kArcmin_rad = kDeg_rad / 60.0;      // one arc-minute in rad
constexpr double kArcsec_rad = kDeg_rad / 3600.0;    // one arc-second in rad
constexpr double kHour_s = 3600.0;
constexpr double kDph_radps = kDeg_rad / kHour_s;    // 1 deg/h in rad/s
constexpr double kPpm = 1e-6;                        // 1 ppm, dimensionless
constexpr double kG0_mps2 = 9.80665;                 // standard gravity (unit "g" of ug, ug/g^2)
constexpr double kUg_mps2 = 1e-6 * kG0_mps2;         // 1 micro-g in m/s^2
constexpr double kMm_m = 1e-3;                       // 1 mm in m
constexpr double kMs_s = 1e-3;                       // 1 ms in s
// Noise densities.
constexpr double kDpsh_radps = kDeg_rad / 60.0;      // 1 deg/sqrt(h) in rad/sqrt(s)  (ARW)
constexpr double kUgpsHz_mps2 = kUg_mps2;            // 1 ug/sqrt(Hz) in (m/s^2)/sqrt(Hz) = m/s/sqrt(s) (VRW)

}  // namespace units
}  // namespace rins
