// Earth model and attitude algebra: values against WGS-84 references and finite differences,
// conventions of docs/conventions.md, round trips.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/units.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;
using namespace rins::nav;
using units::kDeg_rad;

TEST(Earth, NormalGravityReferenceValues) {
  // WGS-84 (NIMA TR8350.2): gamma_e, gamma_p; at 45 deg the published Somigliana constants
  // k = 0.00193185265241, e^2 = 0.00669437999013 give 9.806197769373 m/s^2.
  EXPECT_NEAR(normal_gravity_mps2(0.0, 0.0), 9.7803253359, 1e-10);
  EXPECT_NEAR(normal_gravity_mps2(90.0 * kDeg_rad, 0.0), 9.8321849378, 1e-9);
  EXPECT_NEAR(normal_gravity_mps2(45.0 * kDeg_rad, 0.0), 9.806197769373, 1e-10);
  // Free-air gradient about -3.086e-6 s^-2 at mid latitudes; the model gives -2 g/a (1+f+m-2f s^2).
  const double L = 40.0 * kDeg_rad;
  const double dgdh = (normal_gravity_mps2(L, 100.0) - normal_gravity_mps2(L, -100.0)) / 200.0;
  EXPECT_NEAR(dgdh, -3.086e-6, 0.005e-6);
}

TEST(Earth, RadiiMatchEcefFiniteDifferences) {
  for (double Ld : {0.0, 23.0, 40.0, 67.0}) {
    const double L = Ld * kDeg_rad, d = 1e-6;
    const Vec3 dr_dL = (ecef_from_geodetic_m(L + d, 0.3, 0.0) - ecef_from_geodetic_m(L - d, 0.3, 0.0)) / (2 * d);
    const Vec3 dr_dl = (ecef_from_geodetic_m(L, 0.3 + d, 0.0) - ecef_from_geodetic_m(L, 0.3 - d, 0.0)) / (2 * d);
    EXPECT_NEAR(dr_dL.norm(), meridian_radius_m(L), 1e-3) << Ld;
    EXPECT_NEAR(dr_dl.norm(), prime_vertical_radius_m(L) * std::cos(L), 1e-3) << Ld;
  }
}

TEST(Earth, TransportRateIsRotationRateOfTheNavFrame) {
  // Move with v_n; the rotation rate of n relative to e, from finite differences of C_n_e along
  // the path, must equal omega_en_n.
  const double L = 40.0 * kDeg_rad, lon = 0.2, h = 500.0;
  const Vec3 v(120.0, -80.0, 5.0);
  const Vec3 pr = position_rate(L, h, v);
  const double dt = 1e-3;
  const Mat3 C0 = dcm_n_to_e(L - pr.x() * dt, lon - pr.y() * dt);
  const Mat3 C1 = dcm_n_to_e(L + pr.x() * dt, lon + pr.y() * dt);
  const Mat3 C = dcm_n_to_e(L, lon);
  const Mat3 W = C.transpose() * (C1 - C0) / (2 * dt);  // [w_en_n x]
  const Vec3 w_fd(W(2, 1), W(0, 2), W(1, 0));
  const EarthState e = earth_state(L, h, v);
  EXPECT_LT((w_fd - e.omega_en_n_radps).norm(), 1e-12);
  // Position rate vs ECEF finite difference: d r_e / dt = C_n_e v_n.
  const Vec3 r1 = ecef_from_geodetic_m(L + pr.x() * dt, lon + pr.y() * dt, h + pr.z() * dt);
  const Vec3 r0 = ecef_from_geodetic_m(L - pr.x() * dt, lon - pr.y() * dt, h - pr.z() * dt);
  EXPECT_LT(((r1 - r0) / (2 * dt) - C * v).norm(), 1e-6);
  EXPECT_NEAR(e.omega_ie_n_radps.y(), wgs84::kOmegaIe_radps * std::cos(L), 1e-18);
  EXPECT_NEAR(e.omega_ie_n_radps.z(), wgs84::kOmegaIe_radps * std::sin(L), 1e-18);
  EXPECT_NEAR(e.g_n_mps2.z(), -normal_gravity_mps2(L, h), 1e-15);
}

