// ARM MPS2 AN500 (Cortex-M7) as modelled by QEMU's mps2-an500 machine: the registers the rins
// Cortex-M7 port uses. Addresses: ARM "AN500 Example Cortex-M7 Subsystem for MPS2+" application note
// (memory map, CMSDK APB peripherals) and the ARMv7-M Architecture Reference Manual (System Control
// Space); cross-checked against QEMU's `info mtree` for this machine (docs/target.md).
#pragma once

#include <cstdint>

namespace rins {
namespace mps2 {

// Clocks. QEMU's mps2 boards run SYSCLK (CPU clock, SysTick with CLKSOURCE=1, APB timers and UART
// PCLK) at 25 MHz; the real AN500 FPGA image is specified with the same 25 MHz.
constexpr std::uint32_t kSysClkHz = 25000000u;

// Memory (hal/mps2/mps2_an500.ld).
constexpr std::uint32_t kFlashBase = 0x00000000u;  // ZBT SSRAM1, 4 MiB, used as code memory
constexpr std::uint32_t kRamBase = 0x20000000u;    // ZBT SSRAM2/3, 4 MiB

// CMSDK APB UART0 (console).
constexpr std::uint32_t kUart0Base = 0x40004000u;
constexpr std::uint32_t kUartData = 0x000u;    // DATA: write = transmit byte
constexpr std::uint32_t kUartState = 0x004u;   // STATE: bit0 TX buffer full, bit1 RX buffer full
constexpr std::uint32_t kUartCtrl = 0x008u;    // CTRL: bit0 TX enable, bit1 RX enable
constexpr std::uint32_t kUartBauddiv = 0x010u; // BAUDDIV: PCLK / baud, >= 16

// ARMv7-M System Control Space.
constexpr std::uint32_t kSystCsr = 0xE000E010u;  // SysTick control/status
constexpr std::uint32_t kSystRvr = 0xE000E014u;  // SysTick reload value (24 bit)
constexpr std::uint32_t kSystCvr = 0xE000E018u;  // SysTick current value (counts down)
constexpr std::uint32_t kScbIcsr = 0xE000ED04u;  // interrupt control and state
constexpr std::uint32_t kScbVtor = 0xE000ED08u;  // vector table offset
constexpr std::uint32_t kScbShpr3 = 0xE000ED20u; // system handler priority 3 (SysTick, PendSV)
constexpr std::uint32_t kScbCcr = 0xE000ED14u;   // configuration and control (DIV_0_TRP, ...)
constexpr std::uint32_t kScbCfsr = 0xE000ED28u;  // configurable fault status
constexpr std::uint32_t kCpacr = 0xE000ED88u;    // coprocessor access control (CP10/CP11 = FPU)
constexpr std::uint32_t kFpccr = 0xE000EF34u;    // FP context control
constexpr std::uint32_t kDemcr = 0xE000EDFCu;    // debug exception and monitor control (TRCENA)
constexpr std::uint32_t kDwtCtrl = 0xE0001000u;  // DWT control (CYCCNTENA bit0)
constexpr std::uint32_t kDwtCyccnt = 0xE0001004u;// DWT cycle counter (not modelled by QEMU 7.2)

inline volatile std::uint32_t& reg32(std::uint32_t addr) {
  return *reinterpret_cast<volatile std::uint32_t*>(static_cast<std::uintptr_t>(addr));
}

}  // namespace mps2
}  // namespace rins
