// Test/bench helper: a minimal heap-free board (static arrays, no std::function, no containers), so
// the firmware's ISR can be measured for allocations and CPU time without the emulator's overhead.
// latch_cycle() puts the next 20 frames of a static level IMU into the FIFO.
#pragma once

#include <cmath>
#include <cstdint>

#include "common/fpga_frame.h"
#include "hal/fpga_regs.h"
#include "hal/hal.h"

namespace rins::test {

class FakeBoard final : public hal::FpgaEmif, public hal::CycleInterrupt, public hal::CycleCounter,
                        public hal::ByteStream, public hal::Flash, public hal::Watchdog, public hal::Cpu {
 public:
  static constexpr int kDepth = 64;
  FakeBoard() : board_{*this, *this, *this, *this, *this, *this, *this, *this} {}
  hal::Board& hal() { return board_; }
  void latch_cycle() {
    for (int k = 0; k < 20; ++k) {
      FpgaFrame f{};
      f.seq = static_cast<std::uint16_t>(n_);
      f.seq_tail = f.seq;
      const double Ts = 250e-6;
      const double fog[3] = {0.0, 7.292115e-5 * std::cos(0.5) * Ts, 7.292115e-5 * std::sin(0.5) * Ts};
      for (int i = 0; i < 3; ++i) {
        const double t = fog_rem_[i] + fog[i] / 4.84813681109536e-9;
        const double r = std::floor(t + 0.5);
        fog_rem_[i] = t - r;
        f.fog_counts[i] = static_cast<std::int32_t>(r);
        f.fog_status[i] = 1;
      }
      const double t = piga_rem_ + 9.79 * Ts / 1e-5;
      const double r = std::floor(t + 0.5);
      piga_rem_ = t - r;
      piga_z_ = (piga_z_ + static_cast<std::uint32_t>(r)) & 0xFFFFFFu;
      f.piga_count[2] = piga_z_;
      f.time_us = static_cast<std::uint32_t>((n_ + 1) * 250u);
      f.enc_outer_age_us = f.enc_inner_age_us = 100;
      if (level_ < kDepth) {
        encode_frame(f, fifo_[(head_ + level_) % kDepth]);
        ++level_;
      }
      ++n_;
    }
    now_cycles_ += 2280000u;  // 5 ms at 456 MHz
  }
  // FpgaEmif
  std::uint16_t read16(std::uint16_t a) override {
    now_cycles_ += 27;  // ~60 ns
    if (a == hal::fpga::kRegId) return hal::fpga::kFpgaId;
    if (a == hal::fpga::kRegFifoLevel) return static_cast<std::uint16_t>(level_);
    if (a == hal::fpga::kRegFifoDepth) return kDepth;
    if (a == hal::fpga::kRegStatus) return hal::fpga::kStatusRunning;
    if (a >= hal::fpga::kRegWindow && a < hal::fpga::kRegWindow + 32 && level_ > 0) {
      const std::uint8_t* b = fifo_[head_];
      const int w = a - hal::fpga::kRegWindow;
      return static_cast<std::uint16_t>(b[2 * w] | (b[2 * w + 1] << 8));
    }
    return 0;
  }
  void write16(std::uint16_t a, std::uint16_t v) override {
    if (a != hal::fpga::kRegCtrl) return;
    if ((v & hal::fpga::kCtrlFifoReset) != 0) level_ = 0;
    if ((v & hal::fpga::kCtrlPop) != 0 && level_ > 0) {
      head_ = (head_ + 1) % kDepth;
      --level_;
    }
  }
  // CycleInterrupt
  bool attach(hal::IrqHandler h, void* c) override {
    handler_ = h;
    ctx_ = c;
    return true;
  }
  void enable() override {}
  void disable() override {}
  void fire() { handler_(ctx_); }
  // CycleCounter
  std::uint32_t cycles() override { return now_cycles_; }
  std::uint32_t cycles_per_second() override { return 456000000u; }
  std::uint64_t uptime_us() override { return now_cycles_ / 456u; }
  // ByteStream
  std::size_t write(const std::uint8_t*, std::size_t n) override { return n; }
  std::size_t read(std::uint8_t*, std::size_t) override { return 0; }
  std::uint32_t take_rx_errors() override { return 0; }
  // Flash: empty (erased) and refuses writes
  std::uint32_t sector_size() override { return 4096; }
  std::uint32_t sector_count() override { return 4; }
  std::uint32_t max_program_bytes() override { return 256; }
  hal::FlashStatus erase_sector(std::uint32_t) override { return hal::FlashStatus::kOk; }
  hal::FlashStatus program(std::uint32_t, const std::uint8_t*, std::uint32_t) override { return hal::FlashStatus::kOk; }
  hal::FlashStatus read(std::uint32_t, std::uint8_t* o, std::uint32_t n) override {
    for (std::uint32_t i = 0; i < n; ++i) o[i] = 0xFF;
    return hal::FlashStatus::kOk;
  }
  // Watchdog
  void start(std::uint32_t) override {}
  void kick() override {}
  bool caused_last_reset() override { return false; }
  // Cpu
  bool wait_for_interrupt() override { return false; }
  void irq_lock() override {}
  void irq_unlock() override {}

 private:
  hal::Board board_;
  std::uint8_t fifo_[kDepth][kFrameBytes] = {};
  int head_ = 0, level_ = 0;
  std::uint64_t n_ = 0;
  double fog_rem_[3] = {0, 0, 0};
  double piga_rem_ = 0;
  std::uint32_t piga_z_ = 0;
  std::uint32_t now_cycles_ = 0;
  hal::IrqHandler handler_ = nullptr;
  void* ctx_ = nullptr;
};

}  // namespace rins::test
