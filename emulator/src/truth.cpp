// Truth model: analytic gimbal motion on the rotating Earth, exact increments (see truth.h).
#include "emu/truth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/units.h"
#include "emu/sensors.h"

namespace rins::emu {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct AxisSeg {
  double t0, t1;
  double th0, r0, a;
};

// Angle/rate of a segment at t (hold segments never multiply by an infinite tau).
void seg_state(const AxisSeg& s, double t, double* th, double* r) {
  if (s.r0 == 0.0 && s.a == 0.0) {
    *th = s.th0;
    *r = 0.0;
    return;
  }
  const double tau = t - s.t0;
  *th = s.th0 + tau * (s.r0 + 0.5 * s.a * tau);
  *r = s.r0 + s.a * tau;
}

// Builds the piecewise-quadratic angle history of one axis from its moves (sorted by start).
std::vector<AxisSeg> axis_segments(const std::vector<Move>& moves, GimbalAxis axis) {
  std::vector<AxisSeg> out;
  double t = -kInf, th = 0.0;
  for (const Move& m : moves) {
    if (m.axis != axis || m.angle_rad == 0.0) continue;
    if (m.t_start_s > t) out.push_back({t, m.t_start_s, th, 0.0, 0.0});
    const double s = m.angle_rad > 0 ? 1.0 : -1.0;
    const double A = std::fabs(m.angle_rad), r = m.rate_radps, a = m.accel_radps2;
    const double t0 = m.t_start_s;
    if (A >= r * r / a) {
      const double ta = r / a, tc = (A - r * r / a) / r;
      out.push_back({t0, t0 + ta, th, 0.0, s * a});
      if (tc > 0.0) out.push_back({t0 + ta, t0 + ta + tc, th + s * 0.5 * r * r / a, s * r, 0.0});
      out.push_back({t0 + ta + tc, t0 + 2 * ta + tc, th + s * (A - 0.5 * r * r / a), s * r, -s * a});
      t = t0 + 2 * ta + tc;
    } else {
      const double rp = std::sqrt(A * a), ta = rp / a;
      out.push_back({t0, t0 + ta, th, 0.0, s * a});
      out.push_back({t0 + ta, t0 + 2 * ta, th + 0.5 * m.angle_rad, s * rp, -s * a});
      t = t0 + 2 * ta;
    }
    th = th + m.angle_rad;  // the parked angle is exactly the commanded sum
  }
  out.push_back({t, kInf, th, 0.0, 0.0});
  return out;
}

// Turntable (body-axis) segments: the angle of the move in progress from 0, the rotation of the
// completed moves before it in C_pre (moves in time order, not overlapping: one per stage).
struct BodySeg {
  double t0, t1;
  double th0, r0, a;
  int axis;  // 0..2
  Mat3 C_pre;
};

Mat3 axis_rot(int axis, double th) {
  const double c = std::cos(th), s = std::sin(th);
  Mat3 R;
  if (axis == 0) R << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  else if (axis == 1) R << c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c;
  else R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return R;
}

std::vector<BodySeg> body_segments(const std::vector<Move>& moves) {
  std::vector<BodySeg> out;
  double t = -kInf;
  Mat3 C = Mat3::Identity();
  for (const Move& m : moves) {
    if (!is_body_axis(m.axis) || m.angle_rad == 0.0) continue;
    const int ax = static_cast<int>(m.axis) - static_cast<int>(GimbalAxis::kBodyX);
    if (m.t_start_s > t) out.push_back({t, m.t_start_s, 0.0, 0.0, 0.0, ax, C});
    Move one = m;
    one.axis = GimbalAxis::kOuter;
    const std::vector<AxisSeg> sg = axis_segments({one}, GimbalAxis::kOuter);
    for (std::size_t k = 1; k + 1 < sg.size(); ++k) out.push_back({sg[k].t0, sg[k].t1, sg[k].th0, sg[k].r0, sg[k].a, ax, C});
    t = sg.back().t0;
    C = C * axis_rot(ax, m.angle_rad);
  }
  out.push_back({t, kInf, 0.0, 0.0, 0.0, 2, C});
  return out;
}

double move_end(double t0, double angle, double r, double a) {
  const double A = std::fabs(angle);
  if (A == 0.0) return t0;
  if (A >= r * r / a) return t0 + A / r + r / a;
  return t0 + 2.0 * std::sqrt(A / a);
}

inline Vec3 rzT_axis(int outer_axis, double ci, double si) {
  // Rz(-theta_i) * a_o for a_o = base x or base y (the outer axis seen in the body frame).
  return outer_axis == 0 ? Vec3(ci, -si, 0.0) : Vec3(si, ci, 0.0);
}

inline Mat3 cbn_from(int outer_axis, double co, double so, double ci, double si) {
  Mat3 Rz;
  Rz << ci, -si, 0.0, si, ci, 0.0, 0.0, 0.0, 1.0;
  Mat3 Ro;
  if (outer_axis == 0) Ro << 1.0, 0.0, 0.0, 0.0, co, -so, 0.0, so, co;
  else Ro << co, 0.0, so, 0.0, 1.0, 0.0, -so, 0.0, co;
  return Ro * Rz;  // C_b_t = R_outer(theta_o) * Rz(theta_i)
}

// Sum of sines with its first two derivatives.
void sines(const std::vector<MotionSine>& v, double t, double* x, double* xd, double* xdd) {
  *x = *xd = *xdd = 0.0;
  for (const MotionSine& c : v) {
    const double a = c.w * t + c.ph, s = std::sin(a), co = std::cos(a);
    *x += c.amp * s;
    *xd += c.amp * c.w * co;
    *xdd -= c.amp * c.w * c.w * s;
  }
}

// A first-order Gauss-Markov spectrum (sigma, tau) cut off at bw_hz as K sines: frequencies from the
// (truncated Lorentzian) spectrum shape, random phases, equal power; variance sigma^2 times the
// fraction of the spectrum below the cut-off.
void add_gm_sines(Rng* rng, double sigma, double tau_s, double bw_hz, std::vector<MotionSine>* out) {
  if (!(sigma > 0.0)) return;
  const double wmax = 2.0 * units::kPi * bw_hz, frac_angle = std::atan(wmax * tau_s);
  const double frac = frac_angle / (0.5 * units::kPi);
  const double amp = sigma * std::sqrt(2.0 * frac / kBaseMotionComponents);
  for (int k = 0; k < kBaseMotionComponents; ++k) {
    const double w = std::tan(rng->uniform() * frac_angle) / tau_s;
    out->push_back({amp, w, 2.0 * units::kPi * rng->uniform()});
  }
}

inline Mat3 rot_x(double a) {
  Mat3 R;
  R << 1.0, 0.0, 0.0, 0.0, std::cos(a), -std::sin(a), 0.0, std::sin(a), std::cos(a);
  return R;
}
inline Mat3 rot_y(double a) {
  Mat3 R;
  R << std::cos(a), 0.0, std::sin(a), 0.0, 1.0, 0.0, -std::sin(a), 0.0, std::cos(a);
  return R;
}
inline Mat3 rot_z(double a) {
  Mat3 R;
  R << std::cos(a), -std::sin(a), 0.0, std::sin(a), std::cos(a), 0.0, 0.0, 0.0, 1.0;
  return R;
}

}  // namespace

