// Long strapdown runs (label slow): 1 h stationary with perfect sensors, 2 h Schuler response to a
// north accel bias, 2 h response to gyro biases (vs the closed-form static error solution), and
// 30 min gimbal rotations at 20 deg/s about each axis with exact increments.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "error_model.h"
#include "sim.h"

using namespace rins;
using namespace rins::nav;
using namespace rins::navtest;
using units::kArcsec_rad;
using units::kDeg_rad;

namespace {
constexpr double kLat = 40.0 * kDeg_rad, kLon = 116.0 * kDeg_rad, kH = 50.0;
constexpr double kTs = 2.5e-4;
constexpr int kN = 20;
constexpr double kT = kN * kTs;

NavState site_state(const Quat& q) {
  NavState s;
  s.q_b_n = q;
  s.lat_rad = kLat;
  s.lon_rad = kLon;
  s.h_m = kH;
  return s;
}

struct Trace {
  std::vector<double> t;
  std::vector<NavErrors> e;
};

// Static level IMU (b = n) with constant sensor biases (body); records errors every `every` cycles.
Trace run_static_biased(const Vec3& gyro_bias, const Vec3& accel_bias, double seconds, int every,
                        HeightMode mode) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  StaticMotion m;
  Vec3 th[kN], dv[kN];
  // Constant rates: the exact increment of a constant rate is rate * h (no motion inside a sample).
  site_increments(m, es.omega_ie_n_radps, es.g_n_mps2, kT, kTs, kN, th, dv);
  for (int k = 0; k < kN; ++k) {
    th[k] += gyro_bias * kTs;
    dv[k] += accel_bias * kTs;
  }
  StrapdownConfig cfg;
  cfg.height_mode = mode;
  cfg.h_ref_m = kH;
  Strapdown sd(cfg);
  sd.init(site_state(Quat::Identity()), 0.0);
  Trace tr;
  const int cycles = static_cast<int>(seconds / kT + 0.5);
  for (int c = 1; c <= cycles; ++c) {
    sd.update(th, dv, kN, kTs);
    if (c % every == 0) {
      tr.t.push_back(c * kT);
      tr.e.push_back(nav_errors(sd.state(), Quat::Identity(), kLat, kLon, kH));
    }
  }
  return tr;
}

// Parabolic refinement of an extremum at index i of y sampled at spacing dt from t0.
double refine_extremum(const std::vector<double>& y, size_t i, double t0, double dt) {
  const double a = y[i - 1], b = y[i], c = y[i + 1];
  const double d = 0.5 * (a - c) / (a - 2 * b + c);
  return t0 + (static_cast<double>(i) + d) * dt;
}
}  // namespace

TEST(StrapdownLong, StationaryPerfectSensorsOneHour) {
  Euler eu;
  eu.heading_rad = 30.0 * kDeg_rad;
  eu.pitch_rad = 2.0 * kDeg_rad;
  eu.roll_rad = -3.0 * kDeg_rad;
  StaticMotion m;
  m.C0 = dcm_from_euler(eu);
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  Vec3 th[kN], dv[kN];
  site_increments(m, es.omega_ie_n_radps, es.g_n_mps2, kT, kTs, kN, th, dv);
  for (HeightMode mode : {HeightMode::kFree, HeightMode::kHeldHeight}) {
    StrapdownConfig cfg;
    cfg.height_mode = mode;
    cfg.h_ref_m = kH;
    Strapdown sd(cfg);
    sd.init(site_state(quat_from_dcm(m.C0)), 0.0);
    const int cycles = static_cast<int>(3600.0 / kT + 0.5);
    double max_att = 0, max_vel = 0, max_pos = 0;
    for (int c = 1; c <= cycles; ++c) {
      sd.update(th, dv, kN, kTs);
      if (c % 200 == 0 || c == cycles) {
        const NavErrors e = nav_errors(sd.state(), quat_from_dcm(m.C0), kLat, kLon, kH);
        max_att = std::max(max_att, e.phi_rad.norm());
        max_vel = std::max(max_vel, e.dv_mps.norm());
        max_pos = std::max(max_pos, e.dpos_m.norm());
      }
    }
    EXPECT_LT(max_pos, 0.01);
    EXPECT_LT(max_vel, 1e-5);
    EXPECT_LT(max_att, 0.01 * kArcsec_rad);
    std::printf("stationary 1 h (%s height): max errors pos %.3e m, vel %.3e m/s, att %.3e arcsec\n",
                mode == HeightMode::kFree ? "free" : "held", max_pos, max_vel, max_att / kArcsec_rad);
  }
}

