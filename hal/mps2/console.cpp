#include "console.h"

#include "board.h"
#include "semihost.h"

namespace rins {
namespace mps2 {

void uart_init() {
  reg32(kUart0Base + kUartBauddiv) = kSysClkHz / 115200u;
  reg32(kUart0Base + kUartCtrl) = 1u;  // TX enable
}

void uart_putc(char c) {
  // Bounded wait for the TX buffer (QEMU's model is never full; hardware drains at the baud rate).
  for (std::uint32_t i = 0; i < 100000u && (reg32(kUart0Base + kUartState) & 1u) != 0u; ++i) {
  }
  reg32(kUart0Base + kUartData) = static_cast<std::uint8_t>(c);
}

void Console::put(char c) {
  if (n_ == kCap) flush();
  buf_[n_++] = c;
}

Console& Console::str(const char* s) {
  for (std::size_t i = 0; s[i] != '\0' && i < 1024u; ++i) put(s[i]);
  return *this;
}

Console& Console::u64(std::uint64_t v) {
  char tmp[21];
  int k = 0;
  do {
    tmp[k++] = static_cast<char>('0' + static_cast<int>(v % 10u));
    v /= 10u;
  } while (v != 0u && k < 20);
  while (k > 0) put(tmp[--k]);
  return *this;
}

Console& Console::i64(std::int64_t v) {
  if (v < 0) {
    put('-');
    // Negate in unsigned arithmetic (no overflow for INT64_MIN).
    return u64(0u - static_cast<std::uint64_t>(v));
  }
  return u64(static_cast<std::uint64_t>(v));
}

Console& Console::hex32(std::uint32_t v) {
  static const char kDigits[] = "0123456789abcdef";
  put('0');
  put('x');
  for (int s = 28; s >= 0; s -= 4) put(kDigits[(v >> s) & 0xFu]);
  return *this;
}

Console& Console::hex64(std::uint64_t v) {
  static const char kDigits[] = "0123456789abcdef";
  put('0');
  put('x');
  for (int s = 60; s >= 0; s -= 4) put(kDigits[(v >> s) & 0xFu]);
  return *this;
}

Console& Console::f64(double v, int decimals) {
  if (decimals < 0) decimals = 0;
  if (decimals > 9) decimals = 9;
  if (!(v == v)) return str("nan");
  if (v < 0.0) {
    put('-');
    v = -v;
  }
  if (v >= 1e18) return str("inf");
  std::uint64_t scale = 1u;
  for (int i = 0; i < decimals; ++i) scale *= 10u;
  const std::uint64_t whole = static_cast<std::uint64_t>(v);
  const double frac = v - static_cast<double>(whole);
  std::uint64_t f = static_cast<std::uint64_t>(frac * static_cast<double>(scale) + 0.5);
  std::uint64_t w = whole;
  if (f >= scale) {  // rounding carried into the integer part
    f -= scale;
    ++w;
  }
  u64(w);
  if (decimals > 0) {
    put('.');
    char tmp[10];
    for (int i = decimals - 1; i >= 0; --i) {
      tmp[i] = static_cast<char>('0' + static_cast<int>(f % 10u));
      f /= 10u;
    }
    for (int i = 0; i < decimals; ++i) put(tmp[i]);
  }
  return *this;
}

void Console::flush() {
  buf_[n_] = '\0';
  for (std::size_t i = 0; i < n_; ++i) uart_putc(buf_[i]);
  if (mirror_) semihost::write0(buf_);
  n_ = 0;
}

}  // namespace mps2
}  // namespace rins