void TruthModel::base_state(double t, BaseState* b) const {
  double a[3], ad[3], add[3];
  for (int k = 0; k < 3; ++k) sines(ang_[k], t, &a[k], &ad[k], &add[k]);
  for (int k = 0; k < 3; ++k) sines(lin_[k], t, &b->p_n(k), &b->v_n(k), &b->a_n(k));
  // S = Rz(a_z) Rx(a_x) Ry(a_y); S^T dS/dt = [w]x with w = a_z' Ry^T Rx^T e_z + a_x' Ry^T e_x + a_y' e_y.
  const Mat3 Rx = rot_x(a[0]), Ry = rot_y(a[1]), Rz = rot_z(a[2]);
  b->S = Rz * Rx * Ry;
  const Vec3 ex = Vec3::UnitX(), ey = Vec3::UnitY(), ez = Vec3::UnitZ();
  const Vec3 u = Ry.transpose() * (Rx.transpose() * ez);
  const Vec3 v = Ry.transpose() * ex;
  b->w_t = ad[2] * u + ad[0] * v + ad[1] * ey;
  // d(Ry^T Rx^T)/dt = -a_y' [e_y]x Ry^T Rx^T - a_x' Ry^T [e_x]x Rx^T;  d(Ry^T)/dt = -a_y' [e_y]x Ry^T.
  const Vec3 du = -ad[1] * ey.cross(u) - ad[0] * (Ry.transpose() * ex.cross(Rx.transpose() * ez));
  const Vec3 dv = -ad[1] * ey.cross(v);
  b->wdot_t = add[2] * u + ad[2] * du + add[0] * v + ad[0] * dv + add[1] * ey;
}

