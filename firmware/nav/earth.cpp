#include "nav/earth.h"

#include <cmath>

namespace rins {
namespace nav {

double meridian_radius_m(double lat_rad) {
  const double s = std::sin(lat_rad);
  const double w2 = 1.0 - wgs84::kE2 * s * s;
  return wgs84::kA_m * (1.0 - wgs84::kE2) / (w2 * std::sqrt(w2));
}

double prime_vertical_radius_m(double lat_rad) {
  const double s = std::sin(lat_rad);
  return wgs84::kA_m / std::sqrt(1.0 - wgs84::kE2 * s * s);
}

double normal_gravity_mps2(double lat_rad, double h_m) {
  const double s2 = std::sin(lat_rad) * std::sin(lat_rad);
  const double g0 = wgs84::kGammaE_mps2 * (1.0 + wgs84::kSomiglianaK * s2) /
                    std::sqrt(1.0 - wgs84::kE2 * s2);
  const double a = wgs84::kA_m;
  return g0 * (1.0 - 2.0 / a * (1.0 + wgs84::kF + wgs84::kM - 2.0 * wgs84::kF * s2) * h_m +
               3.0 * h_m * h_m / (a * a));
}

EarthState earth_state(double lat_rad, double h_m, const Vec3& v_n_mps) {
  EarthState e;
  const double sl = std::sin(lat_rad);
  const double cl = std::cos(lat_rad);
  const double w2 = 1.0 - wgs84::kE2 * sl * sl;
  const double sw = std::sqrt(w2);
  e.RN_m = wgs84::kA_m / sw;
  e.RM_m = e.RN_m * (1.0 - wgs84::kE2) / w2;
  e.g_mps2 = normal_gravity_mps2(lat_rad, h_m);
  const double rm = e.RM_m + h_m;
  const double rn = e.RN_m + h_m;
  e.omega_ie_n_radps = Vec3(0.0, wgs84::kOmegaIe_radps * cl, wgs84::kOmegaIe_radps * sl);
  e.omega_en_n_radps = Vec3(-v_n_mps.y() / rm, v_n_mps.x() / rn, v_n_mps.x() * (sl / cl) / rn);
  e.omega_in_n_radps = e.omega_ie_n_radps + e.omega_en_n_radps;
  e.g_n_mps2 = Vec3(0.0, 0.0, -e.g_mps2);
  return e;
}

Vec3 position_rate(const EarthState& e, double lat_rad, double h_m, const Vec3& v_n_mps) {
  return Vec3(v_n_mps.y() / (e.RM_m + h_m), v_n_mps.x() / ((e.RN_m + h_m) * std::cos(lat_rad)),
              v_n_mps.z());
}

Vec3 position_rate(double lat_rad, double h_m, const Vec3& v_n_mps) {
  EarthState e;
  e.RM_m = meridian_radius_m(lat_rad);
  e.RN_m = prime_vertical_radius_m(lat_rad);
  return position_rate(e, lat_rad, h_m, v_n_mps);
}

Vec3 ecef_from_geodetic_m(double lat_rad, double lon_rad, double h_m) {
  const double rn = prime_vertical_radius_m(lat_rad);
  const double cl = std::cos(lat_rad);
  return Vec3((rn + h_m) * cl * std::cos(lon_rad), (rn + h_m) * cl * std::sin(lon_rad),
              (rn * (1.0 - wgs84::kE2) + h_m) * std::sin(lat_rad));
}

Mat3 dcm_n_to_e(double lat_rad, double lon_rad) {
  const double sl = std::sin(lat_rad), cl = std::cos(lat_rad);
  const double so = std::sin(lon_rad), co = std::cos(lon_rad);
  Mat3 C;
  // columns: East, North, Up in ECEF
  C << -so, -sl * co, cl * co,
        co, -sl * so, cl * so,
       0.0, cl, sl;
  return C;
}

}  // namespace nav
}  // namespace rins
