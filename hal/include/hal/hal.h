// The hardware abstraction the navigation firmware is written against (docs/hal.md).
//
// One abstract class per peripheral of the navigation board; a port (hal/emu: emulated board,
// hal/c6748: the TI DSP board) implements each. Firmware code rules apply: C++14, no heap, no RTTI,
// no exceptions. The destructors are protected and non-virtual on purpose: the firmware never deletes
// a peripheral through the interface, so no deleting destructor (and no operator delete) is pulled
// into the firmware image.
//
// Time: every time the firmware sees comes from CycleCounter (virtual time on the emulated board).
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace hal {

// ---- EMIF window to the FPGA ----------------------------------------------------------------
// 16-bit asynchronous EMIF bus; the register map is hal/fpga_regs.h. Every access is one bus cycle:
// reading the 32 words of a frame is 32 separate reads, so a frame can be torn if the FPGA updates
// the window between them (the frame's seq/seq_tail pair and its check word expose that).
class FpgaEmif {
 public:
  virtual std::uint16_t read16(std::uint16_t word_addr) = 0;
  virtual void write16(std::uint16_t word_addr, std::uint16_t value) = 0;
  // n consecutive words from first_addr, one bus cycle each, in address order: exactly n read16
  // calls (the default). A port may implement it with fewer calls through the interface; the bus
  // sees the same accesses.
  virtual void read_words16(std::uint16_t first_addr, std::uint16_t* out, std::uint16_t n) {
    for (std::uint16_t i = 0; i < n; ++i) out[i] = read16(static_cast<std::uint16_t>(first_addr + i));
  }

 protected:
  ~FpgaEmif() = default;
};

// ---- GPIO interrupt: the FPGA's 200 Hz cycle edge ------------------------------------------------
using IrqHandler = void (*)(void* context);

class CycleInterrupt {
 public:
  // Registers the handler called on every rising edge of the 200 Hz cycle signal (interrupt
  // context). One handler; a second call replaces it. Returns false if the port cannot attach.
  virtual bool attach(IrqHandler handler, void* context) = 0;
  virtual void enable() = 0;
  virtual void disable() = 0;

 protected:
  ~CycleInterrupt() = default;
};

// ---- Cycle / time counter -------------------------------------------------------------------------
// Free-running 32-bit CPU cycle counter (TSC low word on the C6748) that wraps; differences are taken
// in uint32_t, so an interval up to 2^32 cycles (9.4 s at 456 MHz) is measured exactly.
class CycleCounter {
 public:
  virtual std::uint32_t cycles() = 0;
  virtual std::uint32_t cycles_per_second() = 0;
  // Microseconds since power-on (64-bit, does not wrap in practice).
  virtual std::uint64_t uptime_us() = 0;

 protected:
  ~CycleCounter() = default;
};

// ---- Byte streams: the motion-controller UART and the host link -------------------------------------
// Non-blocking. write() queues up to len bytes and returns how many were accepted (the TX FIFO is
// bounded); read() returns up to max_len received bytes (0 when none).
class ByteStream {
 public:
  virtual std::size_t write(const std::uint8_t* data, std::size_t len) = 0;
  virtual std::size_t read(std::uint8_t* out, std::size_t max_len) = 0;
  // Receiver errors since the last call (framing, parity, RX overrun), clear on read.
  virtual std::uint32_t take_rx_errors() = 0;

 protected:
  ~ByteStream() = default;
};

// ---- Non-volatile storage (NOR flash) --------------------------------------------------------------
// Erase sets a whole sector to 0xFF. Program writes bytes into erased locations only: programming a
// byte that was programmed since the last erase is refused (kNotErased), as the emulated part does
// and as the real part's controller is configured to. Each erase() / program() is one operation; a
// power cut can interrupt any of them (the interrupted one leaves partial contents).
enum class FlashStatus : std::uint8_t { kOk, kRange, kNotErased, kPowerLost, kBusy };

class Flash {
 public:
  virtual std::uint32_t sector_size() = 0;    // bytes
  virtual std::uint32_t sector_count() = 0;
  virtual std::uint32_t max_program_bytes() = 0;  // largest single program() (one page)
  virtual FlashStatus erase_sector(std::uint32_t sector) = 0;
  virtual FlashStatus program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) = 0;
  virtual FlashStatus read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) = 0;

 protected:
  ~Flash() = default;
};

// ---- Watchdog ---------------------------------------------------------------------------------------
class Watchdog {
 public:
  virtual void start(std::uint32_t timeout_ms) = 0;
  virtual void kick() = 0;
  // True when the last reset was caused by the watchdog expiring.
  virtual bool caused_last_reset() = 0;

 protected:
  ~Watchdog() = default;
};

// ---- CPU: idle until the next interrupt ----------------------------------------------------------------
class Cpu {
 public:
  // Sleeps until an interrupt has been serviced (C6748: IDLE instruction). On the emulated board the
  // virtual clock jumps to the next hardware event. Returns false if the board has shut down (end of
  // emulated input, power cut); the firmware main loop then returns.
  virtual bool wait_for_interrupt() = 0;
  // Masks / unmasks interrupts (short critical sections in background code).
  virtual void irq_lock() = 0;
  virtual void irq_unlock() = 0;

 protected:
  ~Cpu() = default;
};

// Everything the firmware gets from a port, by reference.
struct Board {
  FpgaEmif& fpga;
  CycleInterrupt& cycle_irq;
  CycleCounter& clock;
  ByteStream& motion_uart;
  ByteStream& host_link;
  Flash& flash;
  Watchdog& watchdog;
  Cpu& cpu;
};

}  // namespace hal
}  // namespace rins
