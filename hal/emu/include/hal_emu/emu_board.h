// The emulated navigation board: one VirtualClock, the FPGA model (4 kHz latch into the FIFO), the
// 200 Hz GPIO edge, a cycle counter derived from virtual time, the motion-controller UART with byte
// timing and the emulated controller behind it, the host link, the flash and a watchdog, all behind
// the hal::Board interfaces the firmware uses (docs/hal.md).
//
// Execution model: firmware code costs no virtual time except its HAL accesses (EMIF word, UART,
// flash operation costs below) and injected stalls. An ISR runs when the GPIO edge event fires and
// interrupts are enabled - from wait_for_interrupt() or preempting a background HAL access (a flash
// erase, say). An edge that arrives while the ISR runs is latched and serviced right after it; a
// second one in that time is lost (counted), as on the real GPIO.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "hal/hal.h"
#include "hal_emu/emu_flash.h"
#include "hal_emu/fpga_model.h"
#include "hal_emu/motion_controller.h"
#include "hal_emu/virtual_clock.h"

namespace rins::hal_emu {

struct BoardConfig {
  std::uint64_t latch_period_ns = 250'000;  // 4 kHz
  int frames_per_cycle = 20;                // GPIO edge every 20 latches (200 Hz)
  std::uint64_t edge_delay_ns = 2'000;      // edge after the cycle's last latch
  int fifo_depth = 64;
  std::uint32_t cpu_hz = 456'000'000;       // C6748
  std::uint64_t emif_access_ns = 60;        // one async EMIF 16-bit access
  std::uint64_t reg_access_ns = 20;
  std::uint32_t uart_baud = 115200;         // 8N1: 10 bit times per byte
  std::size_t uart_rx_fifo = 256;
  std::size_t uart_tx_fifo = 64;
  std::uint32_t flash_sector_size = 4096;
  // 64 x 4 KiB: parameter store, replay counter, boot state, two firmware image slots
  // (app::flash_layout, docs/firmware.md "Flash layout").
  std::uint32_t flash_sectors = 64;
  std::uint32_t flash_page = 256;
  MotionControllerConfig motion;
};

// Flash images of the first emulated board (16 sectors, parameter store only) are still accepted by
// the tools: extended with erased sectors, nothing stored is lost.
constexpr std::uint32_t kFlashSectorsV1 = 16;

struct BoardFaults {
  std::set<std::uint64_t> lost_edges;                  // edge index k never reaches the CPU
  std::map<std::uint64_t, std::uint64_t> isr_stall_ns; // edge index k: ISR stalled this long
  std::vector<std::pair<std::uint64_t, std::vector<std::uint8_t>>> uart_garbage;  // (t_ns, bytes) into RX
  std::uint64_t power_cut_ns = UINT64_MAX;             // board (and flash) lose power at this time
  std::uint64_t uart_rx_drop_from_ns = UINT64_MAX;     // bytes toward the DSP lost in [from, to)
  std::uint64_t uart_rx_drop_to_ns = 0;
};

struct BoardCounters {
  std::uint64_t edges = 0, isr_runs = 0, edges_lost_pending = 0, edges_lost_fault = 0;
  std::uint64_t uart_rx_bytes = 0, uart_rx_dropped = 0, uart_tx_bytes = 0, uart_rx_overruns = 0, uart_tx_refused = 0;
  std::uint64_t watchdog_resets = 0;
  std::uint64_t max_isr_ns = 0;
};

class EmuBoard {
 public:
  explicit EmuBoard(const BoardConfig& cfg = BoardConfig());
  ~EmuBoard();
  EmuBoard(const EmuBoard&) = delete;
  EmuBoard& operator=(const EmuBoard&) = delete;

  hal::Board& hal() { return *hal_; }
  VirtualClock& clock() { return clock_; }
  FpgaModel& fpga() { return fpga_; }
  EmuFlash& flash() { return flash_; }
  MotionController& motion_controller() { return *motion_; }
  BoardFaults& faults() { return faults_; }
  const BoardCounters& counters() const { return c_; }
  const BoardConfig& config() const { return cfg_; }

  // Frames and (optional, in-process) gimbal. Call before start().
  void set_frame_source(FrameSource* src) { fpga_.set_source(src); }
  void set_motion_sink(MotionSink* sink);
  // Schedules the latch, edges and injected events; the board runs as the firmware waits.
  void start();
  // Stops at virtual time t (wait_for_interrupt returns false afterwards).
  void stop_at(std::uint64_t t_ns);
  bool shut_down() const { return shut_down_; }
  // The board's ISR-time accounting (what the emulator saw, independent of the firmware's own).
  // Host side of the link.
  void host_send(const std::uint8_t* data, std::size_t len);
  std::vector<std::uint8_t> host_receive();

  // Advances virtual time by ns (HAL access cost), servicing events and preempting interrupts.
  void charge(std::uint64_t ns) {
    const std::uint64_t target = clock_.now_ns() + ns;
    if (target < clock_.next_event_ns()) {  // no event in between: time only moves
      clock_.run_until(target);
      return;
    }
    charge_events(target);
  }

 private:
  class Impl;
  friend class Impl;
  void charge_events(std::uint64_t target_ns);
  static void latch_trampoline(void* self);
  void on_latch();
  void on_edge();
  void dispatch_irq();
  void uart_tx_kick();
  void uart_deliver_rx(std::uint8_t b);
  void reply_to_dsp(const std::uint8_t* data, std::size_t len);

  BoardConfig cfg_;
  VirtualClock clock_;
  FpgaModel fpga_;
  EmuFlash flash_;
  std::unique_ptr<MotionController> motion_;
  BoardFaults faults_;
  BoardCounters c_;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<hal::Board> hal_;

  hal::IrqHandler handler_ = nullptr;
  void* handler_ctx_ = nullptr;
  bool irq_enabled_ = false;
  bool irq_locked_ = false;
  bool in_isr_ = false;
  bool irq_pending_ = false;
  std::uint64_t edge_index_ = 0;
  std::uint64_t current_edge_ = 0;
  std::uint64_t stall_due_ns_ = 0;  // stall to apply at the ISR's first EMIF access
  std::uint64_t latch_index_ = 0;
  bool started_ = false;
  bool shut_down_ = false;
  std::uint64_t stop_ns_ = UINT64_MAX;
  // UART
  std::deque<std::uint8_t> uart_tx_;  // DSP -> controller, waiting to be shifted out
  bool uart_tx_busy_ = false;
  std::deque<std::uint8_t> uart_rx_;  // controller -> DSP, received
  std::uint64_t uart_line_free_ns_ = 0;  // RX line busy until (serialises reply bytes)
  std::uint32_t uart_rx_errors_ = 0;
  // host link
  std::deque<std::uint8_t> host_rx_, host_tx_;
  // watchdog
  std::uint64_t wdt_timeout_ns_ = 0, wdt_deadline_ns_ = UINT64_MAX, wdt_generation_ = 0;
  bool wdt_running_ = false, wdt_caused_reset_ = false;
};

}  // namespace rins::hal_emu
