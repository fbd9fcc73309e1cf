#include "calib/filter.h"

#include <algorithm>
#include <cmath>

#include "common/units.h"
#include "nav/earth.h"

namespace rins {
namespace calib {

CalibConfig default_calib_config(double gyro_arw, double accel_vrw, double gyro_bi_radps,
                                 double accel_bi_mps2, const FlickerModel& gyro_flicker,
                                 const FlickerModel& accel_flicker) {
  using namespace units;
  CalibConfig c;
  ImuParams& s = c.prior_sigma;
  s.b_g_radps.setConstant(0.1 * kDph_radps);
  s.b_a_mps2.setConstant(2000.0 * kUg_mps2);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      s.S_g(i, j) = (i == j) ? 1500.0 * kPpm : (i > j ? 1200.0 * kArcsec_rad : 0.0);
      s.S_a(i, j) = (i == j) ? 1500.0 * kPpm : 1200.0 * kArcsec_rad;
    }
  s.K2_mps2.setConstant(100.0 * kUg_mps2);
  s.Kw_mps2_per_radps.setConstant(5.0);
  s.lever_outer_m.setConstant(30.0 * kMm_m);
  s.lever_inner_m.setConstant(30.0 * kMm_m);
  s.accel_lag_s = 1.0 * kMs_s;
  // Bias instability (flicker) in a Markov filter (docs/calibration-model.md section 5): its fast
  // part as extra white noise, its slow part as a bias random walk (FlickerModel).
  const double fg = 0.664 * gyro_bi_radps, fa = 0.664 * accel_bi_mps2;
  c.gyro_arw_rad_per_sqrt_s = std::sqrt(gyro_arw * gyro_arw + flicker_white_var_s(gyro_flicker) * fg * fg);
  c.accel_vrw_mps_per_sqrt_s =
      std::sqrt(accel_vrw * accel_vrw + flicker_white_var_s(accel_flicker) * fa * fa);
  c.gyro_bias_rw_radps_per_sqrt_s = fg * std::sqrt(flicker_rw_rate_per_s(gyro_flicker));
  c.accel_bias_rw_mps2_per_sqrt_s = fa * std::sqrt(flicker_rw_rate_per_s(accel_flicker));
  c.pos_meas_sigma_m = 1e-5;
  return c;
}

void CalibrationFilter::init(const CalibConfig& cfg, const ImuParams& initial_estimate,
                             const BaseSite& site) {
  cfg_ = cfg;
  if (cfg_.cycles_per_step < 1) cfg_.cycles_per_step = 1;
  if (cfg_.cycles_per_step > 200) cfg_.cycles_per_step = 200;
  if (cfg_.time_sliced && cfg_.cycles_per_step < 5) cfg_.cycles_per_step = 5;
  site_ = site;
  est_ = initial_estimate;
  prior_ = initial_estimate;
  make_compensation_matrices(est_, &m_);
  m_lin_ = m_;
  const double RMh = nav::meridian_radius_m(site.lat_rad) + site.h_m;
  const double RNh = nav::prime_vertical_radius_m(site.lat_rad) + site.h_m;
  const double cL = std::cos(site.lat_rad);
  pos_per_m_[0] = 1.0 / RMh;
  pos_per_m_[1] = 1.0 / (RNh * cL);
  pos_per_m_[2] = 1.0;
  for (int s = 0; s < kNumStates; ++s) active_[s] = true;
  n_ = cfg_.model == CalibModel::kPaperSize ? kNumStates : kSizeBase;
  if (cfg_.model == CalibModel::kTraditional)
    for (int s = kAkwx; s <= kAkwz; ++s) active_[s] = false;
  for (int k = 0; k < kNumSizeParams; ++k) {
    sigma0_[kSizeBase + k] = std::fabs(cfg_.size_prior_sigma_m);
    if (cfg_.model != CalibModel::kPaperSize) active_[kSizeBase + k] = false;
  }
  size_est_.setZero();
  sigma0_[kPhiE] = sigma0_[kPhiN] = cfg_.init_tilt_sigma_rad;
  sigma0_[kPhiU] = cfg_.init_heading_sigma_rad;
  for (int s = kDvE; s <= kDvU; ++s) sigma0_[s] = cfg_.init_vel_sigma_mps;
  sigma0_[kDLat] = cfg_.init_pos_sigma_m / RMh;
  sigma0_[kDLon] = cfg_.init_pos_sigma_m / (RNh * cL);
  sigma0_[kDHgt] = cfg_.init_pos_sigma_m;
  for (int i = 0; i < kNumImuParams; ++i)
    sigma0_[state_of_imu_param(i)] = std::fabs(imu_param_si(cfg_.prior_sigma, i));
  // A zero prior sigma fixes a parameter at its initial value: the state is inactive.
  for (int s = kCalBase; s < kNumStates; ++s)
    if (!(sigma0_[s] > 0.0)) active_[s] = false;
  // Floors and ceilings of the variances.
  const double nav_floor[kNumNavStates] = {1e-9, 1e-9, 1e-9, 1e-9, 1e-9, 1e-9,
                                           1e-7 / RMh, 1e-7 / (RNh * cL), 1e-7};
  const double nav_ceil[kNumNavStates] = {0.2, 0.2, 0.5, 100.0, 100.0, 100.0,
                                          1e4 / RMh, 1e4 / (RNh * cL), 1e4};
  for (int s = 0; s < kNumStates; ++s) {
    if (s < kNumNavStates) {
      floor_var_[s] = nav_floor[s] * nav_floor[s];
      ceil_var_[s] = nav_ceil[s] * nav_ceil[s];
    } else {
      floor_var_[s] = 1e-12 * sigma0_[s] * sigma0_[s];  // sigma floor 1e-6 of the prior
      ceil_var_[s] = 100.0 * sigma0_[s] * sigma0_[s];
    }
  }
  init_covariance();
  P_good_ = P_;
  x_.setZero();
  xc_good_.setZero();
  for (int st = 0; st < kNumStates; ++st) fed_[st] = st < kNumNavStates;
  A_acc_.setIdentity();
  Q2_acc_.setZero();
  Q2_lat_.setZero();
  B_acc_.setZero();
  T_acc_s_ = 0.0;
  cycle_in_step_ = 0;
  stage_ = 0;
  n_pieces_ = kPropPieces + 1 + (cfg_.use_velocity_measurement ? 6 : 3) + 2;
  per_pass_ = (n_pieces_ + cfg_.cycles_per_step - 1) / cfg_.cycles_per_step;
  recovered_ = false;
  relin_pending_ = false;
  bad_in_row_ = 0;
  gated_in_row_ = 0;
  diag_ = CalibDiagnostics();
  fb_ = NavFeedback();
}

void CalibrationFilter::init_covariance() {
  P_.setZero();
  for (int s = 0; s < kNumStates; ++s)
    if (active_[s]) P_(s, s) = sigma0_[s] * sigma0_[s];
}

void CalibrationFilter::update_linearisation_point() {
  m_lin_ = m_;
  if (!cfg_.midpoint_linearisation) return;
  bool any = false;  // nothing pending: the midpoint is the applied set
  for (int s = kCalBase; s < kNumStates && !any; ++s) any = active_[s] && !fed_[s] && x_(s) != 0.0;
  if (!any) return;
  CompensationMatrices mid;
  make_compensation_matrices(with_unfed_residuals(0.5), &mid);
  set_size_effect(m_.size_m, &mid);
  if (mid.valid) m_lin_ = mid;
}

ImuParams CalibrationFilter::with_unfed_residuals(double fraction) const {
  ImuParams e = est_;
  for (int i = 0; i < kNumImuParams; ++i) {
    const int s = state_of_imu_param(i);
    if (active_[s] && !fed_[s]) imu_param_si(e, i) += fraction * x_(s);
  }
  e.S_g(0, 1) = e.S_g(0, 2) = e.S_g(1, 2) = 0.0;
  return e;
}

ImuParams CalibrationFilter::estimate_total() const { return with_unfed_residuals(1.0); }

SizeVec CalibrationFilter::size_estimate_total() const {
  SizeVec s = size_est_;
  for (int k = 0; k < kNumSizeParams; ++k)
    if (active_[kSizeBase + k] && !fed_[kSizeBase + k]) s(k) += x_(kSizeBase + k);
  return s;
}

double CalibrationFilter::size_sigma(int k) const {
  if (k < 0 || k >= kNumSizeParams) return 0.0;
  const int s = kSizeBase + k;
  if (!active_[s]) return sigma0_[s];
  const double v = P_(s, s);
  return v > 0.0 ? std::sqrt(v) : 0.0;
}

bool CalibrationFilter::feedback_due(int s) {
  if (fed_[s]) return true;
  if (!cfg_.feed_back_lever_arms && s >= kLox && s <= kRiz) return false;
  const double r2 = cfg_.feedback_sigma_ratio * cfg_.feedback_sigma_ratio;
  bool due;
  if (s >= kLox && s <= kRiz) {  // lever arms: by their sum (the only observable combination)
    const int i = (s - kLox) % 3, a = kLox + i, b = kRix + i;
    const double v = P_(a, a) + P_(b, b) + 2.0 * P_(a, b);
    due = v < r2 * (sigma0_[a] * sigma0_[a] + sigma0_[b] * sigma0_[b]);
  } else {
    due = P_(s, s) < r2 * sigma0_[s] * sigma0_[s];
  }
  if (due) fed_[s] = true;
  return due;
}

void CalibrationFilter::project_lever_split() {
  // Per axis: y = M x with s = l + r, e = var_r l - var_l r (prior-uncorrelated); zero e's row and
  // column, set its prior variance, zero its residual, transform back (x = M^-1 y).
  for (int i = 0; i < 3; ++i) {
    const int a = kLox + i, b = kRix + i;
    if (!active_[a] || !active_[b]) continue;
    const double va = sigma0_[a] * sigma0_[a], vb = sigma0_[b] * sigma0_[b], vs = va + vb;
    if (!(vs > 0.0)) continue;
    // rows then columns of M P M^T (M mixes rows a, b only)
    const MatRC<1, kNumStates> ra = P_.row(a), rb = P_.row(b);
    P_.row(a) = ra + rb;
    P_.row(b) = vb * ra - va * rb;
    const VecN<kNumStates> ca = P_.col(a), cb = P_.col(b);
    P_.col(a) = ca + cb;
    P_.col(b) = vb * ca - va * cb;
    P_.row(b).setZero();
    P_.col(b).setZero();
    P_(b, b) = va * vb * vs;
    const double xs = x_(a) + x_(b);
    // M^-1 = [[va, 1], [vb, -1]] / vs
    const MatRC<1, kNumStates> ya = P_.row(a), yb = P_.row(b);
    P_.row(a) = (va * ya + yb) / vs;
    P_.row(b) = (vb * ya - yb) / vs;
    const VecN<kNumStates> da = P_.col(a), db = P_.col(b);
    P_.col(a) = (va * da + db) / vs;
    P_.col(b) = (vb * da - db) / vs;
    x_(a) = va * xs / vs;
    x_(b) = vb * xs / vs;
  }
}

double CalibrationFilter::param_sigma(int i) const {
  const int s = state_of_imu_param(i);
  if (s < 0) return 0.0;
  if (!active_[s]) return sigma0_[s];
  const double v = P_(s, s);
  return v > 0.0 ? std::sqrt(v) : 0.0;
}

namespace {

using Vec2 = VecN<2>;
using Vec2Map = Eigen::Map<const Vec2>;  // two consecutive doubles, unaligned

// Two columns of a 9-row product, rows 0 .. R-1: out0[r] = sum over the general columns k (in
// order) of v[9 k + r] s0[k m], out1 the same with s1 (v: 9-row columns; s0, s1: the scalars of
// column k at stride m). Rows in pairs, an odd last row alone.
template <int R>
void nav_cols_pair(const double* v, const double* s0, const double* s1, int m,
                   const unsigned char* gen, int ng, double* out0, double* out1) {
  constexpr int n = kNumNavStates, H = R / 2;
  Vec2 x[H], y[H];
  for (int h = 0; h < H; ++h) {
    x[h].setZero();
    y[h].setZero();
  }
  double xl = 0.0, yl = 0.0;
  for (int j = 0; j < ng; ++j) {
    const int k = gen[j];
    const double* vk = v + k * n;
    const double a = s0[k * m], b = s1[k * m];
    for (int h = 0; h < H; ++h) {
      const Vec2 g = Vec2Map(vk + 2 * h);
      x[h] += g * a;
      y[h] += g * b;
    }
    if (R % 2 != 0) {
      const double g = vk[R - 1];
      xl += g * a;
      yl += g * b;
    }
  }
  for (int h = 0; h < H; ++h) {
    out0[2 * h] = x[h](0);
    out0[2 * h + 1] = x[h](1);
    out1[2 * h] = y[h](0);
    out1[2 * h + 1] = y[h](1);
  }
  if (R % 2 != 0) {
    out0[R - 1] = xl;
    out1[R - 1] = yl;
  }
}

// One column of the same product (all 9 rows).
void nav_col(const double* v, const double* s, int m, const unsigned char* gen, int ng,
             double* out) {
  constexpr int n = kNumNavStates;
  double t[n] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < ng; ++j) {
    const int k = gen[j];
    const double* vk = v + k * n;
    const double a = s[k * m];
    for (int r = 0; r < n; ++r) t[r] += vk[r] * a;
  }
  for (int r = 0; r < n; ++r) out[r] = t[r];
}

}  // namespace

