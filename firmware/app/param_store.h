// Calibration-parameter store in flash (docs/firmware.md "Parameter store").
// Two copies, each in its own sector (slot A = first_sector, slot B = first_sector + 1). A record:
//   off  size
//    0    4   magic 0x31535052 ("RPS1")
//    4    2   format version (1)
//    6    2   payload length (bytes)
//    8    4   sequence number (+1 per save, wrap-safe comparison)
//   12    P   payload: ParamMeta, then the 34 ImuParams values in imu_params.h order (double, SI)
//  12+P   4   CRC-32 (common/crc32.h) over bytes 0 .. 12+P-1
// Save: read both slots, pick the one that does NOT hold the newest valid record, erase its sector,
// program the record page by page (the CRC is in the last bytes programmed). A power cut at any point
// leaves the other slot untouched, so load() finds the old set (cut before the last byte) or the new
// one (after), never neither: a record counts only if magic, version, length and CRC all match.
#pragma once

#include <cstdint>

#include "common/imu_params.h"
#include "hal/hal.h"

namespace rins {
namespace app {

struct ParamMeta {
  double estimate_time_s = 0.0;  // filter time of the estimate
  double duration_s = 0.0;       // length of the calibration run that produced it
  std::uint32_t source = 0;      // 0 = prior / factory, 1 = online self-calibration
  std::uint32_t run_count = 0;   // self-calibration runs so far
};

struct StoredParams {
  ImuParams params;
  ParamMeta meta;
  std::uint32_t seq = 0;
};

enum class StoreStatus : std::uint8_t { kOk, kEmpty, kFlashError, kPowerLost, kBadGeometry };

struct StoreCounters {
  std::uint32_t loads = 0, saves = 0, save_failures = 0;
  std::uint32_t invalid_slots_seen = 0;  // slots that failed validation at a load/save scan
};

constexpr std::uint32_t kParamMagic = 0x31535052u;
constexpr std::uint16_t kParamFormat = 1;
constexpr std::uint32_t kParamPayloadBytes = 24 + 8 * kNumImuParams;
constexpr std::uint32_t kParamRecordBytes = 12 + kParamPayloadBytes + 4;

// The program step of a two-copy save (ParamStore, KeyStore): erases `sector` and programs the
// record rec[0..len) page by page from its start (the CRC, in the last bytes, is programmed last).
StoreStatus program_record(hal::Flash& flash, std::uint32_t sector, const std::uint8_t* rec, std::uint32_t len);

class ParamStore {
 public:
  explicit ParamStore(hal::Flash& flash, std::uint32_t first_sector = 0) : flash_(flash), first_(first_sector) {}
  // Newest valid copy -> *out. kEmpty when neither slot holds a valid record.
  StoreStatus load(StoredParams* out);
  // Writes a new copy with sequence (newest + 1) into the other slot.
  StoreStatus save(const ImuParams& p, const ParamMeta& meta);
  // Number of valid copies found by the last load()/save() scan (0..2).
  int valid_copies() const { return valid_copies_; }
  const StoreCounters& counters() const { return c_; }

  // Record (de)serialisation, exposed for tests.
  static void encode(const ImuParams& p, const ParamMeta& m, std::uint32_t seq, std::uint8_t out[kParamRecordBytes]);
  static bool decode(const std::uint8_t in[kParamRecordBytes], StoredParams* out);

 private:
  // Reads slot i; true if valid.
  bool read_slot(int i, StoredParams* out, StoreStatus* st);
  int scan(StoredParams* newest, StoreStatus* st);  // index of newest valid slot, -1 none
  hal::Flash& flash_;
  std::uint32_t first_;
  int valid_copies_ = 0;
  StoreCounters c_;
};

}  // namespace app
}  // namespace rins