double TruthModel::normal_gravity(double lat_rad, double h_m) {
  const double a = 6378137.0, f = 1.0 / 298.257223563, m = 0.00344978650684;
  const double s2 = std::sin(lat_rad) * std::sin(lat_rad);
  const double g0 = 9.7803253359 * (1.0 + 0.00193185265241 * s2) / std::sqrt(1.0 - 0.00669437999013 * s2);
  return g0 * (1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * h_m + 3.0 * h_m * h_m / (a * a));
}

TruthModel::TruthModel(const Scenario& s, MotionSource source) : scn_(s), source_(source) {
  const double L = s.site.lat_deg * units::kDeg_rad;
  omega_ie_n_ = Vec3(0.0, kEarthRate_radps * std::cos(L), kEarthRate_radps * std::sin(L));
  g_mps2_ = normal_gravity(L, s.site.height_m);
  l_outer_b_ = s.truth.lever_outer_m;
  r_b_ = s.truth.lever_outer_m + s.truth.lever_inner_m;
  for (int i = 0; i < 3; ++i) d_b_[i] = s.imu.accel_offset_m[i];
  have_offsets_ = s.imu.any();
  outer_axis_ = s.board.outer_axis;
  {
    const double h = s.board.base_heading_deg * units::kDeg_rad, p = s.board.base_pitch_deg * units::kDeg_rad,
                 r = s.board.base_roll_deg * units::kDeg_rad;
    Mat3 Rzm, Rxm, Rym;
    Rzm << std::cos(-h), -std::sin(-h), 0.0, std::sin(-h), std::cos(-h), 0.0, 0.0, 0.0, 1.0;
    Rxm << 1.0, 0.0, 0.0, 0.0, std::cos(p), -std::sin(p), 0.0, std::sin(p), std::cos(p);
    Rym << std::cos(r), 0.0, std::sin(r), 0.0, 1.0, 0.0, -std::sin(r), 0.0, std::cos(r);
    C_t_n_ = Rzm * Rxm * Rym;  // docs/conventions.md: C = Rz(-psi) Rx(theta) Ry(gamma)
    base_level_ = h == 0.0 && p == 0.0 && r == 0.0;
  }
  accel_radps2_ = s.path.accel_dps2 * units::kDeg_rad;
  const BaseMotion& bm = s.base_motion;
  moving_base_ = bm.active();
  if (moving_base_) {
    for (int k = 0; k < 3; ++k) {
      if (bm.sway_amplitude_deg[k] > 0.0)
        ang_[k].push_back({bm.sway_amplitude_deg[k] * units::kDeg_rad, 2.0 * units::kPi / bm.sway_period_s[k],
                           bm.sway_phase_deg[k] * units::kDeg_rad});
      if (bm.vibration_amplitude_m[k] > 0.0)
        lin_[k].push_back({bm.vibration_amplitude_m[k], 2.0 * units::kPi / bm.vibration_period_s[k],
                           bm.vibration_phase_deg[k] * units::kDeg_rad});
    }
    Rng rng(s.seed, 0xBA5Eull);  // its own stream: the sensor noise streams are unchanged
    for (int k = 0; k < 3; ++k)
      add_gm_sines(&rng, bm.random_angle_sigma_deg * units::kDeg_rad, bm.random_angle_tau_s, bm.random_bandwidth_hz,
                   &ang_[k]);
    for (int k = 0; k < 3; ++k)
      add_gm_sines(&rng, bm.random_displacement_sigma_m, bm.random_displacement_tau_s, bm.random_bandwidth_hz, &lin_[k]);
  }
  if (source == MotionSource::kScenarioPath) {
    const double rate = s.path.rate_dps * units::kDeg_rad;
    for (std::size_t k = 0; k < s.path.stages.size(); ++k) {
      Move m;
      m.axis = s.path.stages[k].axis;
      m.angle_rad = s.path.stages[k].angle_rad;
      m.rate_radps = rate;
      m.accel_radps2 = accel_radps2_;
      m.t_start_s = s.path_start_s() + s.path.initial_static_s + static_cast<double>(k) * s.path.stage_period_s;
      m.t_end_s = move_end(m.t_start_s, m.angle_rad, rate, accel_radps2_);
      moves_.push_back(m);
    }
  }
  rebuild_pieces();
}