void CalibrationFilter::phi_column_kinds(const PhiRows& Phin, PhiColumns* cols, int n_states) {
  cols->n = n_states;
  cols->n_general = 0;
  cols->n_unit = 0;
  for (int k = n_states; k < kNumStates; ++k) cols->kind[k] = kColZero;
  for (int k = 0; k < n_states; ++k) {
    int nonzero = 0, unit_row = -1;
    for (int r = 0; r < kNumNavStates && nonzero < 2; ++r) {  // up to the second non-zero
      const double v = Phin(r, k);
      if (v != 0.0) {
        ++nonzero;
        unit_row = v == 1.0 ? r : -1;
      }
    }
    const int kind =
        nonzero == 0 ? kColZero : (nonzero == 1 && unit_row >= 0 ? unit_row : kColGeneral);
    cols->kind[k] = static_cast<signed char>(kind);
    const unsigned char col = static_cast<unsigned char>(k);
    if (kind == kColGeneral) cols->general[cols->n_general++] = col;
    if (kind >= 0 && kind < kColGeneral) cols->unit[cols->n_unit++] = col;
  }
}

void CalibrationFilter::phi_rows_times_cov(const PhiRows& Phin, const PhiColumns& cols,
                                           const CovMat& P, int c0, int c1, PhiRows* T) {
  constexpr int n = kNumNavStates;
  const unsigned char* const gen = cols.general;
  const int ng = cols.n_general;
  const double* const phi = Phin.data();
  // T(:, c) = sum over k of Phi_n(:, k) P(k, c): two columns of P at a time, so that each column
  // of Phi_n is loaded once for both.
  int c = c0;
  for (; c + 1 < c1; c += 2) {
    const double* pc = P.data() + c * kNumStates;
    nav_cols_pair<n>(phi, pc, pc + kNumStates, 1, gen, ng, T->data() + c * n,
                     T->data() + (c + 1) * n);
  }
  if (c < c1) nav_col(phi, P.data() + c * kNumStates, 1, gen, ng, T->data() + c * n);
  for (int j = 0; j < cols.n_unit; ++j) {  // unit columns e_kind[k], after the general ones
    const int k = cols.unit[j], r = cols.kind[k];
    const double* pk = P.data() + k;  // row k of P
    for (int cc = c0; cc < c1; ++cc) (*T)(r, cc) += pk[cc * kNumStates];
  }
}

