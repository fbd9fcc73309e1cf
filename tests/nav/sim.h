// Helpers for the strapdown tests: runs Strapdown on exact truth increments at a fixed site and
// measures the errors against the known truth (host code).
#pragma once

#include <cmath>

#include "common/units.h"
#include "nav/attitude.h"
#include "nav/earth.h"
#include "nav/strapdown.h"
#include "truth.h"

namespace rins {
namespace navtest {

struct NavErrors {
  Vec3 phi_rad = Vec3::Zero();   // attitude error (phi model, n frame)
  Vec3 dv_mps = Vec3::Zero();    // velocity error
  double dlat_rad = 0.0, dlon_rad = 0.0, dh_m = 0.0;
  Vec3 dpos_m = Vec3::Zero();    // (east, north, up) position error in m
};

inline NavErrors nav_errors(const nav::NavState& s, const Quat& q_true, double lat, double lon,
                            double h) {
  NavErrors e;
  e.phi_rad = nav::attitude_error_phi(s.q_b_n, q_true);
  e.dv_mps = s.v_n_mps;
  e.dlat_rad = s.lat_rad - lat;
  e.dlon_rad = s.lon_rad - lon;
  e.dh_m = s.h_m - h;
  e.dpos_m = Vec3(e.dlon_rad * (nav::prime_vertical_radius_m(lat) + h) * std::cos(lat),
                  e.dlat_rad * (nav::meridian_radius_m(lat) + h), e.dh_m);
  return e;
}

}  // namespace navtest
}  // namespace rins