bool TruthModel::axis_busy(GimbalAxis axis, double t_s) const {
  for (const Move& m : moves_)
    if (m.axis == axis && m.t_end_s > t_s) return true;
  return false;
}

double TruthModel::command_move(GimbalAxis axis, double angle_rad, double rate_radps, double t_start_s) {
  if (!std::isfinite(angle_rad) || !std::isfinite(rate_radps) || !std::isfinite(t_start_s) ||
      std::fabs(rate_radps) <= 0.0)
    throw std::invalid_argument("command_move: angle, rate and start must be finite and rate non-zero");
  if (t_start_s < commit_s_)
    throw std::logic_error("command_move: start time lies before the already generated time");
  if (is_body_axis(axis)) throw std::invalid_argument("command_move: the gimbal has outer and inner axes only");
  double start = t_start_s;
  for (const Move& m : moves_)
    if (m.axis == axis) start = std::max(start, m.t_end_s);
  Move m;
  m.axis = axis;
  m.angle_rad = angle_rad;
  m.rate_radps = std::fabs(rate_radps);
  m.accel_radps2 = accel_radps2_;
  m.t_start_s = start;
  m.t_end_s = move_end(start, angle_rad, m.rate_radps, m.accel_radps2);
  moves_.push_back(m);
  std::stable_sort(moves_.begin(), moves_.end(),
                   [](const Move& a, const Move& b) { return a.t_start_s < b.t_start_s; });
  rebuild_pieces();
  return m.t_end_s;
}

void TruthModel::rebuild_pieces() {
  const std::vector<AxisSeg> so = axis_segments(moves_, GimbalAxis::kOuter);
  const std::vector<AxisSeg> si = axis_segments(moves_, GimbalAxis::kInner);
  const std::vector<BodySeg> sb = body_segments(moves_);
  std::vector<double> b;
  for (const AxisSeg& s : so) b.push_back(s.t0);
  for (const AxisSeg& s : si) b.push_back(s.t0);
  for (const BodySeg& s : sb) b.push_back(s.t0);
  std::sort(b.begin(), b.end());
  b.erase(std::unique(b.begin(), b.end()), b.end());
  pieces_.clear();
  std::size_t jo = 0, ji = 0, jb = 0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    const double t0 = b[k], t1 = k + 1 < b.size() ? b[k + 1] : kInf;
    while (jo + 1 < so.size() && so[jo + 1].t0 <= t0) ++jo;
    while (ji + 1 < si.size() && si[ji + 1].t0 <= t0) ++ji;
    while (jb + 1 < sb.size() && sb[jb + 1].t0 <= t0) ++jb;
    Piece p{};
    p.t0 = t0;
    p.t1 = t1;
    seg_state(so[jo], t0, &p.o0, &p.ro);
    p.ao = so[jo].a;
    seg_state(si[ji], t0, &p.i0, &p.ri);
    p.ai = si[ji].a;
    if (so[jo].r0 == 0.0 && so[jo].a == 0.0) p.o0 = so[jo].th0;  // exact parked angle
    if (si[ji].r0 == 0.0 && si[ji].a == 0.0) p.i0 = si[ji].th0;
    {
      const AxisSeg bs{sb[jb].t0, sb[jb].t1, sb[jb].th0, sb[jb].r0, sb[jb].a};
      seg_state(bs, t0, &p.b0, &p.rb);
      p.ab = bs.a;
      if (bs.r0 == 0.0 && bs.a == 0.0) p.b0 = bs.th0;
      p.bax = sb[jb].axis;
      p.C_pre = sb[jb].C_pre;
      p.body = p.rb != 0.0 || p.ab != 0.0 || p.b0 != 0.0 || !(p.C_pre == Mat3::Identity());
    }
    p.moving = p.ro != 0.0 || p.ao != 0.0 || p.ri != 0.0 || p.ai != 0.0 || p.rb != 0.0 || p.ab != 0.0;
    if (!p.moving) {
      Vec3 w, f;
      eval(p, t0, &w, &f);
      p.w_static = w;
      p.f_static = f;
      p.f2_static = f.cwiseProduct(f);
    }
    pieces_.push_back(p);
  }
  hint_ = 0;
}

