#include "emu/increment_log.h"

#include <algorithm>
#include <cmath>

namespace rins::emu {

FrameIncrements::FrameIncrements(double fog_lsb_rad, double piga_lsb_mps, int counter_bits, int delay_samples)
    : fog_lsb_(fog_lsb_rad),
      piga_lsb_(piga_lsb_mps),
      mask_(counter_bits >= 32 ? 0xFFFFFFFFu : ((1u << counter_bits) - 1u)),
      half_(std::int64_t{1} << (counter_bits - 1)),
      delay_(std::max(0, delay_samples)),
      line_(static_cast<std::size_t>(std::max(0, delay_samples)) + 1, Vec3::Zero()) {}

bool FrameIncrements::push(const FpgaFrame& f, Vec3* dtheta_rad, Vec3* dv_mps) {
  if (!have_last_) {
    for (int i = 0; i < 3; ++i) last_[i] = f.piga_count[i] & mask_;
    have_last_ = true;
    return false;
  }
  Vec3 dv;
  for (int i = 0; i < 3; ++i) {
    const std::uint32_t c = f.piga_count[i] & mask_;
    std::int64_t d = static_cast<std::int64_t>((c - last_[i]) & mask_);
    if (d >= half_) d -= 2 * half_;
    last_[i] = c;
    dv[i] = static_cast<double>(d) * piga_lsb_;
  }
  // line_ holds the last delay_ + 1 PIGA increments; the oldest pairs with this FOG sample.
  line_[head_] = dv;
  head_ = (head_ + 1) % line_.size();
  if (filled_ < delay_) {
    ++filled_;
    return false;
  }
  *dv_mps = line_[head_];  // the oldest entry (written delay_ frames ago)
  for (int i = 0; i < 3; ++i) (*dtheta_rad)[i] = static_cast<double>(f.fog_counts[i]) * fog_lsb_;
  return true;
}

std::vector<int> allan_cluster_sizes(double dt_s, std::size_t samples) {
  std::vector<int> out;
  const double m_lo = std::max(2.0, std::ceil(0.02 / dt_s - 1e-9));
  const double m_hi = std::min(std::floor(1.0 / dt_s + 1e-9), std::floor(static_cast<double>(samples) / 8.0));
  if (!(m_hi >= m_lo)) return out;
  const int n = 12;
  for (int k = 0; k < n; ++k) {
    const double m = std::round(m_lo * std::pow(m_hi / m_lo, n > 1 ? k / static_cast<double>(n - 1) : 0.0));
    const int mi = static_cast<int>(m);
    if (out.empty() || mi > out.back()) out.push_back(mi);
  }
  return out;
}

double allan_variance(const std::vector<double>& y, int m, double dt_s) {
  // From the integral x_k = sum of increments: AVAR = sum (x_{k+2m} - 2 x_{k+m} + x_k)^2 / (2 tau^2 (N - 2m)).
  const std::size_t n = y.size();
  if (n < static_cast<std::size_t>(2 * m + 1)) return 0.0;
  std::vector<double> x(n + 1, 0.0);
  for (std::size_t k = 0; k < n; ++k) x[k + 1] = x[k] + y[k];
  const double tau = m * dt_s;
  long double s = 0.0L;
  const std::size_t um = static_cast<std::size_t>(m);
  const std::size_t terms = n + 1 - 2 * um;
  for (std::size_t k = 0; k < terms; ++k) {
    const double d = x[k + 2 * um] - 2.0 * x[k + um] + x[k];
    s += static_cast<long double>(d) * d;
  }
  return static_cast<double>(s / terms) / (2.0 * tau * tau);
}

WhiteNoiseFit fit_white_noise(const std::vector<double>& increments, double dt_s) {
  WhiteNoiseFit r;
  const std::vector<int> ms = allan_cluster_sizes(dt_s, increments.size());
  if (ms.empty()) return r;
  // The increments as deviations from their mean (Allan is blind to a constant; this keeps the
  // running sum small).
  double mean = 0.0;
  for (double v : increments) mean += v;
  mean /= static_cast<double>(increments.size());
  std::vector<double> y(increments.size());
  for (std::size_t k = 0; k < y.size(); ++k) y[k] = increments[k] - mean;
  std::vector<double> tau(ms.size()), av(ms.size());
  for (std::size_t k = 0; k < ms.size(); ++k) {
    tau[k] = ms[k] * dt_s;
    av[k] = allan_variance(y, ms[k], dt_s);
  }
  // Weighted least squares, relative residuals: minimise sum ((a / tau + b / tau^2) / av - 1)^2.
  double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0;
  bool any = false;
  for (std::size_t k = 0; k < av.size(); ++k) {
    if (!(av[k] > 0.0)) continue;
    any = true;
    const double u = 1.0 / (tau[k] * av[k]), v = 1.0 / (tau[k] * tau[k] * av[k]);
    s11 += u * u;
    s12 += u * v;
    s22 += v * v;
    r1 += u;
    r2 += v;
  }
  r.tau_min_s = tau.front();
  r.tau_max_s = tau.back();
  r.taus = static_cast<int>(tau.size());
  if (!any) return r;  // a constant log: no white noise, no quantisation
  const double det = s11 * s22 - s12 * s12;
  double a = det > 0.0 ? (r1 * s22 - r2 * s12) / det : 0.0;
  double b = det > 0.0 ? (s11 * r2 - s12 * r1) / det : 0.0;
  if (a < 0.0 || det <= 0.0) {  // white part not supported by the data: quantisation alone
    a = 0.0;
    b = s22 > 0.0 ? r2 / s22 : 0.0;
  }
  if (b < 0.0) {  // quantisation not supported: white alone
    b = 0.0;
    a = s11 > 0.0 ? r1 / s11 : 0.0;
  }
  r.white = std::sqrt(std::max(0.0, a));
  r.quantisation = std::sqrt(std::max(0.0, b) / 3.0);
  return r;
}

}  // namespace rins::emu