void CalibrationFilter::propagate_write_back(const PhiRows& Phin, const PhiColumns& cols,
                                             const PhiRows& T, CovMat* Pp) {
  constexpr int n = kNumNavStates;
  CovMat& P = *Pp;
  const unsigned char* const gen = cols.general;
  const int ng = cols.n_general;
  // P_nn = Phi_n P Phi_n^T = T Phi_n^T, symmetric: column q = sum over k of T(:, k) Phi_n(q, k),
  // rows 0..q (0..q+1 for the first column of a pair), in column pairs (0, 1) .. (6, 7) and 8;
  // then the unit columns (e_q adds column k of T); rows 0..q written and mirrored.
  double v[n * n];  // column-major
  const double* const t = T.data();
  const double* const phi = Phin.data();
  nav_cols_pair<2>(t, phi, phi + 1, n, gen, ng, v, v + n);
  nav_cols_pair<4>(t, phi + 2, phi + 3, n, gen, ng, v + 2 * n, v + 3 * n);
  nav_cols_pair<6>(t, phi + 4, phi + 5, n, gen, ng, v + 4 * n, v + 5 * n);
  nav_cols_pair<8>(t, phi + 6, phi + 7, n, gen, ng, v + 6 * n, v + 7 * n);
  nav_col(t, phi + 8, n, gen, ng, v + 8 * n);
  for (int j = 0; j < cols.n_unit; ++j) {
    const int k = cols.unit[j], q = cols.kind[k];
    for (int r = 0; r <= q; ++r) v[q * n + r] += T(r, k);
  }
  for (int q = 0; q < n; ++q)
    for (int r = 0; r <= q; ++r) {
      P(r, q) = v[q * n + r];
      P(q, r) = v[q * n + r];
    }
  // P_nc = (Phi P)_nc (the cal rows of Phi are the identity's), P_cn its transpose, P_cc unchanged.
  for (int c = kCalBase; c < cols.n; ++c)
    for (int r = 0; r < n; ++r) {
      P(r, c) = T(r, c);
      P(c, r) = T(r, c);
    }
}