const TruthModel::Piece& TruthModel::find_piece(double t) const {
  const std::size_t n = pieces_.size();
  std::size_t h = hint_ < n ? hint_ : 0;
  if (pieces_[h].t0 <= t && t < pieces_[h].t1) return pieces_[h];
  if (h + 1 < n && pieces_[h + 1].t0 <= t && t < pieces_[h + 1].t1) {
    hint_ = h + 1;
    return pieces_[h + 1];
  }
  // Binary search: last piece with t0 <= t (pieces_[0].t0 = -inf).
  std::size_t lo = 0, hi = n;
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    if (pieces_[mid].t0 <= t) lo = mid;
    else hi = mid;
  }
  hint_ = lo;
  return pieces_[lo];
}

void TruthModel::eval(const Piece& p, double t, Vec3* w, Vec3* f, Vec3* f_acc) const {
  double tho = p.o0, thi = p.i0, ro = 0.0, ri = 0.0;
  if (p.moving) {
    const double tau = t - p.t0;
    tho = p.o0 + tau * (p.ro + 0.5 * p.ao * tau);
    thi = p.i0 + tau * (p.ri + 0.5 * p.ai * tau);
    ro = p.ro + p.ao * tau;
    ri = p.ri + p.ai * tau;
  }
  const double co = std::cos(tho), so = std::sin(tho), ci = std::cos(thi), si = std::sin(thi);
  if (p.body) {  // three-axis turntable: the gimbal turns frame m, the body turns in m
    double rb = 0.0, ab = 0.0;
    const Mat3 Cbm = body_C(p, t, &rb, &ab);
    const Mat3 Cbn = C_t_n_ * cbn_from(outer_axis_, co, so, ci, si) * Cbm;
    const Vec3 wie_b = Cbn.transpose() * omega_ie_n_;
    const Vec3 g_b = g_mps2_ * Cbn.row(2).transpose();
    if (!p.moving && !moving_base_) {
      *w = wie_b;
      *f = g_b;
      if (f_acc != nullptr) *f_acc = g_b;
      return;
    }
    const Vec3 ao_m = rzT_axis(outer_axis_, ci, si);
    const Vec3 u = ao_m * ro;
    const Vec3 wtm = Cbm.transpose() * (u + Vec3(0.0, 0.0, ri));   // gimbal rate, body frame
    const Vec3 wdm = Cbm.transpose() * (ao_m * p.ao - ri * Vec3(-u.y(), u.x(), 0.0) + Vec3(0.0, 0.0, p.ai));
    const Vec3 e = Vec3::Unit(p.bax);
    const Vec3 wtb = wtm + e * rb;
    const Vec3 wdot = wdm - (e * rb).cross(wtm) + e * ab;
    if (moving_base_) {
      eval_moving_base(t, Mat3(cbn_from(outer_axis_, co, so, ci, si) * Cbm), wtb, wdot, w, f, f_acc);
      return;
    }
    const Vec3 vrel = wtb.cross(r_b_);
    *w = wie_b + wtb;
    *f = g_b + wdot.cross(r_b_) + wtb.cross(vrel) + 2.0 * wie_b.cross(vrel);
    accel_point_forces(wtb, wdot, wie_b, *f, f_acc);
    return;
  }
  const Mat3 Cbn = base_level_ ? cbn_from(outer_axis_, co, so, ci, si) : Mat3(C_t_n_ * cbn_from(outer_axis_, co, so, ci, si));
  const Vec3 wie_b = Cbn.transpose() * omega_ie_n_;
  const Vec3 g_b = g_mps2_ * Cbn.row(2).transpose();
  if (!p.moving && !moving_base_) {
    *w = wie_b;
    *f = g_b;
    if (f_acc != nullptr) *f_acc = g_b;
    return;
  }
  const Vec3 ao_b = rzT_axis(outer_axis_, ci, si);  // outer axis in body
  const Vec3 u = ao_b * ro;
  const Vec3 wtb = u + Vec3(0.0, 0.0, ri);
  const Vec3 wdot = ao_b * p.ao - ri * Vec3(-u.y(), u.x(), 0.0) + Vec3(0.0, 0.0, p.ai);
  if (moving_base_) {
    eval_moving_base(t, cbn_from(outer_axis_, co, so, ci, si), wtb, wdot, w, f, f_acc);
    return;
  }
  const Vec3 vrel = wtb.cross(r_b_);
  *w = wie_b + wtb;
  *f = g_b + wdot.cross(r_b_) + wtb.cross(vrel) + 2.0 * wie_b.cross(vrel);
  accel_point_forces(wtb, wdot, wie_b, *f, f_acc);
}

