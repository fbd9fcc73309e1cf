#include "startup.h"

#include "board.h"
#include "console.h"
#include "semihost.h"

extern "C" {
extern std::uint32_t __data_start, __data_end, __data_load, __bss_start, __bss_end;
extern std::uint32_t __stack_limit, __stack_top;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void Reset_Handler();
void rins_c_start();
void SysTick_Handler();
void rins_fault_handler(std::uint32_t* frame, std::uint32_t exc_return);
void Default_Handler();
}

namespace {
constexpr std::uint32_t kStackPaint = 0xDEADBEEFu;
}

// Reset: FPU on first (CP10/CP11 full access; DSB/ISB so the next instruction sees it), then C.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler() {
  __asm__ volatile(
      "ldr r0, =0xE000ED88\n"
      "ldr r1, [r0]\n"
      "orr r1, r1, #(0xF << 20)\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "ldr r0, =__stack_top\n"
      "mov sp, r0\n"
      "b rins_c_start\n");
}

extern "C" __attribute__((noreturn, used)) void rins_c_start() {
  std::uint32_t* src = &__data_load;
  for (std::uint32_t* dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = &__bss_start; dst < &__bss_end;) *dst++ = 0u;
  // Paint the stack below the current frame (leave 256 bytes of margin for this function).
  std::uint32_t* sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* p = &__stack_limit; p < sp - 64; ++p) *p = kStackPaint;
  rins::mps2::reg32(rins::mps2::kScbVtor) = rins::mps2::kFlashBase;
  rins::mps2::reg32(rins::mps2::kScbCcr) |= (1u << 4);  // DIV_0_TRP: integer divide by 0 faults
  // No lazy FP stacking surprises: keep ASPEN/LSPEN at their reset values (automatic, lazy).
  const std::uint32_t n = static_cast<std::uint32_t>(__init_array_end - __init_array_start);
  for (std::uint32_t i = 0; i < n; ++i) __init_array_start[i]();
  const int status = main();
  rins::mps2::semihost::exit(status);
}

namespace rins {
namespace mps2 {

std::uint32_t stack_peak_bytes() {
  const std::uint32_t* p = &__stack_limit;
  while (p < &__stack_top && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

std::uint32_t stack_size_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(&__stack_limit));
}

std::uint32_t cpacr_value() { return reg32(kCpacr); }

}  // namespace mps2
}  // namespace rins

extern "C" void rins_fault_handler(std::uint32_t* frame, std::uint32_t exc_return) {
  std::uint32_t ipsr;
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  rins::mps2::Console c(true);
  c.str("FAULT exception ").u64(ipsr & 0x1FFu).str(" pc ").hex32(frame[6]).str(" lr ")
      .hex32(frame[5]).str(" cfsr ").hex32(rins::mps2::reg32(rins::mps2::kScbCfsr))
      .str(" exc_return ").hex32(exc_return).str("\n");
  c.flush();
  rins::mps2::semihost::exit(rins::mps2::kExitFault);
}

// Faults: pass the stacked frame (MSP or PSP per EXC_RETURN bit 2) to the C handler.
extern "C" __attribute__((naked)) void Default_Handler() {
  __asm__ volatile(
      "tst lr, #4\n"
      "ite eq\n"
      "mrseq r0, msp\n"
      "mrsne r0, psp\n"
      "mov r1, lr\n"
      "b rins_fault_handler\n");
}

// Vector table (ARMv7-M): initial MSP, 15 system exceptions, 32 external interrupts (unused).
using Vector = void (*)();
extern "C" __attribute__((section(".vectors"), used)) const Vector rins_vectors[16 + 32] = {
    reinterpret_cast<Vector>(&__stack_top),
    Reset_Handler,
    Default_Handler,  // NMI
    Default_Handler,  // HardFault
    Default_Handler,  // MemManage
    Default_Handler,  // BusFault
    Default_Handler,  // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    Default_Handler,  // SVCall
    Default_Handler,  // DebugMonitor
    nullptr,
    Default_Handler,  // PendSV
    SysTick_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler,
};
