// Sensor models (see sensors.h).
#include "emu/sensors.h"

#include <cmath>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "common/units.h"

namespace rins::emu {
namespace {

std::uint64_t splitmix64(std::uint64_t* x) {
  std::uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

constexpr double kTwoPi = 2.0 * units::kPi;
// Allan-deviation floor of flicker noise with IEEE-952 coefficient B: B * sqrt(2 ln 2 / pi).
const double kFlickerFloor = std::sqrt(2.0 * std::log(2.0) / units::kPi);
constexpr double kFlickerRefTau_s = 100.0;

// Stream identifiers (one independent generator per purpose).
enum : std::uint64_t { kStreamFogWhite = 1, kStreamFogBias = 2, kStreamPigaWhite = 3, kStreamPigaBias = 4,
                       kStreamPigaCounter = 5 };

}  // namespace

Rng::Rng(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t x = seed ^ (0xD1B54A32D192ED03ull * (stream + 1));
  for (auto& s : s_) s = splitmix64(&x);
}

std::uint64_t Rng::next_u64() {
  const std::uint64_t r = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return r;
}

double Rng::uniform() { return (static_cast<double>(next_u64() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Marsaglia's polar method: no trigonometry, one log and one sqrt per pair; the rejection loop
  // accepts with probability pi/4 and is bounded (a run of 64 rejections has probability < 1e-42).
  double u = 0.0, v = 0.0, r2 = 0.0;
  for (int guard = 0; guard < 64; ++guard) {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    r2 = u * u + v * v;
    if (r2 < 1.0 && r2 > 0.0) break;
  }
  const double f = std::sqrt(-2.0 * std::log(r2) / r2);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

void Rng::normal_fill(double* out, std::size_t n) {
  std::size_t k = 0;
  if (k < n && has_spare_) {
    out[k++] = spare_;
    has_spare_ = false;
  }
  // normal()'s loop over candidate pairs, kRun candidates at a time: each candidate's acceptance
  // (inside the unit circle, or the 64th of a run of rejections) only moves the write index, and
  // the Rng state after each accepted one is kept, so that the state after the last pair needed is
  // the one that sequential calls leave.
  constexpr int kRun = 16;
  double cu[kRun], cv[kRun], cr[kRun];
  std::uint64_t after[kRun][4];
  int rejected = 0;  // candidates rejected since the last accepted one
  while (k < n) {
    const std::size_t need = (n - k + 1) / 2;
    int m = 0;
    for (int c = 0; c < kRun; ++c) {
      const double u = 2.0 * uniform() - 1.0;
      const double v = 2.0 * uniform() - 1.0;
      const double r2 = u * u + v * v;
      const bool accept = ((r2 < 1.0) & (r2 > 0.0)) | (rejected == 63);
      rejected = accept ? 0 : rejected + 1;
      cu[m] = u;
      cv[m] = v;
      cr[m] = r2;
      for (int w = 0; w < 4; ++w) after[m][w] = s_[w];
      m += accept;
    }
    std::size_t take = static_cast<std::size_t>(m);
    if (take >= need) {  // the last pair needed: back to the state after it
      take = need;
      for (int w = 0; w < 4; ++w) s_[w] = after[take - 1][w];
    }
    for (std::size_t j = 0; j < take; ++j) {
      const double f = std::sqrt(-2.0 * std::log(cr[j]) / cr[j]);
      out[k++] = cu[j] * f;
      if (k < n) {
        out[k++] = cv[j] * f;
      } else {
        spare_ = cv[j] * f;
        has_spare_ = true;
      }
    }
  }
}

void WhiteNoise::refill() {
  batch_rng_ = rng_;
  rng_.normal_fill(buf_, kBatch);
  i_ = 0;
}

void WhiteNoise::set_state(const State& st) {
  rng_ = st.batch_rng;
  batch_rng_ = st.batch_rng;
  i_ = kBatch;
  if (st.used < kBatch) {
    refill();
    i_ = st.used;
  }
}

NormalStream::NormalStream(Rng rng) : rng_(rng), th_([this] { work(); }) {}

NormalStream::~NormalStream() {
  {
    std::lock_guard<std::mutex> g(m_);
    stop_ = true;
  }
  cv_.notify_all();
  th_.join();
}

void NormalStream::work() {
  for (;;) {
    {
      std::unique_lock<std::mutex> g(m_);
      cv_.wait(g, [this] { return stop_ || ready_.size() < kAhead; });
      if (stop_) return;
    }
    std::vector<double> b(kBlock);
    rng_.normal_fill(b.data(), b.size());
    {
      std::lock_guard<std::mutex> g(m_);
      ready_.push_back(std::move(b));
    }
    cv_.notify_all();
  }
}

void NormalStream::refill() {
  std::unique_lock<std::mutex> g(m_);
  cv_.wait(g, [this] { return !ready_.empty(); });
  cur_ = std::move(ready_.front());
  ready_.pop_front();
  i_ = 0;
  g.unlock();
  cv_.notify_all();
}

// ---------------------------------------------------------------------------------------------
constexpr double FlickerBias3::kCorrTimes_s[FlickerBias3::kTerms];

double FlickerBias3::gm_allan_var(double s2, double T, double tau) {
  const double x = tau / T;
  const double e = std::exp(-x);
  return s2 * (T * T / (tau * tau)) * (2.0 * (x - 1.0 + e) - (1.0 - e) * (1.0 - e));
}

FlickerBias3::FlickerBias3(double B_si, double dt_s, Rng rng) : rng_(rng) {
  double unit = 0.0;
  for (double T : kCorrTimes_s) unit += gm_allan_var(1.0, T, kFlickerRefTau_s);
  const double target = kFlickerFloor * B_si;
  sigma_ = B_si > 0.0 ? target / std::sqrt(unit) : 0.0;
  for (int k = 0; k < kTerms; ++k) {
    phi_[k] = std::exp(-dt_s / kCorrTimes_s[k]);
    q_[k] = sigma_ * std::sqrt(1.0 - phi_[k] * phi_[k]);
  }
  for (int a = 0; a < 3; ++a) {
    double s = 0.0;
    for (int k = 0; k < kTerms; ++k) {
      x_[a][k] = sigma_ > 0.0 ? sigma_ * rng_.normal() : 0.0;  // stationary start
      s += x_[a][k];
    }
    sum_[a] = s;
  }
}

void FlickerBias3::step() {
  if (sigma_ == 0.0) return;
  double n[3 * kTerms];  // the normals in the order the loop below takes them
  rng_.normal_fill(n, 3 * kTerms);
  for (int a = 0; a < 3; ++a) {
    double s = 0.0;
    for (int k = 0; k < kTerms; ++k) {
      x_[a][k] = phi_[k] * x_[a][k] + q_[k] * n[a * kTerms + k];
      s += x_[a][k];
    }
    sum_[a] = s;
  }
}

double FlickerBias3::allan_var(double tau_s) const {
  double v = 0.0;
  for (double T : kCorrTimes_s) v += gm_allan_var(sigma_ * sigma_, T, tau_s);
  return v;
}

// ---------------------------------------------------------------------------------------------
DelayFir::DelayFir(double D, double fc) {
  if (D <= 0.0) {
    h_.assign(1, 1.0);
    return;
  }
  const int M = static_cast<int>(std::ceil(D - 1e-12));
  const int N = 2 * M + 1;
  std::vector<double> w(N), u(N);
  h_.assign(N, 0.0);
  for (int j = 0; j < N; ++j) {
    u[j] = j - D;
    w[j] = 0.5 * (1.0 + std::cos(units::kPi * u[j] / (M + 1)));
    const double x = 2.0 * fc * u[j];
    const double sinc = std::fabs(x) < 1e-12 ? 1.0 : std::sin(units::kPi * x) / (units::kPi * x);
    h_[j] = w[j] * sinc;
  }
  // Normalize to DC gain 1, then enforce sum u h = 0 exactly (group delay D at DC; only a small
  // correction for fractional D, none for integer D where the taps are symmetric):
  // h += (al + be u) w with al, be from the two linear conditions.
  double S0 = 0;
  for (int j = 0; j < N; ++j) S0 += h_[j];
  for (int j = 0; j < N; ++j) h_[j] /= S0;
  double Sh = 0, Suh = 0, Sw = 0, Suw = 0, Suuw = 0;
  for (int j = 0; j < N; ++j) {
    Sh += h_[j];
    Suh += u[j] * h_[j];
    Sw += w[j];
    Suw += u[j] * w[j];
    Suuw += u[j] * u[j] * w[j];
  }
  const double det = Sw * Suuw - Suw * Suw;
  const double r1 = 1.0 - Sh, r2 = -Suh;
  const double al = (r1 * Suuw - Suw * r2) / det, be = (Sw * r2 - Suw * r1) / det;
  for (int j = 0; j < N; ++j) h_[j] += (al + be * u[j]) * w[j];
}

double DelayFir::group_delay_samples() const {
  double s = 0.0, m = 0.0;
  for (std::size_t j = 0; j < h_.size(); ++j) {
    s += h_[j];
    m += static_cast<double>(j) * h_[j];
  }
  return m / s;
}

// ---------------------------------------------------------------------------------------------
FogTriad::FogTriad(const Scenario& s, std::uint64_t seed, bool noise_thread)
    : M_(Mat3::Identity() + s.truth.S_g),
      ts_(s.sample_period_s()),
      arw_sd_(s.noise.gyro_arw_dpsh * units::kDpsh_radps * std::sqrt(s.sample_period_s())),
      fir_(s.board.fog_delay_s * s.board.frame_rate_hz, s.board.fog_cutoff_hz / s.board.frame_rate_hz),
      flicker_(s.noise.gyro_bias_instability_dph * units::kDph_radps, 1.0 / s.board.nav_rate_hz,
               Rng(seed, kStreamFogBias)),
      white_(arw_sd_ > 0.0 ? std::make_unique<WhiteNoise>(Rng(seed, kStreamFogWhite), noise_thread) : nullptr) {
  // Only the lower triangle of S_g exists (b is defined by the gyro triad).
  M_(0, 1) = M_(0, 2) = M_(1, 2) = 0.0;
  b_dt_ = s.truth.b_g_radps * ts_;
  for (auto& q : q_) q.lsb = s.board.fog_lsb_rad;
  for (auto& h : hist_) h.assign(2 * fir_.taps().size(), 0.0);
  taps_rev_.assign(fir_.taps().rbegin(), fir_.taps().rend());  // taps_rev_[j] weighs the j-th oldest input
}

Vec3 FogTriad::apply_errors(const Vec3& dth) {
  Vec3 x = M_ * dth + b_dt_ + flicker_.value() * ts_;
  if (arw_sd_ > 0.0) {
    x[0] += arw_sd_ * white_->next();
    x[1] += arw_sd_ * white_->next();
    x[2] += arw_sd_ * white_->next();
  }
  return x;
}

void FogTriad::prime(const Vec3& dth) {
  const Vec3 x = M_ * dth + b_dt_ + flicker_.value() * ts_;
  for (int a = 0; a < 3; ++a)
    for (double& v : hist_[a]) v = x[a];
}

void FogTriad::step(const Vec3& dth, std::int32_t counts[3]) {
  last_x_ = apply_errors(dth);
  const std::size_t N = fir_.taps().size();
  // hist_[a] has 2N entries, buf[i] == buf[i + N]; the window buf[pos+1 .. pos+N] holds the last N
  // inputs, oldest first, so the loop reads contiguous memory against the reversed taps.
  if (++pos_ == N) pos_ = 0;
  const double* hr = taps_rev_.data();
  const double* win[3];
  for (int a = 0; a < 3; ++a) {
    double* buf = hist_[a].data();
    buf[pos_] = last_x_[a];
    buf[pos_ + N] = last_x_[a];
    win[a] = buf + pos_ + 1;
  }
  // Per axis two sums: y0 over the even taps, y1 over the odd ones, each product and sum rounded
  // in tap order; the three axes' sums in one loop (independent chains of additions side by side).
  double y0[3] = {0.0, 0.0, 0.0}, y1[3] = {0.0, 0.0, 0.0};
  std::size_t j = 0;
#if defined(__SSE2__)
  // The two sums of an axis as the lanes of one register (lane 0 y0, lane 1 y1).
  __m128d acc0 = _mm_setzero_pd(), acc1 = _mm_setzero_pd(), acc2 = _mm_setzero_pd();
  for (; j + 1 < N; j += 2) {
    const __m128d h = _mm_loadu_pd(hr + j);
    acc0 = _mm_add_pd(acc0, _mm_mul_pd(h, _mm_loadu_pd(win[0] + j)));
    acc1 = _mm_add_pd(acc1, _mm_mul_pd(h, _mm_loadu_pd(win[1] + j)));
    acc2 = _mm_add_pd(acc2, _mm_mul_pd(h, _mm_loadu_pd(win[2] + j)));
  }
  const __m128d acc[3] = {acc0, acc1, acc2};
  for (int a = 0; a < 3; ++a) {
    y0[a] = _mm_cvtsd_f64(acc[a]);
    y1[a] = _mm_cvtsd_f64(_mm_unpackhi_pd(acc[a], acc[a]));
  }
#else
  for (; j + 1 < N; j += 2) {
    for (int a = 0; a < 3; ++a) {
      y0[a] += hr[j] * win[a][j];
      y1[a] += hr[j + 1] * win[a][j + 1];
    }
  }
#endif
  for (int a = 0; a < 3; ++a) {
    if (j < N) y0[a] += hr[j] * win[a][j];
    counts[a] = static_cast<std::int32_t>(q_[a].step(y0[a] + y1[a]));
  }
}

void FogTriad::step_bias() { flicker_.step(); }

namespace {
void save_triad(const char* who, const PulseQuantizer* q, const FlickerBias3& fl, const WhiteNoise* w, TriadState* st) {
  if (w != nullptr && w->threaded()) throw std::logic_error(std::string(who) + ": white noise on a worker thread");
  for (int a = 0; a < 3; ++a) st->remainder[a] = q[a].remainder;
  st->flicker = fl;
  if (w != nullptr) st->white = w->state();
}
void restore_triad(const TriadState& st, PulseQuantizer* q, FlickerBias3* fl, WhiteNoise* w) {
  for (int a = 0; a < 3; ++a) q[a].remainder = st.remainder[a];
  *fl = st.flicker;
  if (w != nullptr) w->set_state(st.white);
}
}  // namespace

void FogTriad::save(State* st) const {
  save_triad("FogTriad::save", q_, flicker_, white_.get(), st);
  for (int a = 0; a < 3; ++a) st->hist[a] = hist_[a];
  st->pos = pos_;
  st->last_x = last_x_;
}

void FogTriad::restore(const State& st) {
  restore_triad(st, q_, &flicker_, white_.get());
  for (int a = 0; a < 3; ++a) hist_[a] = st.hist[a];
  pos_ = st.pos;
  last_x_ = st.last_x;
}

// ---------------------------------------------------------------------------------------------
PigaTriad::PigaTriad(const Scenario& s, std::uint64_t seed, bool noise_thread)
    : M_(Mat3::Identity() + s.truth.S_a),
      ts_(s.sample_period_s()),
      vrw_sd_(s.noise.accel_vrw_ugpsHz * units::kUgpsHz_mps2 * std::sqrt(s.sample_period_s())),
      mask_(s.board.piga_counter_bits >= 32 ? 0xFFFFFFFFu
                                            : static_cast<std::uint32_t>((1ull << s.board.piga_counter_bits) - 1u)),
      flicker_(s.noise.accel_bias_instability_ug * units::kUg_mps2, 1.0 / s.board.nav_rate_hz,
               Rng(seed, kStreamPigaBias)),
      white_(vrw_sd_ > 0.0 ? std::make_unique<WhiteNoise>(Rng(seed, kStreamPigaWhite), noise_thread) : nullptr) {
  b_dt_ = s.truth.b_a_mps2 * ts_;
  k2_ = s.truth.K2_mps2 / (units::kG0_mps2 * units::kG0_mps2);
  kw_ = s.truth.Kw_mps2_per_radps;
  for (auto& q : q_) q.lsb = s.board.piga_lsb_mps;
  // Free-running counters power up at arbitrary values.
  Rng c(seed, kStreamPigaCounter);
  for (auto& v : counter_) v = static_cast<std::uint32_t>(c.next_u64()) & mask_;
}

void PigaTriad::step(const Vec3& dv, const Vec3& f2, const Vec3& dth, std::uint32_t counters[3]) {
  Vec3 u = M_ * dv + b_dt_ + flicker_.value() * ts_ + k2_.cwiseProduct(f2) + kw_.cwiseProduct(dth);
  if (vrw_sd_ > 0.0) {
    u[0] += vrw_sd_ * white_->next();
    u[1] += vrw_sd_ * white_->next();
    u[2] += vrw_sd_ * white_->next();
  }
  last_u_ = u;
  for (int a = 0; a < 3; ++a) {
    pulses_[a] = q_[a].step(u[a]);
    counter_[a] = (counter_[a] + static_cast<std::uint32_t>(pulses_[a])) & mask_;  // modular
    counters[a] = counter_[a];
  }
}

void PigaTriad::step_bias() { flicker_.step(); }

void PigaTriad::save(State* st) const {
  save_triad("PigaTriad::save", q_, flicker_, white_.get(), st);
  for (int a = 0; a < 3; ++a) {
    st->counter[a] = counter_[a];
    st->pulses[a] = pulses_[a];
  }
  st->last_u = last_u_;
}

void PigaTriad::restore(const State& st) {
  restore_triad(st, q_, &flicker_, white_.get());
  for (int a = 0; a < 3; ++a) {
    counter_[a] = st.counter[a];
    pulses_[a] = st.pulses[a];
  }
  last_u_ = st.last_u;
}

// ---------------------------------------------------------------------------------------------
std::uint32_t EncoderModel::quantize(double angle_rad) const {
  const double rev = angle_rad / kTwoPi;
  double frac = rev - std::floor(rev);  // [0, 1)
  // 2^bits exactly (bits in [1, 32], scenario.cpp), without a libm call.
  const double full = bits >= 0 && bits < 64 ? static_cast<double>(1ull << bits) : std::ldexp(1.0, bits);
  double c = std::floor(frac * full);
  if (c >= full) c = 0.0;
  if (c < 0.0) c = 0.0;
  const std::uint64_t counts = static_cast<std::uint64_t>(c);
  return static_cast<std::uint32_t>((counts << (32 - bits)) & 0xFFFFFFFFull);
}

double EncoderModel::visible_sample_time(double t_s) const {
  const double j = std::floor((t_s - latency_s) * rate_hz + 1e-9);
  return j / rate_hz;
}

}  // namespace rins::emu
