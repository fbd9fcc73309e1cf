#include "app/flash_log.h"

#include "common/crc32.h"

namespace rins {
namespace app {

namespace {
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
bool newer(std::uint32_t a, std::uint32_t b) { return static_cast<std::uint32_t>(a - b) - 1u < 0x7FFFFFFFu; }
}  // namespace

bool FlashLog::geometry_ok() {
  const std::uint32_t ss = flash_.sector_size();
  return ss >= kLogRecordBytes && ss % kLogRecordBytes == 0u && first_ + 2u <= flash_.sector_count() &&
         (flash_.max_program_bytes() == 0u || flash_.max_program_bytes() >= kLogRecordBytes);
}

bool FlashLog::scan(std::uint8_t out[kLogPayloadBytes]) {
  scanned_ = true;
  have_ = false;
  cur_ = 0;
  next_[0] = next_[1] = 0;
  if (!geometry_ok()) return false;
  const std::uint32_t per = flash_.sector_size() / kLogRecordBytes;
  for (int s = 0; s < 2; ++s) {
    const std::uint32_t base = (first_ + static_cast<std::uint32_t>(s)) * flash_.sector_size();
    for (std::uint32_t i = 0; i < per; ++i) {
      std::uint8_t r[kLogRecordBytes];
      if (flash_.read(base + i * kLogRecordBytes, r, kLogRecordBytes) != hal::FlashStatus::kOk) return false;
      bool erased = true;
      for (std::uint32_t k = 0; k < kLogRecordBytes; ++k) erased = erased && r[k] == 0xFFu;
      if (erased) continue;
      next_[s] = i + 1u;  // after the last programmed (or partly programmed) position
      if (get32(r) != magic_ || get32(r + 28) != crc32(r, 28)) continue;
      const std::uint32_t q = get32(r + 4);
      if (!have_ || newer(q, seq_)) {
        have_ = true;
        seq_ = q;
        cur_ = s;
        for (std::uint32_t k = 0; k < kLogPayloadBytes; ++k) out[k] = r[8 + k];
      }
    }
  }
  return have_;
}

bool FlashLog::load(std::uint8_t out[kLogPayloadBytes]) { return scan(out); }

bool FlashLog::append(const std::uint8_t payload[kLogPayloadBytes]) {
  if (!scanned_) {
    std::uint8_t tmp[kLogPayloadBytes];
    scan(tmp);
  }
  if (!geometry_ok()) {
    ++failures_;
    return false;
  }
  const std::uint32_t per = flash_.sector_size() / kLogRecordBytes;
  std::uint8_t r[kLogRecordBytes];
  const std::uint32_t seq = have_ ? seq_ + 1u : 1u;
  put32(r, magic_);
  put32(r + 4, seq);
  for (std::uint32_t k = 0; k < kLogPayloadBytes; ++k) r[8 + k] = payload[k];
  put32(r + 28, crc32(r, 28));
  // Bounded: at most two attempts (the current sector, then a freshly erased other one). The sector
  // with the newest record is never erased: only one switch per append.
  bool switched = false;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (next_[cur_] >= per) {
      if (switched) break;
      switched = true;
      const int other = 1 - cur_;
      if (flash_.erase_sector(first_ + static_cast<std::uint32_t>(other)) != hal::FlashStatus::kOk) break;
      next_[other] = 0;
      cur_ = other;
    }
    const std::uint32_t addr =
        (first_ + static_cast<std::uint32_t>(cur_)) * flash_.sector_size() + next_[cur_] * kLogRecordBytes;
    const hal::FlashStatus st = flash_.program(addr, r, kLogRecordBytes);
    ++next_[cur_];
    if (st == hal::FlashStatus::kPowerLost) break;
    if (st != hal::FlashStatus::kOk) {
      next_[cur_] = per;  // a position that cannot be programmed: move on to the other sector
      continue;
    }
    std::uint8_t back[kLogRecordBytes];
    if (flash_.read(addr, back, kLogRecordBytes) != hal::FlashStatus::kOk) break;
    bool same = true;
    for (std::uint32_t k = 0; k < kLogRecordBytes; ++k) same = same && back[k] == r[k];
    if (!same) {
      next_[cur_] = per;
      continue;
    }
    have_ = true;
    seq_ = seq;
    ++appends_;
    return true;
  }
  ++failures_;
  return false;
}

}  // namespace app
}  // namespace rins
