#include "clock.h"

#include "board.h"

namespace rins {
namespace mps2 {
namespace {
volatile std::uint32_t g_ticks = 0;
TickHook g_hook = nullptr;
}  // namespace

extern "C" void SysTick_Handler() {
  g_ticks = g_ticks + 1u;
  if (g_hook != nullptr) g_hook();
}

void tick_200hz_start(TickHook hook) {
  g_hook = hook;
  g_ticks = 0;
  reg32(kSystCsr) = 0u;
  reg32(kSystRvr) = kSysClkHz / 200u - 1u;  // 125000 ticks = 5 ms
  reg32(kSystCvr) = 0u;
  reg32(kSystCsr) = 0x7u;  // CLKSOURCE = CPU clock, TICKINT, ENABLE
}

void tick_stop() { reg32(kSystCsr) = 0u; }

std::uint32_t tick_count() { return g_ticks; }

void stamp_start() {
  reg32(kSystCsr) = 0u;
  reg32(kSystRvr) = kSysTickMask;
  reg32(kSystCvr) = 0u;
  reg32(kSystCsr) = 0x5u;  // CLKSOURCE = CPU clock, ENABLE, no interrupt
}

bool dwt_cyccnt_works() {
  reg32(kDemcr) = reg32(kDemcr) | (1u << 24);  // TRCENA
  reg32(kDwtCyccnt) = 0u;
  reg32(kDwtCtrl) = reg32(kDwtCtrl) | 1u;      // CYCCNTENA
  const std::uint32_t a = reg32(kDwtCyccnt);
  for (volatile int i = 0; i < 100; i = i + 1) {
  }
  const std::uint32_t b = reg32(kDwtCyccnt);
  return b != a;
}

}  // namespace mps2
}  // namespace rins
