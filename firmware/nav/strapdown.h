// Strapdown mechanization in the ENU frame (docs/nav.md section 3).
// One call of Strapdown::update() is one navigation cycle made of n high-rate increments
// (20 at 4 kHz / 200 Hz; any 1 <= n <= kMaxSubsamples). Per cycle:
//   1. coning: dphi = sum(dtheta) + sum_{s=1}^{n-1} K_s dtheta_{n-s} x dtheta_n   (optimal n-sample
//      coefficients K_s, docs/nav.md 3.2; n = 1 uses the previous cycle's last sample, K = 1/12)
//   2. rotation compensation + sculling: dv_b = sum(dv) + 1/2 sum(dtheta) x sum(dv)
//      + sum_s K_s (dtheta_{n-s} x dv_n + dv_{n-s} x dtheta_n)
//   3. velocity: v += (I - 1/2 [zeta x]) C_b_n(t-T) dv_b + (g_n - (2 w_ie + w_en) x v_mid) T,
//      zeta = omega_in_n T, earth quantities at the extrapolated cycle midpoint
//   4. position: trapezoidal in v, radii at the midpoint; height per HeightMode
//   5. attitude: q_b_n = exp(-zeta_mid) * q_b_n * exp(dphi), zeta_mid from the true midpoint state
// Firmware code: no heap, no exceptions, C++14, bounded loops (n <= kMaxSubsamples).
#pragma once

#include <cstdint>

#include "common/types.h"
#include "nav/earth.h"

namespace rins {
namespace nav {

constexpr int kMaxSubsamples = 32;

// Optimal coning / sculling coefficient K_s (s = 1..n-1) of the n-subsample "cross with the last"
// algorithm (nulls the coning error terms lambda^3..lambda^(2n-1), lambda = Omega T_sample).
// Returns 0 for s or n out of range. Same coefficients for sculling (coning/sculling equivalence).
double coning_coefficient(int n_samples, int s);
// Coefficient used for n = 1 with the previous cycle's last sample (one-plus-previous algorithm).
constexpr double kConingPrevCoeff = 1.0 / 12.0;
// Theoretical coning drift of the algorithm for classic coning (half-angle alpha, frequency Omega),
// per cycle, divided by sin^2(alpha):
//   e(lambda) = 1/2 (n lambda - sin n lambda) - 2 (1 - cos lambda) sum_s K_s sin(s lambda)
// with lambda = Omega * dt_sample. with_correction = false gives the uncorrected (sum-only) drift.
// For n = 1 with_correction uses the previous-sample coefficient. Same function gives the sculling
// velocity error per cycle divided by A*B/Omega (angular amplitude A, in-phase accel amplitude B).
double coning_residual_per_cycle(int n_samples, double lambda_rad, bool with_correction);

// Coning / sculling / rotation compensation of one cycle (body frame of the cycle start).
// prev_dtheta / prev_dv: last sample of the previous cycle, used only when n == 1 (may be null).
// n is clamped to [0, kMaxSubsamples] (Strapdown::update rejects such cycles before calling this).
struct CompensatedIncrements {
  Vec3 dtheta_sum_rad;   // raw sum of the angle increments
  Vec3 dv_sum_mps;       // raw sum of the velocity increments
  Vec3 dphi_rad;         // rotation vector of the cycle (coning corrected if enabled)
  Vec3 dv_b_mps;         // specific-force velocity increment in the cycle-start body frame
                         // (rotation compensation and sculling if enabled)
};
struct CompensationOptions {
  bool coning = true;
  bool sculling = true;
  bool rotation = true;  // 1/2 dtheta x dv
};
void compensate_increments(const Vec3* dtheta_rad, const Vec3* dv_mps, int n_samples,
                           const Vec3* prev_dtheta_rad, const Vec3* prev_dv_mps,
                           const CompensationOptions& opt, CompensatedIncrements* out);

struct NavState {
  Quat q_b_n = Quat::Identity();
  Vec3 v_n_mps = Vec3::Zero();   // ENU velocity relative to the Earth
  double lat_rad = 0.0;          // geodetic latitude
  double lon_rad = 0.0;          // longitude
  double h_m = 0.0;              // ellipsoidal height
};

// Vertical channel (docs/nav.md 3.5). The free inertial vertical channel is unstable (gravity
// gradient 2 g / R feeds height error back as acceleration, time constant ~ 570 s); a static base
// knows its height.
enum class HeightMode : uint8_t {
  kFree = 0,             // h and vU integrate freely (unstable; for short runs or external damping)
  kHeldHeight = 1,       // h := reference height every cycle (used for gravity and radii); vU still
                         // integrates, so a vertical accel error shows as a linear vU drift
                         // (observable by a zero-velocity filter). Default.
  kHeldHeightVelocity = 2,  // h := reference and vU := 0 every cycle (vertical channel off)
};

struct StrapdownConfig {
  CompensationOptions comp;
  HeightMode height_mode = HeightMode::kHeldHeight;
  double h_ref_m = 0.0;          // reference height for the held modes
};

// Result of one update() call.
enum class UpdateStatus : uint8_t {
  kOk = 0,
  kBadSampleCount = 1,   // n < 1 or n > kMaxSubsamples: cycle rejected, state and time unchanged
  kBadSampleTime = 2,    // dt_sample_s not finite or <= 0 or > 1 s: rejected, unchanged
  kNonFinite = 3,        // a non-finite increment: rejected, state unchanged, time advanced by n dt
  kNotInitialised = 4,   // update() before init(): rejected
};

// What the calibration filter needs per cycle (the cycle that just ended).
struct CycleData {
  double t_s = 0.0;              // time stamp of the cycle end (time of the returned state)
  double T_s = 0.0;              // cycle length n * dt_sample
  int n_samples = 0;
  Vec3 dtheta_sum_rad = Vec3::Zero();   // raw sum of the input increments
  Vec3 dv_sum_mps = Vec3::Zero();
  Vec3 dphi_rad = Vec3::Zero();         // compensated cycle rotation vector (body)
  Vec3 dv_b_mps = Vec3::Zero();         // compensated velocity increment (cycle-start body frame)
  Vec3 omega_ib_b_radps = Vec3::Zero(); // mean body rate = dtheta_sum / T
  Vec3 f_b_mps2 = Vec3::Zero();         // mean specific force = dv_sum / T
  Vec3 f_n_mps2 = Vec3::Zero();         // mean specific force in n = dv_sf_n / T
  Vec3 dv_sf_n_mps = Vec3::Zero();      // specific-force velocity increment in n
  Mat3 C_b_n_mid = Mat3::Identity();    // attitude at the cycle midpoint
  EarthState earth{};                   // earth quantities at the cycle midpoint
};

class Strapdown {
 public:
  Strapdown() = default;
  explicit Strapdown(const StrapdownConfig& cfg) : cfg_(cfg) {}