void CalibrationFilter::propagate_structured(const PhiA& A, const PhiB& B, CovMat* P) {
  PhiRows Phin;
  Phin.leftCols<kNumNavStates>() = A;
  Phin.rightCols<kNumCalStates>() = B;
  PhiColumns cols;
  phi_column_kinds(Phin, &cols);
  PhiRows T;
  for (int part = 0; part < kPropPieces; ++part)
    phi_rows_times_cov(Phin, cols, *P, part * kNumStates / kPropPieces,
                       (part + 1) * kNumStates / kPropPieces, &T);
  propagate_write_back(Phin, cols, T, P);
}

void CalibrationFilter::propagate_dense(const PhiA& A, const PhiB& B, CovMat* P) {
  CovMat Phi = CovMat::Identity();
  Phi.block<kNumNavStates, kNumNavStates>(0, 0) = A;
  Phi.block<kNumNavStates, kNumCalStates>(0, kCalBase) = B;
  const CovMat T = Phi * (*P);
  P->noalias() = T * Phi.transpose();
}

bool CalibrationFilter::joseph_scalar_update(CovMat* Pp, StateVec* x,
                                             const MatRC<1, kNumStates>& h, const int* cols,
                                             int ncols, double z, double r, double gate_sigma,
                                             double* nis, double* nu_norm, int n_states) {
  CovMat& P = *Pp;
  StateVec a = StateVec::Zero();  // P h^T
  double hx = 0.0;
  for (int j = 0; j < ncols; ++j) {
    const int c = cols[j];
    const double hc = h(0, c);
    for (int i = 0; i < n_states; ++i) a(i) += P(i, c) * hc;
    hx += hc * (*x)(c);
  }
  double s = r;
  for (int j = 0; j < ncols; ++j) s += h(0, cols[j]) * a(cols[j]);
  if (!(s > 0.0) || !std::isfinite(s)) return false;
  const double nu = z - hx;
  if (nu_norm != nullptr) *nu_norm = nu / std::sqrt(s);
  if (nu * nu > gate_sigma * gate_sigma * s) return false;
  StateVec k = StateVec::Zero(), sk = StateVec::Zero();
  for (int i = 0; i < n_states; ++i) {
    k(i) = a(i) / s;
    sk(i) = s * k(i);
  }
  // Joseph form (I - k h) P (I - k h)^T + r k k^T, expanded with hP = a^T (P symmetric):
  //   P - k a^T - a k^T + s k k^T      (valid for any gain k; symmetric: upper half, mirrored)
  // Upper half column by column (contiguous), then mirrored.
  for (int j = 0; j < n_states; ++j) {
    double* pj = P.data() + j * kNumStates;
    const double aj = a(j), kj = k(j);
    for (int i = 0; i <= j; ++i) {
      double v = pj[i] - k(i) * aj;
      v -= a(i) * kj;
      v += sk(i) * kj;
      pj[i] = v;
    }
  }
  for (int j = 0; j < n_states; ++j)
    for (int i = 0; i < j; ++i) P(j, i) = P(i, j);
  for (int i = 0; i < n_states; ++i) (*x)(i) += k(i) * nu;
  if (nis != nullptr) *nis += nu * nu / s;
  return true;
}

