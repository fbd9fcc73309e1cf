// The rins navigation board (TI C6748 DSP + FPGA on EMIFA CS2 + SPI NOR flash + UART2 to the motion
// controller): register-level implementation of every hal/hal.h peripheral.
//
//   fpga        EMIFA CS2, 16-bit asynchronous: FPGA word address a is at 0x60000000 + 2 a; one
//               16-bit bus cycle per read16/write16 (hal::FpgaEmif contract).
//   cycle_irq   the FPGA's 200 Hz edge on a GPIO pin (rising-edge bank interrupt) -> DSP event
//               GPIO_BnINT -> INTMUX1 -> CPU INT4; the ISR clears INTSTAT and calls the handler.
//   clock       TSCL/TSCH, the C674x 64-bit time-stamp counter at the CPU clock (456 MHz).
//   motion_uart UART2, 8N1 at 115200 Bd, 16-byte FIFOs, polled (non-blocking reads/writes).
//   host_link   not on this board revision (the host link is a UART/CAN option): a null stream.
//   flash       SPI1 CS0 NOR flash (4 KiB sectors, 256-byte pages: W25Q-class command set).
//   watchdog    Timer64P1 in watchdog mode (AUXCLK 24 MHz).
//   cpu         IDLE until an interrupt; interrupt masking with _disable/_restore_interrupts.
// Builds only with TI's cl6x (toolchains/ti-c6000.cmake); the host compiles it for a syntax check.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/hal.h"

namespace rins {
namespace c6748 {

struct BoardConfig {
  int cycle_gpio_bank = 6;  // GP6[12]: the FPGA's 200 Hz line on the board schematic (example)
  int cycle_gpio_pin = 12;
  std::uint32_t uart_baud = 115200u;
  std::uint32_t flash_sectors = 64;   // parameter area: 64 x 4 KiB at flash_base
  std::uint32_t flash_base = 0x00F00000u;  // byte offset of the parameter area in the NOR
};

class EmifaFpga final : public hal::FpgaEmif {
 public:
  void init();  // PSC enable, CE2CFG timing for the FPGA
  std::uint16_t read16(std::uint16_t word_addr) override;
  void write16(std::uint16_t word_addr, std::uint16_t value) override;
};

class GpioCycleInterrupt final : public hal::CycleInterrupt {
 public:
  explicit GpioCycleInterrupt(const BoardConfig& cfg) : cfg_(cfg) {}
  bool attach(hal::IrqHandler handler, void* context) override;
  void enable() override;
  void disable() override;
  void service();  // called from the INT4 service routine

 private:
  const BoardConfig& cfg_;
  hal::IrqHandler handler_ = nullptr;
  void* context_ = nullptr;
};

class TscClock final : public hal::CycleCounter {
 public:
  void init();
  std::uint32_t cycles() override;
  std::uint32_t cycles_per_second() override;
  std::uint64_t uptime_us() override;
};

class Uart2Stream final : public hal::ByteStream {
 public:
  void init(std::uint32_t baud);
  std::size_t write(const std::uint8_t* data, std::size_t len) override;
  std::size_t read(std::uint8_t* out, std::size_t max_len) override;
  std::uint32_t take_rx_errors() override;

 private:
  std::uint32_t rx_errors_ = 0;
};

class NullStream final : public hal::ByteStream {
 public:
  std::size_t write(const std::uint8_t*, std::size_t len) override { return len; }
  std::size_t read(std::uint8_t*, std::size_t) override { return 0; }
  std::uint32_t take_rx_errors() override { return 0; }
};

class SpiNorFlash final : public hal::Flash {
 public:
  explicit SpiNorFlash(const BoardConfig& cfg) : cfg_(cfg) {}
  void init();
  std::uint32_t sector_size() override { return 4096u; }
  std::uint32_t sector_count() override { return cfg_.flash_sectors; }
  std::uint32_t max_program_bytes() override { return 256u; }
  hal::FlashStatus erase_sector(std::uint32_t sector) override;
  hal::FlashStatus program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) override;
  hal::FlashStatus read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) override;

 private:
  std::uint8_t xfer(std::uint8_t b, bool hold_cs);
  void command(std::uint8_t cmd, std::uint32_t addr, bool with_addr, bool hold_cs);
  bool wait_ready(std::uint32_t max_polls);
  const BoardConfig& cfg_;
};

class Timer64Watchdog final : public hal::Watchdog {
 public:
  void start(std::uint32_t timeout_ms) override;
  void kick() override;
  bool caused_last_reset() override;
  void latch_reset_cause();  // at boot, before start(): reads and clears WDFLAG

 private:
  bool last_reset_was_watchdog_ = false;
};

class DspCpu final : public hal::Cpu {
 public:
  bool wait_for_interrupt() override;
  void irq_lock() override;
  void irq_unlock() override;

 private:
  std::uint32_t saved_ = 0;
  int depth_ = 0;
};

// The whole board; one static instance (no heap). init() brings up clocks/pins/peripherals.
class C6748Board {
 public:
  explicit C6748Board(const BoardConfig& cfg = BoardConfig());
  void init();
  hal::Board& board() { return board_; }
  GpioCycleInterrupt& cycle_irq() { return irq_; }

 private:
  BoardConfig cfg_;
  EmifaFpga fpga_;
  GpioCycleInterrupt irq_;
  TscClock clock_;
  Uart2Stream uart_;
  NullStream host_;
  SpiNorFlash flash_;
  Timer64Watchdog wdog_;
  DspCpu cpu_;
  hal::Board board_;
};

}  // namespace c6748
}  // namespace rins
