// FrameGenerator: truth -> sensor models -> FPGA latch frames (see frame_generator.h).
#include "emu/frame_generator.h"

#include <cmath>
#include <limits>

namespace rins::emu {

namespace {
std::uint64_t frame_total(double duration_s, double ts) {
  const double n = duration_s / ts;
  return static_cast<std::uint64_t>(std::floor(n + 1e-6));
}
}  // namespace

FrameGenerator::FrameGenerator(const Scenario& s, std::uint64_t seed, GeneratorOptions opt)
    : scn_(s),
      seed_(seed),
      opt_(opt),
      truth_(std::make_unique<TruthModel>(s, opt.motion)),
      fog_(s, seed, opt.noise_threads),
      piga_(s, seed, opt.noise_threads),
      ts_(s.sample_period_s()),
      lag_s_(s.truth.accel_lag_s) {
  enc_.bits = s.board.encoder_bits;
  enc_.rate_hz = s.board.encoder_rate_hz;
  enc_.latency_s = s.board.encoder_latency_s;
  total_ = frame_total(opt.duration_s > 0.0 ? opt.duration_s : s.total_duration_s(), ts_);
  frames_per_nav_ = static_cast<int>(std::lround(s.board.frame_rate_hz / s.board.nav_rate_hz));
  next_bias_frame_ = bias_frame_after(0);
  // The FOG filter has run since before t = 0: feed it the samples before frame 0 (static truth).
  const long taps = static_cast<long>(fog_.fir().taps().size());
  std::int32_t dummy[3];
  fog_.prime(truth_->interval_len(-static_cast<double>(taps) * ts_, ts_).dtheta_rad);
  for (long n = -(taps - 1); n < 0; ++n)
    fog_.step(truth_->interval_len(static_cast<double>(n) * ts_, ts_).dtheta_rad, dummy);
  for (int i = 0; i < 3; ++i) frame_.fog_status[i] = 0x0001u;  // bit0 valid
}

void FrameGenerator::save_state(State* st) const {
  fog_.save(&st->fog);
  piga_.save(&st->piga);
  st->n = n_;
  st->commit_s = truth_->commit_time_s();
  st->frame = frame_;
  st->truth_sample = truth_sample_;
}

void FrameGenerator::restore_state(const State& st) {
  fog_.restore(st.fog);
  piga_.restore(st.piga);
  n_ = st.n;
  next_bias_frame_ = bias_frame_after(n_);
  enc_tj_ = std::numeric_limits<double>::quiet_NaN();  // the truth may change after the restore
  truth_->rewind_commit(st.commit_s);
  frame_ = st.frame;
  truth_sample_ = st.truth_sample;
}

std::uint64_t FrameGenerator::bias_frame_after(std::uint64_t n) const {
  const auto k = static_cast<std::uint64_t>(frames_per_nav_);
  return (n / k + 1) * k;
}

double FrameGenerator::time_s() const { return static_cast<double>(n_) * ts_; }

bool FrameGenerator::next(std::uint8_t out[kFrameBytes]) {
  if (n_ >= total_) return false;
  const double ta = static_cast<double>(n_) * ts_;
  const double t = static_cast<double>(n_ + 1) * ts_;
  const Increment g = truth_->interval_len(ta, ts_);
  std::int32_t counts[3];
  fog_.step(g.dtheta_rad, counts);
  std::uint32_t piga[3];
  if (lag_s_ == 0.0) {
    piga_.step(g.dv_mps, g.f2_m2ps3, g.dtheta_rad, piga);
  } else {
    const Increment a = truth_->interval_len(ta - lag_s_, ts_);
    piga_.step(a.dv_mps, a.f2_m2ps3, a.dtheta_rad, piga);
  }
  if (n_ + 1 == next_bias_frame_) {  // (n + 1) % frames_per_nav == 0
    fog_.step_bias();
    piga_.step_bias();
    next_bias_frame_ += static_cast<std::uint64_t>(frames_per_nav_);
  }
  // Encoders: the latest reading that has crossed the serial link.
  const double tj = enc_.visible_sample_time(t);
  if (!(tj == enc_tj_)) {  // a new reading (every frame_rate / encoder_rate frames)
    double o, i;
    truth_->gimbal_angles(tj, &o, &i);
    enc_tj_ = tj;
    enc_outer_ = enc_.quantize(o);
    enc_inner_ = enc_.quantize(i);
  }
  const long age = std::lround((t - tj) * 1e6);
  const std::uint16_t age_us = static_cast<std::uint16_t>(age > 65535 ? 65535 : (age < 0 ? 0 : age));

  frame_.seq = static_cast<std::uint16_t>(n_ & 0xFFFFu);
  frame_.seq_tail = frame_.seq;
  for (int k = 0; k < 3; ++k) {
    frame_.fog_counts[k] = counts[k];
    frame_.piga_count[k] = piga[k];
  }
  frame_.flags = 0;
  frame_.enc_outer = enc_outer_;
  frame_.enc_inner = enc_inner_;
  frame_.enc_outer_age_us = age_us;
  frame_.enc_inner_age_us = age_us;
  frame_.time_us = static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround(t * 1e6)) & 0xFFFFFFFFull);
  encode_frame(frame_, out);

  truth_sample_.index = n_;
  truth_sample_.t_s = t;
  truth_sample_.dtheta_rad = g.dtheta_rad;
  truth_sample_.dv_mps = g.dv_mps;
  if (opt_.fill_truth_state) {
    truth_->gimbal_angles(t, &truth_sample_.outer_rad, &truth_sample_.inner_rad);
    truth_sample_.C_b_n = truth_->C_b_n(t);
    truth_sample_.omega_ib_b_radps = truth_->omega_ib_b(t);
  }
  truth_->commit_until(t);
  ++n_;
  return true;
}

TruthIncrementStream::TruthIncrementStream(const Scenario& s, MotionSource m)
    : truth_(s, m), ts_(s.sample_period_s()), total_(frame_total(s.total_duration_s(), s.sample_period_s())) {}

bool TruthIncrementStream::next(TruthSample* out) {
  if (n_ >= total_) return false;
  const double ta = static_cast<double>(n_) * ts_, t = static_cast<double>(n_ + 1) * ts_;
  const Increment g = truth_.interval_len(ta, ts_);
  out->index = n_;
  out->t_s = t;
  out->dtheta_rad = g.dtheta_rad;
  out->dv_mps = g.dv_mps;
  truth_.gimbal_angles(t, &out->outer_rad, &out->inner_rad);
  out->C_b_n = truth_.C_b_n(t);
  out->omega_ib_b_radps = truth_.omega_ib_b(t);
  truth_.commit_until(t);
  ++n_;
  return true;
}

}  // namespace rins::emu
