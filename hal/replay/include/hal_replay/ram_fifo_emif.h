// The FPGA latch FIFO as seen through the EMIF window (hal/fpga_regs.h), backed by RAM: the replay
// board's FPGA (hal_replay::ReplayBoard pushes the recorded frames of each cycle into it, the role of
// the FPGA latching samples); the firmware's io::EmifLatchReader reads it through hal::FpgaEmif
// exactly as it reads the real FPGA (ID, STATUS, FIFO_LEVEL, DROP_COUNT, CTRL POP/RESET, WINDOW
// words). Platform-neutral (the Cortex-M7 image and the host reference). No heap.
#pragma once

#include <cstdint>
#include <cstring>

#include "common/fpga_frame.h"
#include "hal/fpga_regs.h"
#include "hal/hal.h"

namespace rins {
namespace hal_replay {

class RamFifoEmif final : public hal::FpgaEmif {
 public:
  static constexpr int kDepth = 64;  // frames

  // Latches one frame (64 bytes). A full FIFO drops it and raises OVERFLOW / DROP_COUNT, like the FPGA.
  void push(const std::uint8_t frame[kFrameBytes]) {
    if (level_ == kDepth) {
      overflow_ = true;
      if (drops_ < 0xFFFFu) ++drops_;
      return;
    }
    std::uint16_t* w = fifo_[(head_ + level_) % kDepth];
    for (std::size_t i = 0; i < kFrameWords; ++i)
      w[i] = static_cast<std::uint16_t>(frame[2 * i] | (frame[2 * i + 1] << 8));  // the window's words
    ++level_;
  }
  int level() const { return level_; }
  // The words of the frame latched last (valid when level() > 0).
  const std::uint16_t* last() const { return fifo_[(head_ + level_ + kDepth - 1) % kDepth]; }

  // The read window in one call (the same words as n read16 calls; other addresses word by word).
  void read_words16(std::uint16_t first, std::uint16_t* out, std::uint16_t n) override {
    namespace f = hal::fpga;
    if (first < f::kRegWindow || first + n > f::kRegWindow + f::kWindowWords || level_ == 0) {
      for (std::uint16_t i = 0; i < n; ++i) out[i] = read16(static_cast<std::uint16_t>(first + i));
      return;
    }
    if (n == f::kWindowWords) {  // the whole window: 16 word-pair loads and stores, unrolled
      const std::uint16_t* src = fifo_[head_];
#pragma GCC unroll 16
      for (std::size_t i = 0; i < kFrameWords; i += 2) {
        std::uint32_t v;
        std::memcpy(&v, src + i, sizeof v);
        std::memcpy(out + i, &v, sizeof v);
      }
      return;
    }
    std::memcpy(out, fifo_[head_] + (first - f::kRegWindow), n * sizeof(std::uint16_t));
  }
  std::uint16_t read16(std::uint16_t a) override {
    namespace f = hal::fpga;
    if (a >= f::kRegWindow && a < f::kRegWindow + f::kWindowWords) {
      return level_ == 0 ? 0 : fifo_[head_][a - f::kRegWindow];
    }
    switch (a) {
      case f::kRegId: return f::kFpgaId;
      case f::kRegStatus: {
        const std::uint16_t s = static_cast<std::uint16_t>(
            (overflow_ ? f::kStatusOverflow : 0u) | f::kStatusRunning |
            (level_ > 0 ? f::kStatusNotEmpty : 0u));
        overflow_ = false;
        return s;
      }
      case f::kRegFifoLevel: return static_cast<std::uint16_t>(level_);
      case f::kRegDropCount: {
        const std::uint16_t d = drops_;
        drops_ = 0;
        return d;
      }
      case f::kRegFifoDepth: return static_cast<std::uint16_t>(kDepth);
      default: return 0;
    }
  }

  void write16(std::uint16_t a, std::uint16_t v) override {
    namespace f = hal::fpga;
    if (a != f::kRegCtrl) return;
    if ((v & f::kCtrlFifoReset) != 0u) {
      head_ = 0;
      level_ = 0;
      overflow_ = false;
      drops_ = 0;
    } else if ((v & f::kCtrlPop) != 0u && level_ > 0) {
      head_ = (head_ + 1) % kDepth;
      --level_;
    }
  }

 private:
  alignas(4) std::uint16_t fifo_[kDepth][kFrameWords] = {};
  int head_ = 0;
  int level_ = 0;
  bool overflow_ = false;
  std::uint16_t drops_ = 0;
};

}  // namespace hal_replay
}  // namespace rins
