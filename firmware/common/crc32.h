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
// those bytes on any host. Slicing-by-8 over word pairs, no byte buffer.
std::uint32_t crc32_words16(const std::uint16_t* words, std::size_t n);

}  // namespace rins
