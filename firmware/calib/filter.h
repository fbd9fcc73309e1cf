// The 43-state online self-calibration filter (paper eq. (18)-(24)), closed loop, time-sliced.
//
// Cycle structure (200 Hz navigation cycles, cycles_per_step N, e.g. 20 -> 10 Hz Kalman epochs):
//  - every cycle: the 9 non-zero rows of F (error_model.h) at the cycle's midpoint kinematics are
//    integrated into the transition matrix, Phi <- (I + F T) Phi, kept in block form
//    Phi = [[A, B], [0, I]] (A 9x9 nav-nav, B 9x34 nav-cal): ~3.5k multiply-adds per cycle;
//  - at an epoch (every N cycles): Phi and the measurement (z, H) are latched, Phi restarts;
//  - the following background passes each run bounded pieces of the epoch's work (time-distributed
//    update, PSINS "TDUpdate" idea), in this order (kPropPieces + 1 + rows + 2 pieces):
//      T = Phi_n P (Phi_n = [A B], the nav rows of Phi; 9x43), kPropPieces blocks of its columns,
//          skipping the all-zero and adding the unit columns of Phi_n (<= 5.6k MACs each);
//      P_nn <- T Phi_n^T (upper half, mirrored), P_nc <- T_c, + Q, symmetrise the nav block;
//      one sequential scalar Joseph update per measurement row (3 position rows; 6 with
//          use_velocity_measurement), upper half of P, mirrored;
//      guards (finite, positive variances), full symmetrisation, lever-split projection;
//      floors/clamps, snapshot of the good covariance, which residuals are fed back;
//    each background_slice() runs pieces_per_pass() = ceil(pieces / N) of them (1 when
//    N >= pieces), so the last one is done before the next epoch; the feedback comes in the ISR
//    after it
//    (time_sliced = false runs all pieces in the epoch cycle).
//  - feedback (closed loop), in the ISR after the last piece: the posterior nav errors, carried to
//    the current cycle through the partial Phi accumulated since the epoch, are handed to the
//    strapdown (feedback()), and the calibration residuals are added to the estimates (estimate());
//    the state is then zero. The app re-derives its compensation matrices when
//    feedback().params_changed is set.
// Divergence guards (docs/calibration-model.md section 7): a non-finite or non-positive variance
// after an update restores the covariance snapshot of the last good epoch and drops the epoch
// (counted); three in a row re-initialise the covariance from the prior (counted). Innovations beyond
// the gate are rejected per scalar (counted).
// Firmware code: C++14, no heap; the object is ~50 kB and must be static or a member, not on a small stack.
#pragma once

#include <cstdint>

#include "calib/compensation.h"
#include "calib/error_model.h"
#include "calib/states.h"
#include "common/imu_params.h"