  void set_config(const StrapdownConfig& cfg) { cfg_ = cfg; }
  const StrapdownConfig& config() const { return cfg_; }
  void set_height_mode(HeightMode mode, double h_ref_m);

  // Start at state s, time t_s (end of the last increment already consumed). Clears history.
  void init(const NavState& s, double t_s);
  // One navigation cycle from n_samples increments (sample k covers (t - (n-k) dt, t - (n-k-1) dt]).
  UpdateStatus update(const Vec3* dtheta_rad, const Vec3* dv_mps, int n_samples,
                      double dt_sample_s);

  // Feedback correction from an error-state filter (errors in the sense estimate - truth):
  // q := exp(phi) q, v -= dv, L -= dL, lambda -= dlambda, h -= dh (h only in HeightMode::kFree;
  // the held modes keep the reference height). Extrapolation history is shifted by the same amounts.
  void correct(const Vec3& phi_n_rad, const Vec3& dv_n_mps, double dlat_rad, double dlon_rad,
               double dh_m);
  // Overwrite the state (keeps time; clears the extrapolation history).
  void set_state(const NavState& s);

  const NavState& state() const { return s_; }
  double time_s() const { return t_s_; }
  bool initialised() const { return init_; }
  const CycleData& last_cycle() const { return cyc_; }
  uint32_t cycles() const { return cycles_; }
  uint32_t rejected_cycles() const { return rejected_; }

 private:
  StrapdownConfig cfg_{};
  NavState s_{};
  NavState s_prev_{};      // state one cycle back (midpoint extrapolation)
  bool have_prev_ = false;
  Vec3 last_dtheta_rad_ = Vec3::Zero();  // last sample of the previous cycle (n = 1 coning)
  Vec3 last_dv_mps_ = Vec3::Zero();
  double last_dt_sample_s_ = 0.0;
  bool have_last_sample_ = false;
  double t_s_ = 0.0;
  bool init_ = false;
  uint32_t cycles_ = 0;
  uint32_t rejected_ = 0;
  CycleData cyc_{};
};

}  // namespace nav
}  // namespace rins