void CalibrationFilter::add_process_noise(double Tf) {
  const double qg = cfg_.gyro_arw_rad_per_sqrt_s * cfg_.gyro_arw_rad_per_sqrt_s * Tf;
  const double qa = cfg_.accel_vrw_mps_per_sqrt_s * cfg_.accel_vrw_mps_per_sqrt_s * Tf;
  for (int i = 0; i < 3; ++i) {
    P_(kPhiE + i, kPhiE + i) += qg;
    P_(kDvE + i, kDvE + i) += qa;
  }
  // The velocity noise integrated over the epoch also moves the position (white acceleration noise
  // through the double integrator): cov(p, v) = q T^2 / 2, var(p) = q T^3 / 3 per axis, in the
  // position states' units (rad of latitude/longitude, m of height); why: docs/calibration-model.md
  // section 5 (process noise).
  {
    const int vi[3] = {kDvN, kDvE, kDvU};  // (lat <- north, lon <- east, h <- up)
    const double qpv = qa * Tf / 2.0, qpp = qa * Tf * Tf / 3.0;
    for (int i = 0; i < 3; ++i) {
      const int p = kDLat + i;
      const double k = pos_per_m_[i];
      P_(p, p) += qpp * k * k;
      P_(p, vi[i]) += qpv * k;
      P_(vi[i], p) += qpv * k;
    }
  }
  P_.block<3, 3>(kDvE, kDvE) += Q2_lat_;
  const double qbg = cfg_.gyro_bias_rw_radps_per_sqrt_s * cfg_.gyro_bias_rw_radps_per_sqrt_s * Tf;
  const double qba = cfg_.accel_bias_rw_mps2_per_sqrt_s * cfg_.accel_bias_rw_mps2_per_sqrt_s * Tf;
  for (int i = 0; i < 3; ++i) {
    P_(kGbx + i, kGbx + i) += qbg;
    P_(kAbx + i, kAbx + i) += qba;
  }
}

bool CalibrationFilter::covariance_ok() const {
  if (!x_.allFinite()) return false;
  for (int s = 0; s < n_; ++s) {
    const double v = P_(s, s);
    if (!std::isfinite(v)) return false;
    if (active_[s] && !(v > 0.0)) return false;
  }
  // The rows and columns of the states not in use stay zero.
  return P_.topLeftCorner(n_, n_).allFinite();
}

void CalibrationFilter::apply_floors_and_clamps() {
  for (int s = 0; s < n_; ++s) {
    if (!active_[s]) continue;
    const double v = P_(s, s);
    if (v < floor_var_[s]) {
      P_(s, s) = floor_var_[s];
      ++diag_.floors_applied;
    } else if (v > ceil_var_[s]) {
      const double c = std::sqrt(ceil_var_[s] / v);
      P_.row(s) *= c;
      P_.col(s) *= c;
      ++diag_.clamps_applied;
    }
  }
}

