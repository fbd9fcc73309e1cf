// SynthesisPipeline: the frame generator on a worker thread (see synthesis_pipeline.h).
#include "emu/synthesis_pipeline.h"

#include <algorithm>
#include <cstring>

namespace rins::emu {

SynthesisPipeline::SynthesisPipeline(const Scenario& s, std::uint64_t seed, GeneratorOptions opt)
    : gen_(s, seed, in_place(opt)), truth_(gen_.truth()), ring_(kChunks) {
  for (Chunk& c : ring_) c.frames.resize(kChunkFrames);
  stage_.resize(kChunkFrames);
  fl_g_ = gen_.fog().flicker().value();
  fl_a_ = gen_.piga().flicker().value();
  th_ = std::thread([this] { work(); });
}

SynthesisPipeline::~SynthesisPipeline() {
  {
    std::lock_guard<std::mutex> g(m_);
    stop_ = true;
  }
  cv_.notify_all();
  th_.join();
}

void SynthesisPipeline::fill(Chunk* c) {
  gen_.save_state(&c->start);
  c->first = gen_.frames_done();
  c->count = 0;
  c->end = false;
  int n = 0;
  while (n < kChunkFrames) {
    Frame& f = stage_[static_cast<std::size_t>(n)];
    if (!gen_.next(f.bytes)) {
      c->end = true;
      break;
    }
    f.fog_flicker = gen_.fog().flicker().value();
    f.piga_flicker = gen_.piga().flicker().value();
    ++n;
  }
  // One pass over the ring slot: whole cache lines written at a time, instead of frame by frame
  // stores that each wait for a line from the other core.
  std::copy_n(stage_.begin(), n, c->frames.begin());
  c->count = n;
}

void SynthesisPipeline::work() {
  std::unique_lock<std::mutex> g(m_);
  for (;;) {
    cv_.wait(g, [this] { return stop_ || pause_ || (!gen_end_ && !error_ && ready_ < ring_.size()); });
    if (stop_) return;
    if (pause_) {
      parked_ = true;
      cv_.notify_all();
      cv_.wait(g, [this] { return stop_ || !pause_; });
      parked_ = false;
      continue;
    }
    // The slot after the made ones: not the one being read (ready_ < kChunks), not visible to the
    // main thread before ready_ counts it.
    Chunk& c = ring_[(head_ + ready_) % ring_.size()];
    g.unlock();
    try {
      fill(&c);
    } catch (...) {
      g.lock();
      error_ = std::current_exception();
      cv_.notify_all();
      continue;
    }
    g.lock();
    ++ready_;
    if (c.end) gen_end_ = true;
    cv_.notify_all();
  }
}

bool SynthesisPipeline::next(std::uint8_t out[kFrameBytes]) {
  if (held_ && pos_ == ring_[head_].count) {
    if (ring_[head_].end) return false;
    std::lock_guard<std::mutex> g(m_);
    head_ = (head_ + 1) % ring_.size();
    --ready_;
    held_ = false;
    cv_.notify_all();
  }
  if (!held_) {
    std::unique_lock<std::mutex> g(m_);
    cv_.wait(g, [this] { return ready_ > 0 || error_; });
    if (ready_ == 0) std::rethrow_exception(error_);
    held_ = true;
    pos_ = 0;
    if (ring_[head_].count == 0) return false;  // the end
  }
  const Frame& f = ring_[head_].frames[static_cast<std::size_t>(pos_++)];
  std::memcpy(out, f.bytes, kFrameBytes);
  fl_g_ = f.fog_flicker;
  fl_a_ = f.piga_flicker;
  ++pulled_;
  return true;
}

double SynthesisPipeline::command_move(GimbalAxis axis, double angle_rad, double rate_radps, double t_start_s) {
  std::unique_lock<std::mutex> g(m_);
  pause_ = true;
  cv_.notify_all();
  cv_.wait(g, [this] { return parked_; });
  // The generator back to the frames pulled: the oldest chunk made (the one being read, or the next
  // one to read, which starts at the frame to pull next), its pulled frames made again. Nothing made
  // ahead: the generator is there already.
  if (ready_ > 0) {
    const Chunk& c = ring_[head_];
    gen_.restore_state(c.start);
    std::uint8_t scratch[kFrameBytes];
    for (std::uint64_t k = c.first; k < pulled_; ++k) gen_.next(scratch);
  }
  head_ = 0;
  ready_ = 0;
  held_ = false;
  pos_ = 0;
  gen_end_ = false;
  double t_end = 0.0;
  try {
    t_end = gen_.truth().command_move(axis, angle_rad, rate_radps, t_start_s);
    truth_.command_move(axis, angle_rad, rate_radps, t_start_s);
  } catch (...) {
    pause_ = false;
    cv_.notify_all();
    throw;
  }
  pause_ = false;
  cv_.notify_all();
  return t_end;
}

}  // namespace rins::emu
