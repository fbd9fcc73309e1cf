#include "app/key_store.h"

#include "common/crc32.h"
#include "link/dev_key.h"
#include "link/wire.h"

namespace rins {
namespace app {

namespace {
constexpr std::uint16_t kKeyFormat = 1;
constexpr std::uint32_t kCrcAt = kKeyRecordBytes - 4;
bool newer(std::uint32_t a, std::uint32_t b) { return static_cast<std::uint32_t>(a - b) - 1u < 0x7FFFFFFFu; }
std::uint32_t seq_of(const std::uint8_t rec[kKeyRecordBytes]) {
  link::Reader r(rec + 8, 4);
  return r.u32();
}
}  // namespace

bool KeyStore::read_copy(int i, std::uint8_t rec[kKeyRecordBytes], StoreStatus* st) {
  const std::uint32_t addr = (first_ + static_cast<std::uint32_t>(i)) * flash_.sector_size();
  const hal::FlashStatus fs = flash_.read(addr, rec, kKeyRecordBytes);
  if (fs != hal::FlashStatus::kOk) {
    *st = fs == hal::FlashStatus::kPowerLost ? StoreStatus::kPowerLost : StoreStatus::kFlashError;
    return false;
  }
  link::Reader r(rec, kKeyRecordBytes);
  const std::uint32_t magic = r.u32();
  const std::uint16_t format = r.u16();
  const std::uint16_t len = r.u16();
  link::Reader c(rec + kCrcAt, 4);
  return magic == kKeyMagic && format == kKeyFormat && len >= link::kMinAuthKeyBytes &&
         len <= link::kMaxAuthKeyBytes && c.u32() == crc32(rec, kCrcAt);
}

int KeyStore::scan(std::uint8_t rec[kKeyRecordBytes], StoreStatus* st) {
  *st = StoreStatus::kOk;
  if (flash_.sector_size() < kKeyRecordBytes || first_ + 2u > flash_.sector_count()) {
    *st = StoreStatus::kBadGeometry;
    return -1;
  }
  std::uint8_t r[2][kKeyRecordBytes];
  bool v[2];
  for (int i = 0; i < 2; ++i) {
    v[i] = read_copy(i, r[i], st);
    if (*st != StoreStatus::kOk) return -1;
  }
  int best = -1;
  if (v[0] && v[1]) best = newer(seq_of(r[1]), seq_of(r[0])) ? 1 : 0;
  else if (v[0]) best = 0;
  else if (v[1]) best = 1;
  if (best >= 0)
    for (std::uint32_t k = 0; k < kKeyRecordBytes; ++k) rec[k] = r[best][k];
  return best;
}

StoreStatus KeyStore::load(std::uint8_t key[link::kMaxAuthKeyBytes], std::size_t* len) {
  std::uint8_t rec[kKeyRecordBytes];
  StoreStatus st;
  const int best = scan(rec, &st);
  if (st != StoreStatus::kOk) return st;
  if (best < 0) return StoreStatus::kEmpty;
  link::Reader r(rec + 6, 2);
  *len = r.u16();
  for (std::size_t k = 0; k < link::kMaxAuthKeyBytes; ++k) key[k] = k < *len ? rec[12 + k] : 0u;
  return StoreStatus::kOk;
}

StoreStatus KeyStore::save(const std::uint8_t* key, std::size_t len) {
  ++saves_;
  std::uint8_t rec[kKeyRecordBytes] = {};
  StoreStatus st;
  if (len < link::kMinAuthKeyBytes || len > link::kMaxAuthKeyBytes) {
    ++save_failures_;
    return StoreStatus::kFlashError;
  }
  const int best = scan(rec, &st);
  if (st != StoreStatus::kOk) {
    ++save_failures_;
    return st;
  }
  const std::uint32_t seq = best < 0 ? 1u : seq_of(rec) + 1u;
  link::Writer w(rec, kKeyRecordBytes);
  w.u32(kKeyMagic);
  w.u16(kKeyFormat);
  w.u16(static_cast<std::uint16_t>(len));
  w.u32(seq);
  for (std::size_t k = 0; k < link::kMaxAuthKeyBytes; ++k) w.u8(k < len ? key[k] : 0u);
  w.u32(crc32(rec, kCrcAt));
  const int target = best == 0 ? 1 : 0;  // never overwrite the newest valid copy
  st = program_record(flash_, first_ + static_cast<std::uint32_t>(target), rec, kKeyRecordBytes);
  std::uint8_t back[kKeyRecordBytes];
  if (st == StoreStatus::kOk && (!read_copy(target, back, &st) || seq_of(back) != seq)) {
    if (st == StoreStatus::kOk) st = StoreStatus::kFlashError;
  }
  if (st != StoreStatus::kOk) ++save_failures_;
  return st;
}

}  // namespace app
}  // namespace rins