void CalibrationFilter::piece_propagate(int part) {
  if (part == 0) {
    // State prediction: after the last feedback the nav residual is zero, the retained calibration
    // residuals x_c make the nav error B x_c over the epoch (A x_n kept for generality).
    x_.head<kNumNavStates>() = Phin_lat_.leftCols<kNumNavStates>() * x_.head<kNumNavStates>() +
                               Phin_lat_.rightCols<kNumCalStates>() * x_.tail<kNumCalStates>();
    if (cfg_.dense_propagation) {
      const PhiA A = Phin_lat_.leftCols<kNumNavStates>();
      const PhiB B = Phin_lat_.rightCols<kNumCalStates>();
      propagate_dense(A, B, &P_);
      return;
    }
    phi_column_kinds(Phin_lat_, &cols_, n_);
  }
  if (cfg_.dense_propagation) return;
  phi_rows_times_cov(Phin_lat_, cols_, P_, part * n_ / kPropPieces, (part + 1) * n_ / kPropPieces, &T_);
}

void CalibrationFilter::piece_write_back() {
  if (!cfg_.dense_propagation) propagate_write_back(Phin_lat_, cols_, T_, &P_);
  add_process_noise(T_lat_s_);
  // Symmetrise the nav block (the process noise is added symmetrically up to rounding).
  for (int j = 0; j < kNumNavStates; ++j)
    for (int i = 0; i < j; ++i) {
      const double v = 0.5 * (P_(i, j) + P_(j, i));
      P_(i, j) = v;
      P_(j, i) = v;
    }
}

void CalibrationFilter::piece_update_row(int i, bool last) {
  const double r = i < 3 ? cfg_.vel_meas_sigma_mps : cfg_.pos_meas_sigma_m;
  if (i == (cfg_.use_velocity_measurement ? 0 : 3)) {  // first row of the epoch (0-2 velocity)
    upd_nis_ = 0.0;
    upd_any_gated_ = false;
    for (int j = 0; j < i; ++j) diag_.last_nu_norm[j] = 0.0;
  }
  int cols[kNumStates];
  int n = 0;
  for (int c = 0; c < n_; ++c)
    if (H_(i, c) != 0.0 && active_[c]) cols[n++] = c;
  const MatRC<1, kNumStates> h = H_.row(i);
  if (joseph_scalar_update(&P_, &x_, h, cols, n, z_(i), r * r, cfg_.innovation_gate_sigma, &upd_nis_,
                           &diag_.last_nu_norm[i], n_))
    ++diag_.updates;
  else {
    ++diag_.gated;
    upd_any_gated_ = true;
  }
  if (!last) return;
  diag_.last_nis = upd_nis_;
  gated_in_row_ = upd_any_gated_ ? gated_in_row_ + 1 : 0;
  if (cfg_.gated_epochs_divergence > 0 && gated_in_row_ >= cfg_.gated_epochs_divergence) {
    // Divergence: the innovations are persistently beyond what P allows. Re-open the nav block.
    for (int s = 0; s < kNumNavStates; ++s) {
      const double v = std::max(P_(s, s), sigma0_[s] * sigma0_[s]);
      P_.row(s).setZero();
      P_.col(s).setZero();
      P_(s, s) = v;
    }
    ++diag_.divergence_inflations;
    gated_in_row_ = 0;
  }
}

void CalibrationFilter::piece_check() {
  recovered_ = false;
  if (!covariance_ok()) {
    P_ = P_good_;
    x_.setZero();
    x_.tail<kNumCalStates>() = xc_good_;
    ++diag_.recoveries;
    if (++bad_in_row_ >= 3) {
      init_covariance();
      P_good_ = P_;
      ++diag_.covariance_resets;
      bad_in_row_ = 0;
    }
    recovered_ = true;
    return;
  }
  bad_in_row_ = 0;
  // Full symmetrisation (in place) and the lever-split projection.
  for (int j = 0; j < n_; ++j)
    for (int i = 0; i < j; ++i) {
      const double v = 0.5 * (P_(i, j) + P_(j, i));
      P_(i, j) = v;
      P_(j, i) = v;
    }
  if (cfg_.lever_split_unobservable) project_lever_split();
}

void CalibrationFilter::piece_snapshot() {
  if (recovered_) return;
  apply_floors_and_clamps();
  // The states in use (the rest of P_ stays zero, and so does P_good_'s since init()).
  for (int j = 0; j < n_; ++j)
    for (int i = 0; i < n_; ++i) P_good_(i, j) = P_(i, j);
  // Which calibration residuals are fed back now (the others stay in x_c; the nav error they made
  // since the epoch, B_acc x_c, stays in the nav and is predicted at the next epoch by B_lat x_c).
  for (int j = 0; j < kNumCalStates; ++j) {
    const int s = kCalBase + j;
    fed_c_[j] = active_[s] && (cfg_.feedback_sigma_ratio >= 1e3 || feedback_due(s));
  }
  if (relin_pending_) {
    // finish_isr feeds back the fed_c_ residuals; the others are dropped with their information.
    for (int j = 0; j < kNumCalStates; ++j)
      if (!fed_c_[j]) x_(kCalBase + j) = 0.0;
    init_covariance();
    for (int j = 0; j < n_; ++j)
      for (int i = 0; i < n_; ++i) P_good_(i, j) = P_(i, j);
    for (int s = kCalBase; s < kNumStates; ++s) fed_[s] = false;
    relin_pending_ = false;
    ++diag_.relinearisations;
  }
}