// Component i of the specific force at accelerometer i's point r + d_i: the force at r plus the same
// rate terms for d_i (linear in the point). w_rel, wdot_rel: the body rate relative to the navigation
// frame and its derivative; wie_b: the earth rate in body.
void TruthModel::accel_point_forces(const Vec3& w_rel, const Vec3& wdot_rel, const Vec3& wie_b, const Vec3& f,
                                    Vec3* f_acc) const {
  if (f_acc == nullptr) return;
  *f_acc = f;
  for (int i = 0; i < 3; ++i) {
    const Vec3 vd = w_rel.cross(d_b_[i]);
    (*f_acc)[i] += (wdot_rel.cross(d_b_[i]) + w_rel.cross(vd) + 2.0 * wie_b.cross(vd))[i];
  }
}

// Rate and specific force with the base motion; Cbt body -> (swaying) base, wtb / wdot the body's
// rate and its derivative relative to the base (body frame).
void TruthModel::eval_moving_base(double t, const Mat3& Cbt, const Vec3& wtb, const Vec3& wdot, Vec3* w,
                                  Vec3* f, Vec3* f_acc) const {
  BaseState bs;
  base_state(t, &bs);
  const Mat3 Cbn_m = C_t_n_ * bs.S * Cbt;
  const Vec3 ws_b = Cbt.transpose() * bs.w_t;
  const Vec3 wnb = ws_b + wtb;
  const Vec3 wdot_nb = Cbt.transpose() * bs.wdot_t - wtb.cross(ws_b) + wdot;
  const Vec3 wie_bm = Cbn_m.transpose() * omega_ie_n_;
  const Vec3 fn = Vec3(0.0, 0.0, g_mps2_) + bs.a_n + 2.0 * omega_ie_n_.cross(bs.v_n);
  const Vec3 vrel = wnb.cross(r_b_);
  *w = wie_bm + wnb;
  *f = Cbn_m.transpose() * fn + wdot_nb.cross(r_b_) + wnb.cross(vrel) + 2.0 * wie_bm.cross(vrel);
  accel_point_forces(wnb, wdot_nb, wie_bm, *f, f_acc);
}

void TruthModel::eval_state(const Piece& p, double t, TruthState* st) const {
  double tho = p.o0, thi = p.i0, ro = 0.0, ri = 0.0;
  if (p.moving) {
    const double tau = t - p.t0;
    tho = p.o0 + tau * (p.ro + 0.5 * p.ao * tau);
    thi = p.i0 + tau * (p.ri + 0.5 * p.ai * tau);
    ro = p.ro + p.ao * tau;
    ri = p.ri + p.ai * tau;
  }
  st->t_s = t;
  st->outer = AxisState{tho, ro, p.ao};
  st->inner = AxisState{thi, ri, p.ai};
  const double co = std::cos(tho), so = std::sin(tho), ci = std::cos(thi), si = std::sin(thi);
  double rb = 0.0, ab = 0.0;
  const Mat3 Cbm = p.body ? body_C(p, t, &rb, &ab) : Mat3(Mat3::Identity());
  st->C_b_n = C_t_n_ * cbn_from(outer_axis_, co, so, ci, si) * Cbm;
  Vec3 w, f;
  eval(p, t, &w, &f);
  st->omega_ib_b_radps = w;
  st->f_b_mps2 = f;
  const Vec3 ao_b = rzT_axis(outer_axis_, ci, si);
  st->omega_tb_b_radps = Cbm.transpose() * (ao_b * ro + Vec3(0.0, 0.0, ri)) + Vec3::Unit(p.bax) * rb;
  if (moving_base_) {
    BaseState bs;
    base_state(t, &bs);
    const Mat3 Cbt = cbn_from(outer_axis_, co, so, ci, si) * Cbm;
    st->C_b_n = C_t_n_ * bs.S * Cbt;
    const Vec3 wnb = Cbt.transpose() * bs.w_t + st->omega_tb_b_radps;
    st->imu_offset_n_m = bs.p_n + st->C_b_n * l_outer_b_;
    st->imu_velocity_n_mps = bs.v_n + st->C_b_n * wnb.cross(l_outer_b_);
    return;
  }
  st->imu_offset_n_m = st->C_b_n * l_outer_b_;
  st->imu_velocity_n_mps = st->C_b_n * st->omega_tb_b_radps.cross(l_outer_b_);
}

