// Start-up of the Cortex-M7 port: Reset_Handler enables the FPU (CPACR CP10/CP11 full access) before
// any floating-point instruction can run, copies .data, zeroes .bss, paints the stack, runs static
// constructors, calls main() and ends the program with main's return value via semihosting SYS_EXIT.
// Faults print their status registers and exit with kExitFault.
#pragma once

#include <cstdint>

namespace rins {
namespace mps2 {

constexpr int kExitFault = 3;

// Bytes of the main stack ever used (stack paint), valid any time after start-up.
std::uint32_t stack_peak_bytes();
std::uint32_t stack_size_bytes();
// CPACR as set by start-up (0x00F00000 when CP10/CP11 have full access).
std::uint32_t cpacr_value();

}  // namespace mps2
}  // namespace rins
