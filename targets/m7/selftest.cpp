// Cortex-M7 boot self-test image (rins-m7-selftest.elf), run by tests/target under QEMU mps2-an500.
// Proves, on the emulated target: the image boots from the vector table, the FPU is enabled (CPACR)
// and computes IEEE double precision (bit patterns of correctly rounded results, which a
// single-precision or soft-float mix-up would not produce), SysTick delivers the 200 Hz interrupt,
// the SysTick time stamp counts, DWT CYCCNT is (not) modelled, and UART0 + semihosting output work.
// Exit status (semihosting SYS_EXIT_EXTENDED): 0 all checks passed, 1 a check failed.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "clock.h"
#include "console.h"
#include "semihost.h"
#include "startup.h"

namespace {

using rins::mps2::Console;

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// The compiler must not fold these: volatile inputs.
volatile double g_two = 2.0;
volatile double g_three = 3.0;
volatile double g_tenth = 0.1;
volatile double g_one = 1.0;
volatile std::uint32_t g_sink = 0;

int g_failures = 0;

void check_bits(Console& c, const char* what, double v, std::uint64_t expect) {
  const bool ok = bits(v) == expect;
  if (!ok) ++g_failures;
  c.str(ok ? "PASS " : "FAIL ").str(what).str(" = ").f64(v, 9).str(" bits ").hex64(bits(v)).str("\n");
  c.flush();
}

// Exactly 2 * n + 1 instructions: a counted loop of subs/bne (n >= 1), used to calibrate the
// SysTick time stamp against instructions under -icount.
__attribute__((noinline)) void spin_instructions(std::uint32_t n) {
  __asm__ volatile(
      "1: subs %0, %0, #1\n"
      "   bne 1b\n"
      : "+r"(n)
      :
      : "cc");
}

}  // namespace

int main() {
  rins::mps2::uart_init();
  Console c(true);
  c.str("rins Cortex-M7 selftest (mps2-an500)\n");
  c.flush();

  const std::uint32_t cpacr = rins::mps2::cpacr_value();
  const bool fpu_on = (cpacr & (0xFu << 20)) == (0xFu << 20);
  if (!fpu_on) ++g_failures;
  c.str(fpu_on ? "PASS " : "FAIL ").str("CPACR ").hex32(cpacr).str(" (CP10/CP11 full access)\n");
  c.flush();

  // Correctly rounded IEEE-754 binary64 results (sqrt and division are exact-rounded by the FPU).
  check_bits(c, "sqrt(2)", std::sqrt(g_two), 0x3FF6A09E667F3BCDull);
  check_bits(c, "1/3", g_one / g_three, 0x3FD5555555555555ull);
  check_bits(c, "0.1*3", g_tenth * g_three, 0x3FD3333333333334ull);
  // 1 + 2^-40 survives in double, not in float: a float-precision path would give exactly 1.
  const double tiny = std::ldexp(static_cast<double>(g_one), -40);
  check_bits(c, "1+2^-40", g_one + tiny, 0x3FF0000000001000ull);
  // sin(1) from newlib's libm (fdlibm): the correctly rounded value 0.8414709848078965.
  check_bits(c, "sin(1)", std::sin(static_cast<double>(g_one)), 0x3FEAED548F090CEEull);

  const bool dwt = rins::mps2::dwt_cyccnt_works();
  c.str("INFO DWT CYCCNT ").str(dwt ? "counts" : "does not count (not modelled)").str("\n");
  c.flush();

  // Time stamp calibration: elapsed SysTick ticks over a loop of a known instruction count.
  rins::mps2::stamp_start();
  const std::uint32_t n_loop = 100000u;
  const std::uint32_t t0 = rins::mps2::stamp();
  const std::uint32_t t1 = rins::mps2::stamp();
  spin_instructions(n_loop);
  const std::uint32_t t2 = rins::mps2::stamp();
  c.str("STAMP empty ").u64(rins::mps2::stamp_elapsed(t0, t1)).str(" loop_instructions ")
      .u64(2u * n_loop + 1u).str(" ticks ").u64(rins::mps2::stamp_elapsed(t1, t2)).str("\n");
  c.flush();

  // 200 Hz SysTick interrupt: wait (WFI) for 10 ticks, bounded by a loop count.
  rins::mps2::tick_200hz_start(nullptr);
  std::uint32_t waits = 0;
  while (rins::mps2::tick_count() < 10u && waits < 1000000u) {
    __asm__ volatile("wfi");
    ++waits;
  }
  rins::mps2::tick_stop();
  const bool ticks_ok = rins::mps2::tick_count() == 10u;
  if (!ticks_ok) ++g_failures;
  c.str(ticks_ok ? "PASS " : "FAIL ").str("200 Hz SysTick interrupts ").u64(rins::mps2::tick_count())
      .str(" after ").u64(waits).str(" wfi\n");
  c.flush();

  c.str("INFO stack peak ").u64(rins::mps2::stack_peak_bytes()).str(" of ")
      .u64(rins::mps2::stack_size_bytes()).str(" bytes\n");
  c.str(g_failures == 0 ? "SELFTEST PASS\n" : "SELFTEST FAIL\n");
  c.flush();
  return g_failures == 0 ? 0 : 1;
}