namespace rins {
namespace calib {

enum class CalibModel : uint8_t {
  kPaper = 0,        // all 43 states
  kTraditional = 1,  // the reference method: no angular-rate coupling states (Kw fixed at prior)
  kPaperSize = 2,    // the 43 states plus the six size-effect states (docs/calibration-model.md 9)
};

using StateVec = VecN<kNumStates>;
using CovMat = MatRC<kNumStates, kNumStates>;
using PhiA = MatRC<kNumNavStates, kNumNavStates>;
using PhiB = MatRC<kNumNavStates, kNumCalStates>;
using PhiRows = MatRC<kNumNavStates, kNumStates>;  // the nav rows [A B] of Phi

struct CalibConfig {
  CalibModel model = CalibModel::kPaper;
  int cycles_per_step = 20;        // navigation cycles per Kalman epoch (1..200)
  bool time_sliced = true;
  bool dense_propagation = false;  // reference dense 43x43 Phi P Phi^T (tests, benchmarks)
  ImuParams prior_sigma;           // 1-sigma of the initial estimates, SI, per parameter
  double size_prior_sigma_m = 0.05;  // 1-sigma of the six size-effect parameters (kPaperSize), m
  double init_tilt_sigma_rad = 1e-3;
  double init_heading_sigma_rad = 1e-2;
  double init_vel_sigma_mps = 1e-3;
  double init_pos_sigma_m = 0.05;
  double gyro_arw_rad_per_sqrt_s = 2.908882086657216e-8;   // 1e-4 deg/sqrt(h)
  double accel_vrw_mps_per_sqrt_s = 1.96133e-5;             // 2 ug/sqrt(Hz)
  double gyro_bias_rw_radps_per_sqrt_s = 0.0;               // bias instability as a random walk
  double accel_bias_rw_mps2_per_sqrt_s = 0.0;
  double vel_meas_sigma_mps = 1e-5;  // quantisation (PIGA pulse), model residuals
  // The velocity rows of the measurement (paper eq. (23)); off by default, the position rows only
  // (why: docs/calibration-model.md "Which rows are used").
  bool use_velocity_measurement = false;
  double pos_meas_sigma_m = 1e-4;
  double innovation_gate_sigma = 30.0;  // reject a scalar innovation beyond this many sigma
  // Second-order term of the bilinear Kw .* (gyro error) coupling (the accelerometers respond to the
  // true rate, the compensation uses the estimated one): velocity process noise
  // C diag(var(Kw_i) var(dw_i)) C^T * corr_s per second (Gaussian second-order filter term, treated
  // as coloured with this correlation time, about one rotation). 0 disables it.
  double second_order_corr_s = 0.0;  // disabled: see docs/calibration-results.md
  // Feedback of calibration states only once observable: a calibration residual is added to the
  // estimate (and the compensation rebuilt) only after its sigma has fallen below this fraction of
  // its prior sigma (lever arms: the sigma of their sum); until then it stays in the filter state
  // (propagated linearly: the nav error it makes is predicted by B x_c). Latched per state.
  // Nav states are always fed back. >= 1e3: feed back everything every epoch (the old behaviour).
  double feedback_sigma_ratio = 0.2;
  // The two lever arms enter the data only through their sum (docs/calibration-model.md section 4):
  // after each epoch the unobservable combination (sigma_i^2 l - sigma_o^2 r per axis, uncorrelated
  // with the sum under the prior) is reset to its prior variance, uncorrelated with everything, and
  // its residual to zero. Individual sigmas then stay at the honest conditional value.
  bool lever_split_unobservable = true;
  // Gating policy: this many consecutive epochs with a gated scalar are divergence, not outliers:
  // the nav block of P is re-opened to max(current, initial) variances and its correlations with
  // the calibration states dropped (counted divergence_inflations). 0 disables.
  int gated_epochs_divergence = 20;
  // true: F and H at the midpoint between the applied estimates and the best estimates (applied +
  // residuals not yet fed back), the secant slope of f(applied) - f(true) to second order. Off by
  // default (why: docs/calibration-model.md section 5).
  bool midpoint_linearisation = false;
  bool feed_back_lever_arms = true;  // false: lever-arm residuals stay in the state (diagnostics)
  // Time constant (s) of the reference attitude F and H are evaluated at (calib::ReferenceAttitude,
  // built by the caller from the gimbal attitude; the filter takes the attitude of ErrorModelPoint and
  // MeasurementPoint::C_b_n_lin as given). 300 s: long against the epoch-to-epoch corrections, short
  // against the path. <= 0: the strapdown attitude. app::SelfCalibration uses it in a boot that
  // starts from a calibrated set (a boot from nominal parameters has real mrad attitude errors);
  // docs/calibration-model.md section 5.
  double reference_attitude_tau_s = 300.0;
};

// Bias-instability model of one sensor type: the flicker bias (IEEE-952 coefficient B, Allan
// deviation floor f = 0.664 B from seconds to ~1000 s) as white noise N^2 (added to ARW^2 / VRW^2)
// plus a bias random walk q. Each term alone reaches the floor at its own averaging time:
// N^2 / white_crossing_s = f^2 and q rw_crossing_s / 3 = f^2. Their sum N^2 / tau + q tau / 3 is
// smallest at sqrt(white_crossing_s rw_crossing_s), 2 sqrt(white_crossing_s / rw_crossing_s) f^2
// there; a flat floor cannot be matched everywhere by white + random walk
// (docs/calibration-model.md section 5).
struct FlickerModel {
  double white_crossing_s;  // s: N^2 / tau = f^2 at this tau
  double rw_crossing_s;     // s: q tau / 3 = f^2 at this tau
};
// Both sensor types: white part crossing the floor at 50 s, random walk at 400 s; chosen by Monte
// Carlo (docs/calibration-model.md section 5).
constexpr FlickerModel kGyroFlickerModel = {50.0, 400.0};
constexpr FlickerModel kAccelFlickerModel = {50.0, 400.0};
// White-noise N^2 and random-walk q (per s) of a model, in units of f^2.
inline double flicker_white_var_s(const FlickerModel& m) { return m.white_crossing_s; }
inline double flicker_rw_rate_per_s(const FlickerModel& m) { return 3.0 / m.rw_crossing_s; }

// Defaults: priors wide enough for an IMU with no calibration at all (1000 ppm scale, 20 arcmin
// misalignment, 0.1 deg/h, 2000 ug, Kw 5 (m/s^2)/(rad/s), lever arms 30 mm, lag 1 ms); noise from
// the paper-grade sensor specs, bias instabilities (B, IEEE-952 coefficient, SI) as FlickerModel
// models. Position rows only (use_velocity_measurement), F/H at the applied estimates.
CalibConfig default_calib_config(double gyro_arw_rad_per_sqrt_s, double accel_vrw_mps_per_sqrt_s,
                                 double gyro_bias_instability_radps,
                                 double accel_bias_instability_mps2,
                                 const FlickerModel& gyro_flicker = kGyroFlickerModel,
                                 const FlickerModel& accel_flicker = kAccelFlickerModel);

struct NavFeedback {
  Vec3 phi_rad = Vec3::Zero();   // subtract from the attitude: q := exp(phi) q
  Vec3 dv_mps = Vec3::Zero();    // v -= dv
  double dlat_rad = 0.0, dlon_rad = 0.0, dh_m = 0.0;
  bool params_changed = false;
};

struct CalibDiagnostics {
  uint32_t epochs = 0;
  uint32_t updates = 0;              // scalar updates applied
  uint32_t gated = 0;                // scalar innovations rejected by the gate
  uint32_t recoveries = 0;           // epochs dropped, covariance restored from the snapshot
  uint32_t covariance_resets = 0;    // covariance re-initialised from the prior
  uint32_t floors_applied = 0;       // variances raised to their floor
  uint32_t clamps_applied = 0;       // variances scaled down to their ceiling
  uint32_t bad_inputs = 0;           // cycles with non-finite input (skipped)
  uint32_t relinearisations = 0;     // request_relinearisation() carried out
  uint32_t late_slices = 0;          // epochs whose pieces were forced into the ISR by the next one
  uint32_t divergence_inflations = 0;// runs of gated epochs treated as divergence (nav P re-opened)
  double last_nis = 0.0;             // normalised innovation squared of the last epoch (6 dof)
  // Normalised innovations nu / sqrt(h P h^T + r) of the last epoch's sequential scalar updates
  // (v_E, v_N, v_U, lat, lon, h order of base_measurement; gated ones included): N(0,1) when the
  // filter is consistent.
  double last_nu_norm[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
};

class CalibrationFilter {
 public:
  // Start: estimates (forward sense, SI) the compensation currently applies, and the base site.
  void init(const CalibConfig& cfg, const ImuParams& initial_estimate, const BaseSite& site);
  // One navigation cycle (after the strapdown update with data compensated by estimate()):
  // pt = the cycle's midpoint kinematics, mp = the navigation output at the cycle end.
  // Returns true when this cycle produced feedback (then apply feedback() and, if
  // params_changed, reload the compensation from estimate()).
  // Equivalent to on_cycle_isr() followed by one background_slice().
  bool cycle(const ErrorModelPoint& pt, const MeasurementPoint& mp, double T_s);
  // The same split for an app with an ISR and a background loop: on_cycle_isr() integrates F,
  // latches epochs and applies a finished update (cheap, bounded); background_slice() runs the
  // next pieces_per_pass() pending pieces of the epoch's work and returns true while more are
  // pending. Pieces still pending at the next epoch are run synchronously in the ISR (the epoch
  // counted in late_slices).
  bool on_cycle_isr(const ErrorModelPoint& pt, const MeasurementPoint& mp, double T_s);
  bool background_slice();
  // The same as on_cycle_isr() with the epoch's measurement given (z = H X + noise), for simulations.
  bool on_cycle_isr_z(const ErrorModelPoint& pt, const MeasVec& z, const MeasMat& H, double T_s);

