// The board's link key in flash (docs/firmware.md "Key store"), written by an authenticated KEY_SET.
// Two copies, each in its own sector (first_sector, first_sector + 1). A record:
//   off  size
//    0    4   magic 0x31594B52 ("RKY1")
//    4    2   format version (1)
//    6    2   key length (32..64 bytes)
//    8    4   sequence number (+1 per save, wrap-safe comparison)
//   12   64   key, zero-padded
//   76    4   CRC-32 (common/crc32.h) over bytes 0..75
// Save as app::ParamStore does (the save rule of param_store.h): the sector that does not hold the
// newest valid copy is erased and programmed, the other stays intact, so a power cut at any point
// leaves the old key or the new one, never neither. No valid copy: the key the image was built or
// first flashed with (LinkConfig::key) is in force. Firmware code: no heap, bounded.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/param_store.h"
#include "hal/hal.h"
#include "link/auth.h"
#include "link/dev_key.h"

namespace rins {
namespace app {

constexpr std::uint32_t kKeyMagic = 0x31594B52u;
constexpr std::uint32_t kKeyRecordBytes = 80;

class KeyStore {
 public:
  explicit KeyStore(hal::Flash& flash, std::uint32_t first_sector) : flash_(flash), first_(first_sector) {}
  // Newest valid key -> key (link::kMaxAuthKeyBytes bytes, zero-padded), *len. kEmpty when none.
  StoreStatus load(std::uint8_t key[link::kMaxAuthKeyBytes], std::size_t* len);
  // Stores a key of 32..64 bytes as the newest copy (kFlashError for another length).
  StoreStatus save(const std::uint8_t* key, std::size_t len);
  std::uint32_t saves() const { return saves_; }
  std::uint32_t save_failures() const { return save_failures_; }

 private:
  // Reads copy i into rec; true if valid.
  bool read_copy(int i, std::uint8_t rec[kKeyRecordBytes], StoreStatus* st);
  int scan(std::uint8_t rec[kKeyRecordBytes], StoreStatus* st);  // newest valid copy, -1 none
  hal::Flash& flash_;
  std::uint32_t first_;
  std::uint32_t saves_ = 0, save_failures_ = 0;
};

}  // namespace app
}  // namespace rins
