// Append-only log of small fixed-size records in two flash sectors (the replay counter, the boot
// state): wear-friendly (one program per write, an erase only when a sector is full) and power-cut
// safe. A record:
//   off size
//    0   4   magic (per log)
//    4   4   sequence number (+1 per append)
//    8  20   payload
//   28   4   CRC-32 over bytes 0..27
// Load: the valid record with the highest sequence number in either sector. Append: program the next
// erased record position of the sector holding the newest record; when that sector is full, erase the
// other one and start there (the newest record stays intact until the new one is complete).
// Firmware code: no heap; every call is bounded (at most 2 x sector_size / 32 record reads).
#pragma once

#include <cstdint>

#include "hal/hal.h"

namespace rins {
namespace app {

constexpr std::uint32_t kLogRecordBytes = 32;
constexpr std::uint32_t kLogPayloadBytes = 20;

class FlashLog {
 public:
  FlashLog(hal::Flash& flash, std::uint32_t first_sector, std::uint32_t magic)
      : flash_(flash), first_(first_sector), magic_(magic) {}
  // Newest valid payload -> out; false when the log holds none (or the flash/geometry is unusable).
  bool load(std::uint8_t out[kLogPayloadBytes]);
  // Appends a record; false on a flash error (the previous newest record stays valid).
  bool append(const std::uint8_t payload[kLogPayloadBytes]);
  std::uint32_t appends() const { return appends_; }
  std::uint32_t failures() const { return failures_; }

 private:
  bool geometry_ok();
  bool scan(std::uint8_t out[kLogPayloadBytes]);
  hal::Flash& flash_;
  std::uint32_t first_;
  std::uint32_t magic_;
  bool scanned_ = false, have_ = false;
  std::uint32_t seq_ = 0;
  int cur_ = 0;                      // sector (0/1) holding the newest record
  std::uint32_t next_[2] = {0, 0};   // next record index to program per sector
  std::uint32_t appends_ = 0, failures_ = 0;
};

}  // namespace app
}  // namespace rins
