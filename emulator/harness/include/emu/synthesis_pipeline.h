// SynthesisPipeline: the frame generator on a worker thread, ahead of the emulated board (the
// harness's frame source for synthesized frames). The board pulls the frames the generator would
// have given in place, byte for byte, whatever the thread timing:
// - the worker makes chunks of frames ahead (at most kChunks x kChunkFrames frames), saving the
//   generator's state before each chunk (FrameGenerator::save_state; the noise is drawn in place);
// - a gimbal command (the firmware's move through the motion controller) parks the worker, takes
//   the generator back to the frames the board has pulled (the saved state of the chunk being read,
//   then the frames of it already pulled made again), applies the command, drops the frames made
//   ahead and lets the worker go on. The frames after a command are thus made with it, as in place.
// The truth the harness reads (truth(): attitude for nav.csv, the result's truth) is a copy that gets
// the same commands; the flicker bias values are those after the last frame pulled.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "emu/frame_generator.h"
#include "hal_emu/fpga_model.h"

namespace rins::emu {

class SynthesisPipeline final : public hal_emu::FrameSource {
 public:
  static constexpr int kChunkFrames = 400;  // 0.1 s of frames
  static constexpr int kChunks = 8;

  // opt.noise_threads is ignored: the noise is drawn in place on the worker.
  SynthesisPipeline(const Scenario& s, std::uint64_t seed, GeneratorOptions opt);
  ~SynthesisPipeline() override;
  SynthesisPipeline(const SynthesisPipeline&) = delete;
  SynthesisPipeline& operator=(const SynthesisPipeline&) = delete;

  bool next(std::uint8_t out[kFrameBytes]) override;
  bool intact() const override { return true; }
  // TruthModel::command_move on the generator's truth at the frames pulled so far (and on truth()).
  double command_move(GimbalAxis axis, double angle_rad, double rate_radps, double t_start_s);
  const TruthModel& truth() const { return truth_; }
  const Vec3& fog_flicker() const { return fl_g_; }   // FogTriad flicker().value() after the last frame pulled
  const Vec3& piga_flicker() const { return fl_a_; }
  std::uint64_t frames_done() const { return pulled_; }

 private:
  struct Frame {
    std::uint8_t bytes[kFrameBytes];
    Vec3 fog_flicker, piga_flicker;
  };
  struct Chunk {
    FrameGenerator::State start;  // the generator before frames[0]
    std::uint64_t first = 0;      // frame index of frames[0]
    int count = 0;
    bool end = false;  // the generator had no frame after these
    std::vector<Frame> frames;
  };
  static GeneratorOptions in_place(GeneratorOptions o) {
    o.noise_threads = false;
    return o;
  }
  void work();
  void fill(Chunk* c);

  FrameGenerator gen_;  // the worker's; the main thread's while the worker is parked
  TruthModel truth_;    // the main thread's copy
  std::vector<Chunk> ring_;
  // The worker makes a chunk's frames here (its own cache) and copies them into the ring slot in one
  // block: the slot's lines were last read by the main thread's core.
  std::vector<Frame> stage_;
  std::mutex m_;
  std::condition_variable cv_;
  // Under m_: ready_ chunks from ring_[head_] on are made (the first one being read when held_).
  std::size_t head_ = 0, ready_ = 0;
  bool gen_end_ = false, stop_ = false, pause_ = false, parked_ = false;
  std::exception_ptr error_;
  // Main thread only.
  bool held_ = false;
  int pos_ = 0;  // next frame of ring_[head_]
  std::uint64_t pulled_ = 0;
  Vec3 fl_g_ = Vec3::Zero(), fl_a_ = Vec3::Zero();
  std::thread th_;
};

}  // namespace rins::emu
