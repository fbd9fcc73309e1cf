// Console output for the Cortex-M7 port: CMSDK UART0 (QEMU: -serial) and, optionally, the semihosting
// console. Heap-free formatting of integers, hex and doubles (no printf: newlib's stdio allocates).
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace mps2 {

// Enables UART0 transmit at 115200 baud (BAUDDIV = 25 MHz / 115200).
void uart_init();
void uart_putc(char c);

// A line buffer written to UART0 (and to the semihosting console when mirror is set) on flush().
class Console {
 public:
  explicit Console(bool mirror_semihost) : mirror_(mirror_semihost) {}
  Console& str(const char* s);
  Console& u64(std::uint64_t v);
  Console& i64(std::int64_t v);
  Console& hex32(std::uint32_t v);
  Console& hex64(std::uint64_t v);
  // Fixed-point decimal with `decimals` digits after the point (0..9), rounded; |v| < 1e18.
  Console& f64(double v, int decimals);
  void flush();  // writes and empties the buffer

 private:
  void put(char c);
  static constexpr std::size_t kCap = 240;
  char buf_[kCap + 1] = {};
  std::size_t n_ = 0;
  bool mirror_;
};

}  // namespace mps2
}  // namespace rins
