// hal/replay: a hal::Board whose FPGA plays back recorded latch frames (docs/target.md). The board the
// Cortex-M7 timing image (targets/m7, QEMU mps2-an500) and its host reference run app::Firmware on;
// platform-neutral (no register access), so the same logic runs on the target and on the host.
//
//   fpga        RamFifoEmif: the FIFO + EMIF window of hal/fpga_regs.h in RAM; each cycle interrupt
//               is preceded by the FPGA latching that cycle's 20 frames from the FrameFeed
//   cycle_irq   raised by wait_for_interrupt() once the next cycle's frames are in the FIFO: the
//               200 Hz edge is paced by the data, not by a timer
//   clock       cycle counter at cycles_per_second: every edge advances it by exactly one 5 ms period
//               (data time); inside a cycle it advances with the CPU's time stamp (stamp(), scaled by
//               cycles_per_stamp), so ISR durations are the CPU's and the edge spacing is the data's.
//               Deterministic under QEMU -icount; on the host without a stamp it moves by edges only
//   motion_uart bytes to a MotionResponder (served between cycles, like the controller at the other
//               end of the wire), its replies readable from the next cycle on
//   host_link   a null stream; flash: RAM NOR model (erase to 0xFF, program erased bytes only);
//   watchdog    no-op; cpu: wait_for_interrupt() = next cycle (false at the end of the data)
// No heap; every call bounded.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/fpga_frame.h"
#include "hal/hal.h"
#include "hal_replay/motion_responder.h"
#include "hal_replay/ram_fifo_emif.h"

namespace rins {
namespace hal_replay {

constexpr int kCycleFrames = 20;  // frames latched per 200 Hz cycle (4 kHz frames)

// The recorded frames in FPGA order.
class FrameFeed {
 public:
  // Latches the frames with frame index < end_index into the FIFO; returns how many.
  virtual int pump(std::uint64_t end_index, RamFifoEmif* fifo) = 0;
  virtual bool ended() const = 0;

 protected:
  ~FrameFeed() = default;
};

// Probes of the application that runs on the board (timing).
class BoardObserver {
 public:
  virtual void idle_begin() = 0;  // wait_for_interrupt() entered: the background pass has ended
  virtual void isr_begin() = 0;   // the cycle interrupt's handler starts
  virtual void isr_end() = 0;     // ... and has returned

 protected:
  ~BoardObserver() = default;
};

using StampFn = std::uint32_t (*)();

struct ReplayBoardConfig {
  StampFn stamp = nullptr;             // free-running CPU time stamp; null: the clock moves by edges
  std::uint32_t stamp_mask = 0x00FFFFFFu;
  std::uint32_t cycles_per_second = 480000000u;
  std::uint32_t cycles_per_stamp_num = 1u, cycles_per_stamp_den = 1u;
  double frame_dt_s = 250e-6;          // recording sample period (the responder's time)
  MotionResponderConfig motion;
};

class ReplayBoard;

class ReplayCycleInterrupt final : public hal::CycleInterrupt {
 public:
  bool attach(hal::IrqHandler handler, void* context) override {
    handler_ = handler;
    context_ = context;
    return handler != nullptr;
  }
  void enable() override { enabled_ = true; }
  void disable() override { enabled_ = false; }
  bool raise() {
    if (!enabled_ || handler_ == nullptr) return false;
    handler_(context_);
    return true;
  }

 private:
  hal::IrqHandler handler_ = nullptr;
  void* context_ = nullptr;
  bool enabled_ = false;
};

class ReplayClock final : public hal::CycleCounter {
 public:
  explicit ReplayClock(const ReplayBoardConfig& cfg) : cfg_(cfg) {}
  std::uint32_t cycles() override { return static_cast<std::uint32_t>(now64()); }
  std::uint32_t cycles_per_second() override { return cfg_.cycles_per_second; }
  std::uint64_t uptime_us() override {
    const std::uint32_t per_us = cfg_.cycles_per_second / 1000000u;
    return per_us > 0u ? now64() / per_us : 0u;
  }
  // The 200 Hz edge: one period of data time later than the previous one.
  void edge();

