// Little-endian, bounds-checked byte writer/reader for link payloads (heap-free). A write or read past
// the end sets ok() false and does nothing else, so a parser checks ok() once at the end.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace rins {
namespace link {

class Writer {
 public:
  Writer(std::uint8_t* buf, std::size_t cap) : buf_(buf), cap_(cap) {}
  void u8(std::uint8_t v) { bytes(&v, 1); }
  void u16(std::uint16_t v) {
    std::uint8_t b[2] = {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8)};
    bytes(b, 2);
  }
  void u32(std::uint32_t v) {
    std::uint8_t b[4];
    for (int i = 0; i < 4; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
    bytes(b, 4);
  }
  void u64(std::uint64_t v) {
    std::uint8_t b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<std::uint8_t>(v >> (8 * i));
    bytes(b, 8);
  }
  void f32(float v) {
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    u32(u);
  }
  void f64(double v) {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    u64(u);
  }
  void bytes(const void* p, std::size_t n) {
    if (!ok_ || n > cap_ - len_) {
      ok_ = false;
      return;
    }
    if (n > 0) std::memcpy(buf_ + len_, p, n);
    len_ += n;
  }
  bool ok() const { return ok_; }
  std::size_t size() const { return len_; }

 private:
  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
  bool ok_ = true;
};

class Reader {
 public:
  Reader(const std::uint8_t* buf, std::size_t len) : buf_(buf), len_(len) {}
  std::uint8_t u8() {
    std::uint8_t v = 0;
    bytes(&v, 1);
    return v;
  }
  std::uint16_t u16() {
    std::uint8_t b[2] = {0, 0};
    bytes(b, 2);
    return static_cast<std::uint16_t>(b[0] | (b[1] << 8));
  }
  std::uint32_t u32() {
    std::uint8_t b[4] = {0, 0, 0, 0};
    bytes(b, 4);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(b[i]) << (8 * i);
    return v;
  }
  std::uint64_t u64() {
    std::uint8_t b[8] = {0};
    bytes(b, 8);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(b[i]) << (8 * i);
    return v;
  }
  float f32() {
    const std::uint32_t u = u32();
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  double f64() {
    const std::uint64_t u = u64();
    double v;
    std::memcpy(&v, &u, 8);
    return v;
  }
  void bytes(void* p, std::size_t n) {
    if (!ok_ || n > len_ - pos_) {
      ok_ = false;
      return;
    }
    if (n > 0) std::memcpy(p, buf_ + pos_, n);
    pos_ += n;
  }
  const std::uint8_t* cursor() const { return buf_ + pos_; }
  void skip(std::size_t n) {
    if (!ok_ || n > len_ - pos_) {
      ok_ = false;
      return;
    }
    pos_ += n;
  }
  std::size_t remaining() const { return len_ - pos_; }
  bool ok() const { return ok_; }
  // True when everything was consumed without error (a payload with trailing bytes is malformed).
  bool done() const { return ok_ && pos_ == len_; }

 private:
  const std::uint8_t* buf_;
  std::size_t len_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace link
}  // namespace rins