void CalibrationFilter::finish_isr() {
  fb_ = NavFeedback();
  if (recovered_) return;
  VecN<kNumCalStates> xc = x_.tail<kNumCalStates>();
  for (int j = 0; j < kNumCalStates; ++j)
    if (!fed_c_[j]) xc(j) = 0.0;
  // Carry the posterior nav error to the current cycle and hand it to the strapdown.
  const VecN<kNumNavStates> xn = x_.head<kNumNavStates>();
  const VecN<kNumNavStates> xn_now = A_acc_ * xn + B_acc_ * xc;
  fb_.phi_rad = xn_now.segment<3>(kPhiE);
  fb_.dv_mps = xn_now.segment<3>(kDvE);
  fb_.dlat_rad = xn_now(kDLat);
  fb_.dlon_rad = xn_now(kDLon);
  fb_.dh_m = xn_now(kDHgt);
  bool any = false;
  for (int i = 0; i < kNumImuParams; ++i) {
    const int s = state_of_imu_param(i);
    if (active_[s] && fed_c_[s - kCalBase] && x_(s) != 0.0) {
      imu_param_si(est_, i) += x_(s);
      any = true;
    }
  }
  for (int k = 0; k < kNumSizeParams; ++k) {
    const int s = kSizeBase + k;
    if (active_[s] && fed_c_[s - kCalBase] && x_(s) != 0.0) {
      size_est_(k) += x_(s);
      any = true;
    }
  }
  x_.head<kNumNavStates>().setZero();
  for (int j = 0; j < kNumCalStates; ++j)
    if (fed_c_[j]) x_(kCalBase + j) = 0.0;
  xc_good_ = x_.tail<kNumCalStates>();
  if (any) {
    // Keep S_g lower triangular (the upper entries are not states).
    est_.S_g(0, 1) = est_.S_g(0, 2) = est_.S_g(1, 2) = 0.0;
    make_compensation_matrices(est_, &m_);
    set_size_effect(size_est_, &m_);
  }
  fb_.params_changed = any;
  update_linearisation_point();
}

void CalibrationFilter::run_piece(int p) {
  const int first_row = cfg_.use_velocity_measurement ? 0 : 3;
  const int upd0 = kPropPieces + 1, n_rows = 6 - first_row;
  if (p < kPropPieces)
    piece_propagate(p);
  else if (p == kPropPieces)
    piece_write_back();
  else if (p < upd0 + n_rows)
    piece_update_row(first_row + (p - upd0), p == upd0 + n_rows - 1);
  else if (p == upd0 + n_rows)
    piece_check();
  else
    piece_snapshot();
}

bool CalibrationFilter::on_cycle_isr(const ErrorModelPoint& pt, const MeasurementPoint& mp,
                                     double T_s) {
  return isr_common(pt, &mp, nullptr, nullptr, T_s);
}

bool CalibrationFilter::on_cycle_isr_z(const ErrorModelPoint& pt, const MeasVec& z,
                                       const MeasMat& H, double T_s) {
  MeasurementPoint mp;  // unused, finite
  (void)mp;
  return isr_common(pt, nullptr, &z, &H, T_s);
}

