// WGS-84 Earth model in the ENU navigation frame (docs/conventions.md, docs/nav.md section 1):
// meridian / prime-vertical radii, Somigliana normal gravity with the WGS-84 height correction,
// earth rate, transport rate, and the position rates (dL/dt, dlambda/dt, dh/dt) from v_n.
// Firmware code: no heap, no exceptions, C++14.
#pragma once

#include "common/types.h"

namespace rins {
namespace nav {
namespace wgs84 {

constexpr double kA_m = 6378137.0;                       // semi-major axis
constexpr double kF = 1.0 / 298.257223563;               // flattening
constexpr double kB_m = kA_m * (1.0 - kF);               // semi-minor axis
constexpr double kE2 = kF * (2.0 - kF);                  // first eccentricity squared
constexpr double kOmegaIe_radps = 7.292115e-5;           // earth rotation rate
constexpr double kGM_m3ps2 = 3.986004418e14;             // geocentric gravitational constant
constexpr double kGammaE_mps2 = 9.7803253359;            // normal gravity at the equator
constexpr double kGammaP_mps2 = 9.8321849378;            // normal gravity at the poles
// Somigliana constant k = (b gamma_p) / (a gamma_e) - 1.
constexpr double kSomiglianaK = (kB_m * kGammaP_mps2) / (kA_m * kGammaE_mps2) - 1.0;
// m = omega^2 a^2 b / GM (appears in the height correction of normal gravity).
constexpr double kM = kOmegaIe_radps * kOmegaIe_radps * kA_m * kA_m * kB_m / kGM_m3ps2;

}  // namespace wgs84

// Meridian radius of curvature RM(L) (m).
double meridian_radius_m(double lat_rad);
// Prime-vertical (normal) radius of curvature RN(L) (m).
double prime_vertical_radius_m(double lat_rad);
// WGS-84 normal gravity magnitude (m/s^2) at geodetic latitude and ellipsoidal height:
// Somigliana on the ellipsoid times [1 - 2/a (1 + f + m - 2 f sin^2 L) h + 3 h^2 / a^2].
double normal_gravity_mps2(double lat_rad, double h_m);

// Everything the mechanization needs about the Earth at one point.
struct EarthState {
  double RM_m = 0.0;                       // meridian radius of curvature (without h)
  double RN_m = 0.0;                       // prime-vertical radius of curvature (without h)
  double g_mps2 = 0.0;                     // normal gravity magnitude
  Vec3 omega_ie_n_radps = Vec3::Zero();    // earth rate in n: (0, W cos L, W sin L)
  Vec3 omega_en_n_radps = Vec3::Zero();    // transport rate: (-vN/(RM+h), vE/(RN+h), vE tan L/(RN+h))
  Vec3 omega_in_n_radps = Vec3::Zero();    // omega_ie_n + omega_en_n
  Vec3 g_n_mps2 = Vec3::Zero();            // normal gravity vector (0, 0, -g)
};

EarthState earth_state(double lat_rad, double h_m, const Vec3& v_n_mps);

// Position rates from the ENU velocity: dL/dt = vN/(RM+h) (rad/s), dlambda/dt = vE/((RN+h) cos L)
// (rad/s), dh/dt = vU (m/s). Returned as (dL/dt, dlambda/dt, dh/dt).
Vec3 position_rate(double lat_rad, double h_m, const Vec3& v_n_mps);
// The same with radii already known (avoids recomputing them).
Vec3 position_rate(const EarthState& e, double lat_rad, double h_m, const Vec3& v_n_mps);

// Geodetic (L, lambda, h) -> ECEF position (m); used by tests and host tools.
Vec3 ecef_from_geodetic_m(double lat_rad, double lon_rad, double h_m);
// ENU axes at (L, lambda) expressed in ECEF: columns are East, North, Up (C_n_e).
Mat3 dcm_n_to_e(double lat_rad, double lon_rad);

}  // namespace nav
}  // namespace rins
