// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320, init and final XOR 0xFFFFFFFF), the same
// value zlib's crc32() gives. Table in ROM, no heap; used by the FPGA frame check word, recordings,
// the parameter store and the link protocol.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {

// Continue a CRC over more bytes: crc32_update(crc32_update(0, a, n), b, m) == crc of a||b.
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t len);
inline std::uint32_t crc32(const void* data, std::size_t len) { return crc32_update(0u, data, len); }
// CRC of the bytes of n 16-bit words sent little-endian (the EMIF window's order): equals crc32() of
// those bytes on any host, no byte buffer. Two equal variants: slicing-by-4 with one table pointer
// each (Thumb-2: a lookup is extract + indexed load + eor; ~14 instructions per word pair) and
// slicing-by-8 (shorter dependency chain, faster where registers and addressing modes allow: x86-64).
std::uint32_t crc32_words16_slice4(const std::uint16_t* words, std::size_t n);
std::uint32_t crc32_words16_slice8(const std::uint16_t* words, std::size_t n);
// crc32_words16 continued: the CRC of prefix||words from the CRC of the prefix (crc32_update's
// convention), for a fixed number of words N (slicing-by-4, unrolled: no loop control; defined for
// the N the firmware uses, instantiated in crc32.cpp: N = 29, an FPGA frame's checked words after
// its sync word).
template <std::size_t N>
std::uint32_t crc32_words16_update(std::uint32_t crc, const std::uint16_t* words);
extern template std::uint32_t crc32_words16_update<29>(std::uint32_t crc, const std::uint16_t* words);
inline std::uint32_t crc32_words16(const std::uint16_t* words, std::size_t n) {
#if defined(__thumb__)
  return crc32_words16_slice4(words, n);
#else
  return crc32_words16_slice8(words, n);
#endif
}

}  // namespace rins
