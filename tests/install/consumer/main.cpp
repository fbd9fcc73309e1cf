// Checks, through the installed rins package, firmware results against closed forms:
// - WGS-84 normal gravity (rins::nav) against Somigliana's formula written here from the defining
//   constants (a, f, gamma_e, gamma_p; NIMA TR8350.2), and the free-air gradient 0.3086 mGal/m;
// - attitude conversions (rins::nav): Euler -> DCM / quaternion -> Euler round trips, heading 90 deg
//   puts the body y axis on East;
// - app::Firmware::base_attitude (rins::app) inverts the gimbal rotation;
// - app::Firmware boots on the emulated board (rins::hal_emu) with an erased flash: no stored set,
//   the prior's compensation.
// Prints one line per check; exit 0 when all pass, 1 otherwise.
#include <cmath>
#include <cstdio>

#include "app/firmware.h"
#include "hal_emu/emu_board.h"
#include "nav/attitude.h"
#include "nav/earth.h"

namespace {

int failures = 0;

void check(bool ok, const char* what, double got, double want) {
  std::printf("%s %s: got %.12g, want %.12g\n", ok ? "ok  " : "FAIL", what, got, want);
  if (!ok) ++failures;
}

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg_rad = kPi / 180.0;

// Somigliana: gamma(L) = gamma_e (1 + k sin^2 L) / sqrt(1 - e^2 sin^2 L) (m/s^2).
double somigliana_mps2(double lat_rad) {
  const double a_m = 6378137.0, f = 1.0 / 298.257223563;
  const double gamma_e = 9.7803253359, gamma_p = 9.8321849378;
  const double b_m = a_m * (1.0 - f), e2 = f * (2.0 - f);
  const double k = b_m * gamma_p / (a_m * gamma_e) - 1.0;
  const double s2 = std::sin(lat_rad) * std::sin(lat_rad);
  return gamma_e * (1.0 + k * s2) / std::sqrt(1.0 - e2 * s2);
}

void gravity() {
  using rins::nav::normal_gravity_mps2;
  for (double lat_deg : {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0}) {
    char what[64];
    std::snprintf(what, sizeof what, "gravity at %g deg, h 0 (m/s^2)", lat_deg);
    const double got = normal_gravity_mps2(lat_deg * kDeg_rad, 0.0), want = somigliana_mps2(lat_deg * kDeg_rad);
    check(std::fabs(got - want) < 1e-10, what, got, want);
  }
  // Free-air gradient at 45 deg over the first km: 0.3086 mGal/m = 3.086e-6 (m/s^2)/m, within 0.1 %.
  const double L = 45.0 * kDeg_rad;
  const double grad = (normal_gravity_mps2(L, 0.0) - normal_gravity_mps2(L, 1000.0)) / 1000.0;
  check(std::fabs(grad - 3.086e-6) < 1e-3 * 3.086e-6, "free-air gradient at 45 deg ((m/s^2)/m)", grad, 3.086e-6);
}

void attitude() {
  using namespace rins;
  double worst_dcm = 0.0, worst_quat = 0.0;
  for (double psi_deg : {0.0, 37.0, 90.0, 181.0, 359.0})
    for (double theta_deg : {-80.0, -10.0, 0.0, 45.0, 85.0})
      for (double gamma_deg : {-170.0, -30.0, 0.0, 60.0, 179.0}) {
        const nav::Euler e{psi_deg * kDeg_rad, theta_deg * kDeg_rad, gamma_deg * kDeg_rad};
        const nav::Euler a = nav::euler_from_dcm(nav::dcm_from_euler(e));
        const nav::Euler b = nav::euler_from_quat(nav::quat_from_euler(e));
        for (const nav::Euler* r : {&a, &b}) {
          const double err = std::fabs(nav::wrap_pi(r->heading_rad - e.heading_rad)) +
                             std::fabs(r->pitch_rad - e.pitch_rad) + std::fabs(nav::wrap_pi(r->roll_rad - e.roll_rad));
          double& worst = r == &a ? worst_dcm : worst_quat;
          if (err > worst) worst = err;
        }
      }
  check(worst_dcm < 1e-12, "Euler -> DCM -> Euler, worst error (rad)", worst_dcm, 0.0);
  check(worst_quat < 1e-12, "Euler -> quaternion -> Euler, worst error (rad)", worst_quat, 0.0);
  // Heading 90 deg (North -> body y clockwise): the body y axis points East, (1, 0, 0) in ENU.
  const Vec3 y_n = nav::dcm_from_euler(nav::Euler{90.0 * kDeg_rad, 0.0, 0.0}) * Vec3(0.0, 1.0, 0.0);
  check((y_n - Vec3(1.0, 0.0, 0.0)).norm() < 1e-15, "heading 90 deg: |body y - East|", (y_n - Vec3(1.0, 0.0, 0.0)).norm(), 0.0);
}

void base_attitude() {
  using namespace rins;
  const Mat3 C_t_n = nav::dcm_from_euler(nav::Euler{0.7, 0.01, -0.02});
  double worst = 0.0;
  for (double outer_rad : {0.0, 0.5, 1.5707963, -2.8})
    for (double inner_rad : {0.0, 1.0, -3.0}) {
      const Mat3 C_b_t = nav::rot_x(outer_rad) * nav::rot_z(inner_rad);
      worst = std::fmax(worst, (app::Firmware::base_attitude(C_t_n * C_b_t, outer_rad, inner_rad) - C_t_n).norm());
    }
  check(worst < 1e-12, "base attitude from the gimbal angles, worst |C_t_n error|", worst, 0.0);
}

void boot() {
  using namespace rins;
  hal_emu::EmuBoard board;
  app::FirmwareConfig cfg;
  cfg.prior.b_g_radps = Vec3(0.01, -0.02, 0.03) * (kDeg_rad / 3600.0);
  app::Firmware fw(board.hal(), cfg, nullptr);
  board.stop_at(10'000'000);
  board.start();
  const bool booted = fw.boot();
  check(booted, "firmware boots on the emulated board", booted, 1.0);
  check(!fw.stored_params_loaded(), "erased flash: stored parameters loaded", fw.stored_params_loaded(), 0.0);
  const double d = (fw.compensation().params().b_g_radps - cfg.prior.b_g_radps).norm();
  check(d == 0.0, "compensation gyro bias = prior, |difference| (rad/s)", d, 0.0);
}

}  // namespace

int main() {
  gravity();
  attitude();
  base_attitude();
  boot();
  std::printf("%d failure(s)\n", failures);
  return failures == 0 ? 0 : 1;
}