void TruthModel::add_gl(const Piece& p, double a, double len, Increment* inc) const {
  // 3-point Gauss-Legendre on [a, a + len].
  static const double kX = 0.7745966692414833770;  // sqrt(3/5)
  const double h = 0.5 * len;
  const double nodes[3] = {a + h * (1.0 - kX), a + h, a + h * (1.0 + kX)};
  const double wts[3] = {h * (5.0 / 9.0), h * (8.0 / 9.0), h * (5.0 / 9.0)};
  for (int k = 0; k < 3; ++k) {
    Vec3 w, f, fc;
    if (have_offsets_) eval(p, nodes[k], &w, &fc, &f);  // f at the per-accelerometer points
    else eval(p, nodes[k], &w, &f);
    inc->dtheta_rad += wts[k] * w;
    inc->dv_mps += wts[k] * f;
    inc->f2_m2ps3 += wts[k] * f.cwiseProduct(f);
  }
}

Increment TruthModel::interval_len(double a_s, double len_s) const {
  Increment inc;
  if (!(len_s > 0.0)) return inc;
  const Piece* p = &find_piece(a_s);
  std::size_t idx = static_cast<std::size_t>(p - pieces_.data());
  double cur = a_s, rem = len_s;
  for (std::size_t guard = 0; guard <= pieces_.size() && rem > 0.0; ++guard) {
    const double avail = p->t1 - cur;
    const double seg = avail >= rem ? rem : avail;  // the last part uses the exact remainder
    if (seg > 0.0) {
      if (!p->moving && !moving_base_) {
        inc.dtheta_rad += seg * p->w_static;
        inc.dv_mps += seg * p->f_static;
        inc.f2_m2ps3 += seg * p->f2_static;
      } else {
        add_gl(*p, cur, seg, &inc);
      }
    }
    if (avail >= rem) break;
    rem -= seg;
    cur = p->t1;
    if (++idx >= pieces_.size()) break;
    p = &pieces_[idx];
  }
  return inc;
}

Increment TruthModel::interval(double a_s, double b_s) const { return interval_len(a_s, b_s - a_s); }

TruthState TruthModel::state(double t_s) const {
  TruthState st;
  eval_state(find_piece(t_s), t_s, &st);
  return st;
}

Mat3 TruthModel::C_b_n(double t_s) const {
  double o, i;
  gimbal_angles(t_s, &o, &i);
  const Mat3 Cg = cbn_from(outer_axis_, std::cos(o), std::sin(o), std::cos(i), std::sin(i));
  const Piece& p = find_piece(t_s);
  double rb, ab;
  if (moving_base_) {
    BaseState bs;
    base_state(t_s, &bs);
    return C_t_n_ * bs.S * (p.body ? Mat3(Cg * body_C(p, t_s, &rb, &ab)) : Cg);
  }
  const Mat3 Cbn = C_t_n_ * Cg;
  if (!p.body) return Cbn;
  return Cbn * body_C(p, t_s, &rb, &ab);
}

Mat3 TruthModel::body_C(const Piece& p, double t, double* rb, double* ab) const {
  double th = p.b0;
  *rb = 0.0;
  *ab = p.ab;
  if (p.rb != 0.0 || p.ab != 0.0) {
    const double tau = t - p.t0;
    th = p.b0 + tau * (p.rb + 0.5 * p.ab * tau);
    *rb = p.rb + p.ab * tau;
  }
  return th == 0.0 ? p.C_pre : Mat3(p.C_pre * axis_rot(p.bax, th));
}

void TruthModel::gimbal_angles(double t_s, double* outer_rad, double* inner_rad) const {
  const Piece& p = find_piece(t_s);
  if (!p.moving) {
    *outer_rad = p.o0;
    *inner_rad = p.i0;
    return;
  }
  const double tau = t_s - p.t0;
  *outer_rad = p.o0 + tau * (p.ro + 0.5 * p.ao * tau);
  *inner_rad = p.i0 + tau * (p.ri + 0.5 * p.ai * tau);
}

Vec3 TruthModel::omega_ib_b(double t_s) const {
  Vec3 w, f;
  eval(find_piece(t_s), t_s, &w, &f);
  return w;
}

}  // namespace rins::emu