TEST(Attitude, EulerConventions) {
  // Heading 90 deg: body y (forward) points East. Pitch +10 deg: body y above the horizon.
  // Roll +10 deg: body x (right wing) goes down.
  Euler e;
  e.heading_rad = 90.0 * kDeg_rad;
  Mat3 C = dcm_from_euler(e);
  EXPECT_LT((C * Vec3::UnitY() - Vec3::UnitX()).norm(), 1e-15);
  e = Euler();
  e.pitch_rad = 10.0 * kDeg_rad;
  EXPECT_NEAR((dcm_from_euler(e) * Vec3::UnitY()).z(), std::sin(10.0 * kDeg_rad), 1e-15);
  e = Euler();
  e.roll_rad = 10.0 * kDeg_rad;
  EXPECT_NEAR((dcm_from_euler(e) * Vec3::UnitX()).z(), -std::sin(10.0 * kDeg_rad), 1e-15);
  // Heading 30 deg (clockwise from North): body y = (sin 30, cos 30, 0).
  e = Euler();
  e.heading_rad = 30.0 * kDeg_rad;
  EXPECT_LT((dcm_from_euler(e) * Vec3::UnitY() - Vec3(0.5, std::sqrt(0.75), 0.0)).norm(), 1e-15);
}

TEST(Attitude, RoundTrips) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    Euler e;
    e.heading_rad = (u(rng) + 1.0) * units::kPi;
    e.pitch_rad = 0.499 * units::kPi * u(rng);
    e.roll_rad = 0.999 * units::kPi * u(rng);
    const Euler r = euler_from_quat(quat_from_euler(e));
    EXPECT_NEAR(wrap_pi(r.heading_rad - e.heading_rad), 0.0, 1e-9);
    EXPECT_NEAR(r.pitch_rad, e.pitch_rad, 1e-9);
    EXPECT_NEAR(wrap_pi(r.roll_rad - e.roll_rad), 0.0, 1e-9);
    EXPECT_LT((dcm_from_quat(quat_from_euler(e)) - dcm_from_euler(e)).norm(), 1e-14);
    // Rotation vectors: generic, tiny and close to pi.
    const double scale = (i % 3 == 0) ? 1e-9 : ((i % 3 == 1) ? 1.0 : 3.14159);
    Vec3 phi(u(rng), u(rng), u(rng));
    phi = phi.normalized() * scale * std::fabs(u(rng));
    const Vec3 back = rotvec_from_quat(quat_from_rotvec(phi));
    EXPECT_LT((back - phi).norm(), 1e-12 * (1.0 + phi.norm())) << i;
    EXPECT_LT((dcm_from_rotvec(phi) - quat_from_rotvec(phi).toRotationMatrix()).norm(), 1e-14);
    EXPECT_LT((rotvec_from_dcm(dcm_from_rotvec(phi)) - phi).norm(), 1e-9);
    // Rodrigues vs Eigen's AngleAxis.
    if (phi.norm() > 0) {
      const Mat3 ref = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
      EXPECT_LT((dcm_from_rotvec(phi) - ref).norm(), 1e-14);
    }
  }
}

TEST(Attitude, PhiErrorSenseAndCorrection) {
  // C_computed = (I - [phi x]) C_true for small phi.
  Euler e;
  e.heading_rad = 1.0;
  e.pitch_rad = 0.2;
  e.roll_rad = -0.4;
  const Quat q_true = quat_from_euler(e);
  const Vec3 phi(2e-6, -3e-6, 5e-6);
  const Mat3 C_comp = (Mat3::Identity() - skew(phi)) * q_true.toRotationMatrix();
  const Quat q_comp = quat_from_dcm(C_comp);
  EXPECT_LT((attitude_error_phi(q_comp, q_true) - phi).norm(), 1e-15 + 1e-10 * phi.norm());
  EXPECT_LT(attitude_error_phi(correct_attitude(q_comp, phi), q_true).norm(), 1e-12);
  // Exact for a large error too.
  const Vec3 big(0.3, -0.2, 0.5);
  const Quat q_c2 = quat_from_rotvec(-big) * q_true;
  EXPECT_LT((attitude_error_phi(q_c2, q_true) - big).norm(), 1e-14);
}

TEST(Attitude, NormalisationAndOrthonormalisation) {
  bool ok = true;
  EXPECT_TRUE(normalized(Quat(0, 0, 0, 0), &ok).isApprox(Quat::Identity()));
  EXPECT_FALSE(ok);
  const Quat qn = normalized(Quat(-2.0, 0.1, 0.2, 0.3), &ok);
  EXPECT_TRUE(ok);
  EXPECT_NEAR(qn.norm(), 1.0, 1e-15);
  EXPECT_GE(qn.w(), 0.0);
  Mat3 C = dcm_from_rotvec(Vec3(0.3, 0.2, -0.1));
  C(0, 1) += 1e-3;
  C(2, 2) -= 2e-3;
  const Mat3 O = orthonormalized(C);
  EXPECT_LT((O * O.transpose() - Mat3::Identity()).norm(), 1e-14);
  EXPECT_NEAR(O.determinant(), 1.0, 1e-14);
  EXPECT_NEAR(wrap_2pi(-0.1), 2 * units::kPi - 0.1, 1e-15);
  EXPECT_NEAR(wrap_pi(3 * units::kPi / 2), -units::kPi / 2, 1e-15);
}