  const NavFeedback& feedback() const { return fb_; }
  // Estimates applied to the compensation (the fed-back part).
  const ImuParams& estimate() const { return est_; }
  // Size-effect estimates (m, calib::SizeParam order; zero unless kPaperSize): applied, and with
  // the residuals not yet fed back; 1-sigma of parameter k (its prior sigma when inactive).
  const SizeVec& size_estimate() const { return size_est_; }
  SizeVec size_estimate_total() const;
  double size_sigma(int k) const;
  // Best current estimates: estimate() plus the residuals not yet fed back (report these).
  ImuParams estimate_total() const;
  const CompensationMatrices& matrices() const { return m_; }
  // 1-sigma of ImuParams index i (SI); for an inactive state, its prior sigma.
  double param_sigma(int imu_index) const;
  const CovMat& covariance() const { return P_; }
  bool state_active(int s) const { return active_[s]; }
  // Relinearisation (docs/calibration-model.md section 8), done in the next epoch's last piece:
  // the residuals of the calibration states whose feedback is due are fed back, the others dropped,
  // and the covariance restarts from its initial values (prior sigmas, the initial nav sigmas, no
  // correlations) around the new estimates; feedback gating starts again. What the data before it
  // said is given up: it was linearised about a start too far from the truth.
  void request_relinearisation() { relin_pending_ = true; }
  const CalibDiagnostics& diagnostics() const { return diag_; }
  const CalibConfig& config() const { return cfg_; }