 private:
  std::uint64_t now64();
  const ReplayBoardConfig& cfg_;
  std::uint64_t edge_cycles_ = 0;
  std::uint32_t edge_stamp_ = 0;
};

class ReplayUart final : public hal::ByteStream {
 public:
  static constexpr int kCap = 256;
  std::size_t write(const std::uint8_t* data, std::size_t len) override;
  std::size_t read(std::uint8_t* out, std::size_t max_len) override;
  std::uint32_t take_rx_errors() override { return 0; }
  // The far end: takes what the firmware sent, queues what it answers.
  bool pop_tx(std::uint8_t* b);
  void push_rx(const std::uint8_t* data, int len);
  std::uint32_t tx_refused() const { return tx_refused_; }

 private:
  std::uint8_t tx_[kCap] = {}, rx_[kCap] = {};
  int tx_head_ = 0, tx_len_ = 0, rx_head_ = 0, rx_len_ = 0;
  std::uint32_t tx_refused_ = 0;
};

class NullStream final : public hal::ByteStream {
 public:
  std::size_t write(const std::uint8_t*, std::size_t len) override { return len; }
  std::size_t read(std::uint8_t*, std::size_t) override { return 0; }
  std::uint32_t take_rx_errors() override { return 0; }
};

class RamFlash final : public hal::Flash {
 public:
  static constexpr std::uint32_t kSectorBytes = 4096u, kSectors = 4u, kPageBytes = 256u;
  RamFlash();
  std::uint32_t sector_size() override { return kSectorBytes; }
  std::uint32_t sector_count() override { return kSectors; }
  std::uint32_t max_program_bytes() override { return kPageBytes; }
  hal::FlashStatus erase_sector(std::uint32_t sector) override;
  hal::FlashStatus program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) override;
  hal::FlashStatus read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) override;
  std::uint32_t programs() const { return programs_; }

 private:
  std::uint8_t mem_[kSectorBytes * kSectors];
  std::uint32_t programs_ = 0;
};

class NoWatchdog final : public hal::Watchdog {
 public:
  void start(std::uint32_t) override {}
  void kick() override { ++kicks_; }
  bool caused_last_reset() override { return false; }
  std::uint32_t kicks() const { return kicks_; }

 private:
  std::uint32_t kicks_ = 0;
};

class ReplayCpu final : public hal::Cpu {
 public:
  explicit ReplayCpu(ReplayBoard& b) : b_(b) {}
  bool wait_for_interrupt() override;
  void irq_lock() override {}
  void irq_unlock() override {}

 private:
  ReplayBoard& b_;
};

class ReplayBoard {
 public:
  ReplayBoard(const ReplayBoardConfig& cfg, FrameFeed& feed);
  hal::Board& board() { return board_; }
  void set_observer(BoardObserver* o) { obs_ = o; }
  // wait_for_interrupt(): serve the motion UART, latch the next cycle's frames, raise the edge.
  // False at the end of the data (fewer than 20 frames left).
  bool next_cycle();
  std::uint32_t edges() const { return edges_; }
  const MotionResponder& motion() const { return motion_; }
  const ReplayUart& motion_uart() const { return uart_; }
  const RamFlash& flash() const { return flash_; }

 private:
  ReplayBoardConfig cfg_;
  FrameFeed& feed_;
  RamFifoEmif fifo_;
  ReplayCycleInterrupt irq_;
  ReplayClock clock_;
  ReplayUart uart_;
  NullStream host_;
  RamFlash flash_;
  NoWatchdog wdog_;
  ReplayCpu cpu_;
  MotionResponder motion_;
  hal::Board board_;
  BoardObserver* obs_ = nullptr;
  std::uint32_t edges_ = 0;
};

}  // namespace hal_replay
}  // namespace rins
