#include "calib/residual_check.h"

#include <algorithm>
#include <cmath>

namespace rins {
namespace calib {

void ResidualCheck::reset() {
  const ResidualCheckConfig c = cfg_;
  *this = ResidualCheck();
  cfg_ = c;
}

void ResidualCheck::add_innovations(const double* nu_norm, const bool* used) {
  for (int i = 0; i < 6; ++i) {
    if (!used[i] || !std::isfinite(nu_norm[i])) continue;
    const double v = nu_norm[i];
    sq_[i] += v * v;
    if (n_[i] > 0u) lag_[i] += v * prev_[i];
    prev_[i] = v;
    ++n_[i];
  }
}

void ResidualCheck::add_cycle(bool at_rest, const Vec3& base_rot_n_rad, double T_s) {
  const bool ok = at_rest && T_s > 0.0 && std::isfinite(base_rot_n_rad.x()) &&
                  std::isfinite(base_rot_n_rad.y()) && std::isfinite(base_rot_n_rad.z());
  if (!ok) {  // the rest interval (and its window) ends
    rest_s_ = 0.0;
    win_rot_.setZero();
    win_s_ = 0.0;
    have_prev_rate_ = false;
    return;
  }
  rest_s_ += T_s;
  if (rest_s_ <= cfg_.settle_s) return;
  win_rot_ += base_rot_n_rad;
  win_s_ += T_s;
  if (win_s_ < kRateWindow_s - 1e-9) return;
  const Vec3 rate = win_rot_ / win_s_;
  for (int k = 0; k < 3; ++k) {
    rate_sq_[k] += rate[k] * rate[k];
    if (have_prev_rate_ && rate[k] * prev_rate_[k] < 0.0) ++crossings_[k];
  }
  if (have_prev_rate_) ++pairs_;
  ++windows_;
  prev_rate_ = rate;
  have_prev_rate_ = true;
  win_rot_.setZero();
  win_s_ = 0.0;
}

ResidualSummary ResidualCheck::summary() const {
  ResidualSummary s;
  s.rate_bound_radps = cfg_.rate_bound_radps;
  for (int i = 0; i < 6; ++i) {
    s.nis_n[i] = n_[i];
    if (n_[i] == 0u) continue;
    const double n = static_cast<double>(n_[i]);
    s.nis_mean[i] = sq_[i] / n;
    s.lag1_corr[i] = sq_[i] > 0.0 ? lag_[i] / sq_[i] : 0.0;
    const double rho = std::min(std::max(s.lag1_corr[i], 0.0), 1.0);
    const double k = std::min(std::max(n * (1.0 - rho) / (1.0 + rho), 1.0), n);
    const double c = 2.0 / (9.0 * k);
    const double q = 1.0 - c + cfg_.nis_z * std::sqrt(c);
    s.nis_dof[i] = k;
    s.nis_bound_row[i] = q * q * q;
    if (s.nis_mean[i] / s.nis_bound_row[i] > s.nis_max / (s.nis_max_bound > 0.0 ? s.nis_max_bound : 1e300)) {
      s.nis_max = s.nis_mean[i];
      s.nis_max_bound = s.nis_bound_row[i];
      s.nis_max_row = i;
    }
  }
  s.rate_windows = windows_;
  s.rate_available = windows_ > 0u;
  for (int k = 0; k < 3; ++k) {
    s.rate_rms_radps[k] = windows_ > 0u ? std::sqrt(rate_sq_[k] / static_cast<double>(windows_)) : 0.0;
    s.rate_period_s[k] =
        crossings_[k] > 0u ? 2.0 * static_cast<double>(pairs_) * kRateWindow_s / static_cast<double>(crossings_[k]) : 0.0;
    if (s.rate_rms_radps[k] > s.rate_rms_max_radps) {
      s.rate_rms_max_radps = s.rate_rms_radps[k];
      s.dominant_axis = k;
    }
  }
  s.nis_rejected = s.nis_max_bound > 0.0 && s.nis_max > s.nis_max_bound;
  s.rate_rejected = s.rate_available && s.rate_rms_max_radps > cfg_.rate_bound_radps;
  s.rejected = s.nis_rejected || s.rate_rejected;
  s.verdict = s.rate_rejected ? ResidualVerdict::kBaseMotion
                              : (s.nis_rejected ? ResidualVerdict::kInnovations : ResidualVerdict::kConsistent);
  return s;
}

}  // namespace calib
}  // namespace rins