  // Building blocks (public for tests and benchmarks).
  // P <- Phi P Phi^T with Phi = [[A, B], [0, I]]: the pieces below in sequence (the sliced filter
  // runs the same pieces, so its propagation equals this one bit for bit).
  static void propagate_structured(const PhiA& A, const PhiB& B, CovMat* P);
  static void propagate_dense(const PhiA& A, const PhiB& B, CovMat* P);
  // Kind of each column k of Phi_n: kColZero (B's lever-arm columns stay exactly zero), the row r
  // of a unit column e_r (A's longitude column: no error dynamics depend on longitude), kColGeneral.
  static constexpr signed char kColZero = -1, kColGeneral = kNumNavStates;
  // The columns of Phi_n by kind (phi_column_kinds): n, the states in use (kNumNavStates < n <=
  // kNumStates; states k >= n are left out: their covariance rows and columns and their Phi columns
  // must be zero), kind[k] (kColZero for k >= n), the general and the unit columns in order.
  struct PhiColumns {
    int n;
    signed char kind[kNumStates];
    unsigned char general[kNumStates];
    int n_general;
    unsigned char unit[kNumStates];
    int n_unit;
  };
  static void phi_column_kinds(const PhiRows& Phin, PhiColumns* cols, int n = kNumStates);
  // T(:, c) = Phi_n P(:, c) for c in [c0, c1), by column kinds (the general columns summed in
  // order, then the unit ones added).
  static void phi_rows_times_cov(const PhiRows& Phin, const PhiColumns& cols, const CovMat& P,
                                 int c0, int c1, PhiRows* T);
  // From T = Phi_n P (all columns): P_nn = T Phi_n^T (upper half, mirrored), P_nc = T_c, P_cn = T_c^T.
  static void propagate_write_back(const PhiRows& Phin, const PhiColumns& cols, const PhiRows& T,
                                   CovMat* P);
  // Sequential scalar Joseph update with row h (only columns in cols[0..ncols) non-zero), P
  // symmetric: its upper half is updated and mirrored.
  // Returns false (and leaves P, x unchanged) when gated or the innovation variance is not positive.
  static bool joseph_scalar_update(CovMat* P, StateVec* x, const MatRC<1, kNumStates>& h,
                                   const int* cols, int ncols, double z, double r, double gate_sigma,
                                   double* nis, double* nu_norm = nullptr, int n = kNumStates);
  // Column blocks of T = Phi_n P, one background piece each.
  static constexpr int kPropPieces = 3;
  // States in use: kNumStates for kPaperSize, kSizeBase (the paper's 43) for the other models,
  // whose size-effect states are inactive with zero rows and columns in P and F: every loop over
  // states stops here, so the other models cost what they did before the size-effect states.
  int states_in_use() const { return n_; }
  // Background pieces per epoch and how many one background_slice() runs (ceil(pieces / N)).
  int pieces_per_epoch() const { return n_pieces_; }
  int pieces_per_pass() const { return per_pass_; }

