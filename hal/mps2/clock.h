// Time on the Cortex-M7 port.
//
// SysTick runs from the CPU clock (25 MHz on mps2-an500). Two uses:
//  - tick_200hz_start(): SysTick as the 200 Hz navigation-cycle interrupt (reload 125000 - 1), the
//    role the FPGA's 200 Hz edge (GPIO bank interrupt on the C6748 board) plays on real hardware;
//  - stamp_start()/stamp(): SysTick free-running over its 24-bit range as a time-stamp counter for
//    the timing measurements. Under QEMU with `-icount shift=S` the virtual clock advances exactly
//    2^S ns per executed instruction, so a SysTick difference is an instruction count:
//    instructions = ticks * (1e9 / 25e6) / 2^S  (see docs/timing.md). DWT CYCCNT would be the
//    natural counter on silicon but QEMU 7.2 does not model the DWT (reads as zero; the selftest
//    image checks and reports it).
#pragma once

#include <cstdint>

namespace rins {
namespace mps2 {

constexpr std::uint32_t kSysTickMask = 0x00FFFFFFu;

// 200 Hz interrupt: SysTick_Handler increments tick_count() and calls the hook, if any.
using TickHook = void (*)();
void tick_200hz_start(TickHook hook);
void tick_stop();
std::uint32_t tick_count();

// Free-running counter (no interrupt): stamp() values are 24-bit, counting UP here (SysTick counts
// down; stamp() returns the complement), so elapsed = (b - a) & kSysTickMask.
void stamp_start();
inline std::uint32_t stamp() {
  return (~*reinterpret_cast<volatile std::uint32_t*>(static_cast<std::uintptr_t>(0xE000E018u))) &
         kSysTickMask;
}
inline std::uint32_t stamp_elapsed(std::uint32_t a, std::uint32_t b) {
  return (b - a) & kSysTickMask;
}

// DWT cycle counter: enables it and returns true when it counts (it does on silicon, not in QEMU).
bool dwt_cyccnt_works();

}  // namespace mps2
}  // namespace rins
