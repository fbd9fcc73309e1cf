#include "app/param_store.h"

#include <cstring>

#include "common/crc32.h"

namespace rins {
namespace app {

namespace {
void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
std::uint16_t get16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
void putd(std::uint8_t* p, double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  put32(p, static_cast<std::uint32_t>(u & 0xFFFFFFFFu));
  put32(p + 4, static_cast<std::uint32_t>(u >> 32));
}
double getd(const std::uint8_t* p) {
  const std::uint64_t u = static_cast<std::uint64_t>(get32(p)) | (static_cast<std::uint64_t>(get32(p + 4)) << 32);
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
bool newer(std::uint32_t a, std::uint32_t b) { return static_cast<std::uint32_t>(a - b) - 1u < 0x7FFFFFFFu; }
}  // namespace

void ParamStore::encode(const ImuParams& p, const ParamMeta& m, std::uint32_t seq,
                        std::uint8_t out[kParamRecordBytes]) {
  put32(out + 0, kParamMagic);
  put16(out + 4, kParamFormat);
  put16(out + 6, static_cast<std::uint16_t>(kParamPayloadBytes));
  put32(out + 8, seq);
  std::uint8_t* q = out + 12;
  putd(q, m.estimate_time_s);
  putd(q + 8, m.duration_s);
  put32(q + 16, m.source);
  put32(q + 20, m.run_count);
  for (int i = 0; i < kNumImuParams; ++i) putd(q + 24 + 8 * i, imu_param_si(p, i));
  put32(out + 12 + kParamPayloadBytes, crc32(out, 12 + kParamPayloadBytes));
}

bool ParamStore::decode(const std::uint8_t in[kParamRecordBytes], StoredParams* out) {
  if (get32(in) != kParamMagic || get16(in + 4) != kParamFormat || get16(in + 6) != kParamPayloadBytes) return false;
  if (get32(in + 12 + kParamPayloadBytes) != crc32(in, 12 + kParamPayloadBytes)) return false;
  StoredParams s;
  s.seq = get32(in + 8);
  const std::uint8_t* q = in + 12;
  s.meta.estimate_time_s = getd(q);
  s.meta.duration_s = getd(q + 8);
  s.meta.source = get32(q + 16);
  s.meta.run_count = get32(q + 20);
  for (int i = 0; i < kNumImuParams; ++i) imu_param_si(s.params, i) = getd(q + 24 + 8 * i);
  *out = s;
  return true;
}

bool ParamStore::read_slot(int i, StoredParams* out, StoreStatus* st) {
  std::uint8_t buf[kParamRecordBytes];
  const std::uint32_t addr = (first_ + static_cast<std::uint32_t>(i)) * flash_.sector_size();
  const hal::FlashStatus fs = flash_.read(addr, buf, kParamRecordBytes);
  if (fs != hal::FlashStatus::kOk) {
    *st = fs == hal::FlashStatus::kPowerLost ? StoreStatus::kPowerLost : StoreStatus::kFlashError;
    return false;
  }
  const bool ok = decode(buf, out);
  if (!ok) ++c_.invalid_slots_seen;
  return ok;
}

int ParamStore::scan(StoredParams* newest, StoreStatus* st) {
  *st = StoreStatus::kOk;
  if (flash_.sector_size() < kParamRecordBytes || first_ + 2 > flash_.sector_count()) {
    *st = StoreStatus::kBadGeometry;
    return -1;
  }
  StoredParams s[2];
  bool v[2];
  for (int i = 0; i < 2; ++i) {
    v[i] = read_slot(i, &s[i], st);
    if (*st != StoreStatus::kOk) return -1;
  }
  valid_copies_ = (v[0] ? 1 : 0) + (v[1] ? 1 : 0);
  int best = -1;
  if (v[0] && v[1]) best = newer(s[1].seq, s[0].seq) ? 1 : 0;
  else if (v[0]) best = 0;
  else if (v[1]) best = 1;
  if (best >= 0) *newest = s[best];
  return best;
}

StoreStatus ParamStore::load(StoredParams* out) {
  ++c_.loads;
  StoreStatus st;
  const int best = scan(out, &st);
  if (st != StoreStatus::kOk) return st;
  return best < 0 ? StoreStatus::kEmpty : StoreStatus::kOk;
}

StoreStatus program_record(hal::Flash& flash, std::uint32_t sector, const std::uint8_t* rec, std::uint32_t len) {
  hal::FlashStatus fs = flash.erase_sector(sector);
  const std::uint32_t page = flash.max_program_bytes() == 0 ? 1u : flash.max_program_bytes();
  const std::uint32_t base = sector * flash.sector_size();
  for (std::uint32_t off = 0; fs == hal::FlashStatus::kOk && off < len; off += page) {
    const std::uint32_t n = len - off < page ? len - off : page;
    fs = flash.program(base + off, rec + off, n);
  }
  if (fs == hal::FlashStatus::kOk) return StoreStatus::kOk;
  return fs == hal::FlashStatus::kPowerLost ? StoreStatus::kPowerLost : StoreStatus::kFlashError;
}

StoreStatus ParamStore::save(const ImuParams& p, const ParamMeta& meta) {
  ++c_.saves;
  StoredParams cur;
  StoreStatus st;
  const int best = scan(&cur, &st);
  if (st != StoreStatus::kOk) {
    ++c_.save_failures;
    return st;
  }
  const int target = best == 0 ? 1 : 0;  // never overwrite the newest valid copy
  const std::uint32_t seq = best < 0 ? 1u : cur.seq + 1u;
  std::uint8_t rec[kParamRecordBytes];
  encode(p, meta, seq, rec);
  st = program_record(flash_, first_ + static_cast<std::uint32_t>(target), rec, kParamRecordBytes);
  if (st != StoreStatus::kOk) {
    ++c_.save_failures;
    return st;
  }
  // Verify by reading back.
  StoredParams back;
  if (!read_slot(target, &back, &st) || back.seq != seq) {
    ++c_.save_failures;
    return st == StoreStatus::kOk ? StoreStatus::kFlashError : st;
  }
  valid_copies_ = best < 0 ? 1 : 2;
  return StoreStatus::kOk;
}

}  // namespace app
}  // namespace rins