 private:
  bool isr_common(const ErrorModelPoint& pt, const MeasurementPoint* mp, const MeasVec* z,
                  const MeasMat* H, double T_s);
  void init_covariance();
  void run_piece(int p);
  void piece_propagate(int part);
  void piece_write_back();
  void piece_update_row(int row, bool last);
  void piece_check();
  void piece_snapshot();
  void finish_isr();
  void add_process_noise(double Tf_s);
  bool covariance_ok() const;
  void apply_floors_and_clamps();
  void project_lever_split();
  bool feedback_due(int s);
  void update_linearisation_point();
  // est_ plus `fraction` of the residuals not yet fed back (S_g kept lower triangular).
  ImuParams with_unfed_residuals(double fraction) const;

  CalibConfig cfg_{};
  BaseSite site_{};
  ImuParams est_{};
  SizeVec size_est_ = SizeVec::Zero();
  ImuParams prior_{};
  CompensationMatrices m_{};
  CompensationMatrices m_lin_{};  // F/H linearisation point (midpoint_linearisation)
  double pos_per_m_[3] = {0.0, 0.0, 0.0};  // position states per metre (N -> lat, E -> lon, U -> h)
  bool active_[kNumStates];
  double sigma0_[kNumStates];
  double floor_var_[kNumStates];
  double ceil_var_[kNumStates];

  CovMat P_;
  CovMat P_good_;
  StateVec x_;
  VecN<kNumCalStates> xc_good_;  // retained calibration residuals of the last good epoch
  bool fed_[kNumStates];          // feedback of this state enabled (latched)
  // Phi accumulation since the last epoch, and the latched one of the epoch being processed.
  PhiA A_acc_;
  PhiB B_acc_;
  PhiRows Phin_lat_;  // [A B] of the epoch being processed
  PhiRows T_;         // Phi_n P of the epoch being processed
  PhiColumns cols_;   // phi_column_kinds of Phin_lat_
  double T_acc_s_ = 0.0, T_lat_s_ = 0.0;
  Mat3 Q2_acc_ = Mat3::Zero(), Q2_lat_ = Mat3::Zero();  // second-order velocity noise (n frame)
  MeasVec z_;
  MeasMat H_;
  int cycle_in_step_ = 0;
  int stage_ = 0;     // 0 idle, p + 1: piece p pending, n_pieces_ + 1: feedback due in the ISR
  int n_pieces_ = 0;  // kPropPieces + 1 + measurement rows + 2
  int n_ = kNumStates;  // states_in_use(): kSizeBase or kNumStates
  int per_pass_ = 1;
  double upd_nis_ = 0.0;
  bool upd_any_gated_ = false;
  bool recovered_ = false;         // the epoch was dropped (covariance restored)
  bool relin_pending_ = false;     // request_relinearisation(): at the next snapshot piece
  bool fed_c_[kNumCalStates];      // calibration residuals fed back at this epoch's feedback
  int bad_in_row_ = 0;
  int gated_in_row_ = 0;  // consecutive epochs with a gated scalar
  bool epoch_ok_ = true;
  NavFeedback fb_{};
  CalibDiagnostics diag_{};
};

}  // namespace calib
}  // namespace rins