bool CalibrationFilter::isr_common(const ErrorModelPoint& pt, const MeasurementPoint* mpp,
                                   const MeasVec* zp, const MeasMat* Hp, double T_s) {
  MeasurementPoint dummy;
  const MeasurementPoint& mp = mpp != nullptr ? *mpp : dummy;
  const bool finite = pt.C_b_n.allFinite() && pt.v_n_mps.allFinite() && std::isfinite(pt.lat_rad) &&
                      std::isfinite(pt.h_m) && pt.w_ib_b_radps.allFinite() &&
                      pt.wdot_ib_b_radps2.allFinite() && pt.f1_b_mps2.allFinite() &&
                      pt.f_b_mps2.allFinite() && mp.C_b_n.allFinite() && mp.v_n_mps.allFinite() &&
                      std::isfinite(mp.lat_rad) && std::isfinite(mp.lon_rad) &&
                      std::isfinite(mp.h_m) && mp.w_ib_b_radps.allFinite() && T_s > 0.0 &&
                      T_s < 1.0;
  if (!finite) {
    ++diag_.bad_inputs;
    return false;
  }
  NavRows F;
  nav_error_rows(pt, m_lin_, &F);
  if (cfg_.model == CalibModel::kPaperSize) {
    SizeRows Fs;
    size_effect_rows(pt, &Fs);
    F.block<kNumNavStates, kNumSizeParams>(0, kSizeBase) = Fs;
  }
  const PhiA Fnn = F.block<kNumNavStates, kNumNavStates>(0, 0);
  // B <- B + T (Fnn B + Fnc), over the calibration columns in use (the others stay zero), and
  // A <- A + T Fnn A, column by column (column j of a product needs column j of B or A only).
  // Fnn's longitude column is zero (no error dynamics depend on longitude; nav_error_rows leaves
  // it zero): skipped.
  const auto fnn_times = [&Fnn](const double* c, double* out) {
    for (int r = 0; r < kNumNavStates; ++r) {
      double s = Fnn(r, 0) * c[0];
      for (int k = 1; k < kNumNavStates; ++k)
        if (k != kDLon) s += Fnn(r, k) * c[k];
      out[r] = s;
    }
  };
  const int nc = n_ - kNumNavStates;
  for (int j = 0; j < nc; ++j) {
    double* b = B_acc_.data() + j * kNumNavStates;
    const double* fc = F.data() + (kCalBase + j) * kNumNavStates;
    double fb[kNumNavStates];
    fnn_times(b, fb);
    for (int r = 0; r < kNumNavStates; ++r) b[r] += T_s * (fb[r] + fc[r]);
  }
  for (int j = 0; j < kNumNavStates; ++j) {
    double* a = A_acc_.data() + j * kNumNavStates;
    double fa[kNumNavStates];
    fnn_times(a, fa);
    for (int r = 0; r < kNumNavStates; ++r) a[r] += T_s * fa[r];
  }
  T_acc_s_ += T_s;
  if (cfg_.second_order_corr_s > 0.0 && active_[kAkwx]) {
    // var(dw_i) from the gyro block of P: dw = Gg M_g(w) X_g.
    const MatRC<3, 9> Jg = m_.Gg * gyro_error_matrix(pt.w_ib_b_radps, true);
    const Mat3 Pw = Jg * P_.block<9, 9>(kGk11, kGk11) * Jg.transpose();
    Vec3 q;
    for (int i = 0; i < 3; ++i) q[i] = P_(kAkwx + i, kAkwx + i) * Pw(i, i);
    Q2_acc_ += (pt.C_b_n * q.asDiagonal() * pt.C_b_n.transpose()) * (cfg_.second_order_corr_s * T_s);
  }

  bool produced = false;
  const int done = n_pieces_ + 1;
  if (stage_ == done) {  // the update is done: feedback now, carried through this cycle's Phi
    finish_isr();
    stage_ = 0;
    produced = true;
  }
  if (++cycle_in_step_ >= cfg_.cycles_per_step) {
    cycle_in_step_ = 0;
    if (stage_ != 0) {  // previous epoch not finished: finish it now (bounded: <= n_pieces_ pieces)
      ++diag_.late_slices;
      while (stage_ != 0 && stage_ != done) run_piece(stage_++ - 1);
      finish_isr();
      stage_ = 0;
      produced = true;
    }
    Phin_lat_.leftCols<kNumNavStates>() = A_acc_;
    Phin_lat_.rightCols<kNumCalStates>() = B_acc_;
    T_lat_s_ = T_acc_s_;
    Q2_lat_ = Q2_acc_;
    Q2_acc_.setZero();
    A_acc_.setIdentity();
    B_acc_.setZero();
    T_acc_s_ = 0.0;
    if (mpp != nullptr) {
      measurement_residual(mp, site_, m_, &z_);  // z with the applied set (what the nav did)
      measurement_matrix(mp, m_lin_, &H_);         // H at the linearisation point
    } else {
      z_ = *zp;
      H_ = *Hp;
    }
    if (produced) {  // the feedback made in this cycle is applied to the nav after this call
      VecN<kNumNavStates> xf;
      xf << fb_.phi_rad, fb_.dv_mps, fb_.dlat_rad, fb_.dlon_rad, fb_.dh_m;
      z_ -= H_.block<6, kNumNavStates>(0, 0) * xf;
    }
    ++diag_.epochs;
    stage_ = 1;
    if (!cfg_.time_sliced) {
      for (int p = 0; p < n_pieces_; ++p) run_piece(p);
      finish_isr();
      stage_ = 0;
      produced = true;
    }
  }
  return produced;
}

bool CalibrationFilter::background_slice() {
  const int done = n_pieces_ + 1;
  for (int i = 0; i < per_pass_ && stage_ != 0 && stage_ != done; ++i) run_piece(stage_++ - 1);
  return stage_ != 0 && stage_ != done;
}

bool CalibrationFilter::cycle(const ErrorModelPoint& pt, const MeasurementPoint& mp, double T_s) {
  const bool produced = on_cycle_isr(pt, mp, T_s);
  background_slice();
  return produced;
}

}  // namespace calib
}  // namespace rins
