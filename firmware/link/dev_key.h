// The public development key of the link (docs/protocol.md section 4): SHA-256("rins development
// link key v1"). Anyone can compute it, so it authenticates nothing: a board accepts it only when
// built for development (CMake option RINS_DEVELOPMENT_BOARD, docs/firmware.md "Link service"), and
// both tools warn loudly whenever it is in use. Firmware code: no heap.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace link {

constexpr std::size_t kDevKeyBytes = 32;
constexpr std::size_t kMinAuthKeyBytes = 32;  // shorter keys (or none) authenticate nothing

void development_key(std::uint8_t out[kDevKeyBytes]);
bool is_development_key(const std::uint8_t* key, std::size_t key_len);

}  // namespace link
}  // namespace rins