TEST(StrapdownLong, SchulerResponseToNorthAccelBias) {
  const double bias = 10.0 * units::kUg_mps2;
  const Trace tr = run_static_biased(Vec3::Zero(), Vec3(0.0, bias, 0.0), 7200.0, 200,
                                     HeightMode::kHeldHeight);
  std::vector<double> dL;
  for (const auto& e : tr.e) dL.push_back(e.dlat_rad);
  // Closed form (Schuler + Foucault, docs/nav.md 3.6):
  //   dL = (b/g) [1 - cos(Wz t) cos(w t) - (Wz/w) sin(Wz t) sin(w t)],  w^2 = g/(RM+h) + Wz^2.
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const double ws2 = es.g_mps2 / (es.RM_m + kH);
  const double Wz = wgs84::kOmegaIe_radps * std::sin(kLat);
  const double w = std::sqrt(ws2 + Wz * Wz);
  const double T_schuler = 2.0 * units::kPi / std::sqrt(ws2);
  auto closed = [&](double t) {
    return bias / es.g_mps2 *
           (1.0 - std::cos(Wz * t) * std::cos(w * t) - Wz / w * std::sin(Wz * t) * std::sin(w * t));
  };
  // Maximum (half period) and the return minimum (one period).
  const double dt = tr.t[1] - tr.t[0];
  size_t imax = 0, imin = 0;
  for (size_t i = 1; i + 1 < dL.size(); ++i) {
    if (dL[i] > dL[imax]) imax = i;
    if (tr.t[i] > 0.75 * T_schuler && tr.t[i] < 1.25 * T_schuler && (imin == 0 || dL[i] < dL[imin])) imin = i;
  }
  const double t_max = refine_extremum(dL, imax, tr.t[0], dt);
  const double t_min = refine_extremum(dL, imin, tr.t[0], dt);
  EXPECT_NEAR(T_schuler / 60.0, 84.4, 0.1);  // the classic 84.4 min
  EXPECT_NEAR(t_min / T_schuler, 1.0, 0.005) << t_min;
  EXPECT_NEAR(2.0 * t_max / T_schuler, 1.0, 0.005) << t_max;
  double peak_closed = 0, max_dev = 0;
  for (size_t i = 0; i < dL.size(); ++i) {
    peak_closed = std::max(peak_closed, closed(tr.t[i]));
    max_dev = std::max(max_dev, std::fabs(dL[i] - closed(tr.t[i])));
  }
  EXPECT_NEAR(dL[imax] / peak_closed, 1.0, 0.02);
  EXPECT_LT(max_dev, 0.02 * peak_closed);
  // The linear static error model (expm) agrees too.
  const Mat14 A = static_error_model(kLat, kH);
  Vec14 x0 = Vec14::Zero();
  x0(12) = bias;
  double max_dev_lti = 0;
  for (size_t i = 0; i < dL.size(); i += 30) {
    max_dev_lti = std::max(max_dev_lti, std::fabs(dL[i] - static_error_solution(A, x0, tr.t[i])(6)));
  }
  EXPECT_LT(max_dev_lti, 0.005 * peak_closed);
  std::printf("Schuler: period %.3f min (2 t_max %.3f min, theory %.3f min), peak dL %.4e rad "
              "(closed form %.4e), max |sim-closed| %.2f %%, max |sim-expm| %.3f %% of peak\n",
              t_min / 60.0, 2 * t_max / 60.0, T_schuler / 60.0, dL[imax], peak_closed,
              100.0 * max_dev / peak_closed, 100.0 * max_dev_lti / peak_closed);
}

TEST(StrapdownLong, GyroBiasMatchesStaticErrorSolution) {
  // 0.01 deg/h on each gyro, level IMU (b = n, so body bias = E/N/U bias), 2 h.
  const double eps = 0.01 * units::kDph_radps;
  const Vec3 bias(eps, -eps, eps);
  const Trace tr = run_static_biased(bias, Vec3::Zero(), 7200.0, 200, HeightMode::kHeldHeight);
  const Mat14 A = static_error_model(kLat, kH);
  Vec14 x0 = Vec14::Zero();
  x0.segment<3>(8) = bias;
  Vec3 max_ref = Vec3::Zero(), max_dev = Vec3::Zero();
  for (size_t i = 0; i < tr.t.size(); i += 30) {
    const Vec14 x = static_error_solution(A, x0, tr.t[i]);
    for (int j = 0; j < 3; ++j) {
      max_ref(j) = std::max(max_ref(j), std::fabs(x(j)));
      max_dev(j) = std::max(max_dev(j), std::fabs(tr.e[i].phi_rad(j) - x(j)));
    }
  }
  for (int j = 0; j < 3; ++j) EXPECT_LT(max_dev(j), 0.01 * max_ref(j)) << j;
  // Textbook single-bias forms: heading phi_U = -eps_U t for t << 24 h (vertical gyro bias only);
  // east tilt phi_E = -(eps_E / w_s) sin(w_s t), Schuler-bounded (east gyro bias only).
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const double ws = std::sqrt(es.g_mps2 / (es.RM_m + kH));
  const Trace tu = run_static_biased(Vec3(0, 0, eps), Vec3::Zero(), 600.0, 200, HeightMode::kHeldHeight);
  const Trace te = run_static_biased(Vec3(eps, 0, 0), Vec3::Zero(), 1266.0, 200, HeightMode::kHeldHeight);
  const double tu_end = tu.t.back(), te_end = te.t.back();
  EXPECT_NEAR(tu.e.back().phi_rad.z() / (-eps * tu_end), 1.0, 0.01);
  EXPECT_NEAR(te.e.back().phi_rad.x() / (-eps / ws * std::sin(ws * te_end)), 1.0, 0.01);
  std::printf("single biases: phi_U(%.0f s) = %.4f arcsec (-eps t = %.4f), phi_E(%.0f s) = %.4f arcsec "
              "(-eps/ws sin(ws t) = %.4f)\n", tu_end, tu.e.back().phi_rad.z() / kArcsec_rad,
              -eps * tu_end / kArcsec_rad, te_end, te.e.back().phi_rad.x() / kArcsec_rad,
              -eps / ws * std::sin(ws * te_end) / kArcsec_rad);
  std::printf("gyro bias 0.01 deg/h (E,-N,U), 2 h: max |phi| E/N/U %.3f/%.3f/%.3f arcsec, max |sim-expm| %.4f/%.4f/%.4f arcsec\n",
              max_ref(0) / kArcsec_rad, max_ref(1) / kArcsec_rad, max_ref(2) / kArcsec_rad,
              max_dev(0) / kArcsec_rad, max_dev(1) / kArcsec_rad, max_dev(2) / kArcsec_rad);
}

TEST(StrapdownLong, GimbalRotationsAboutEachAxis) {
  const EarthState es = earth_state(kLat, kH, Vec3::Zero());
  const Vec3 axes[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  for (int a = 0; a < 3; ++a) {
    GimbalMotion m;
    m.axis = axes[a];
    m.rate_radps = 20.0 * kDeg_rad;
    StrapdownConfig cfg;
    cfg.h_ref_m = kH;
    Strapdown sd(cfg);
    sd.init(site_state(Quat::Identity()), 0.0);
    Vec3 th[kN], dv[kN];
    const int cycles = static_cast<int>(1800.0 / kT + 0.5);
    double max_att = 0, max_vel = 0;
    for (int c = 1; c <= cycles; ++c) {
      site_increments(m, es.omega_ie_n_radps, es.g_n_mps2, c * kT, kTs, kN, th, dv);
      sd.update(th, dv, kN, kTs);
      if (c % 100 == 0) {
        Mat3 C;
        Vec3 w;
        m.at(c * kT, &C, &w);
        const NavErrors e = nav_errors(sd.state(), quat_from_dcm(C), kLat, kLon, kH);
        max_att = std::max(max_att, e.phi_rad.norm());
        max_vel = std::max(max_vel, e.dv_mps.norm());
      }
    }
    EXPECT_LT(max_att, 0.1 * kArcsec_rad) << a;
    EXPECT_LT(max_vel, 1e-5) << a;
    std::printf("gimbal 20 deg/s about %c, 30 min: max attitude error %.4e arcsec, max velocity error %.3e m/s\n",
                "xyz"[a], max_att / kArcsec_rad, max_vel);
  }
}
