#include "app/boot_slots.h"

#include "link/sha256.h"

namespace rins {
namespace app {

namespace {
constexpr std::uint32_t kBootMagic = 0x31534252u;  // "RBS1"
}

FlashLayout flash_layout(std::uint32_t sector_count) {
  FlashLayout l;
  if (sector_count >= 10u) {
    l.slot_sectors = (sector_count - 8u) / 2u;
    l.slot_sector[0] = 8u;
    l.slot_sector[1] = 8u + l.slot_sectors;
  }
  return l;
}

const char* boot_outcome_name(BootOutcome o) {
  switch (o) {
    case BootOutcome::kBuiltIn: return "built-in image";
    case BootOutcome::kActive: return "active slot";
    case BootOutcome::kTrial: return "new image on trial";
    case BootOutcome::kRolledBack: return "rolled back (the new image did not confirm itself)";
    case BootOutcome::kRejected: return "new image rejected (header or SHA-256 bad), not booted";
    case BootOutcome::kActiveCorrupt: return "active slot corrupt, built-in image";
  }
  return "?";
}

BootSlots::BootSlots(hal::Flash& flash, const FlashLayout& layout, const std::uint8_t* key, std::size_t key_len)
    : flash_(flash), layout_(layout), key_len_(0), log_(flash, layout.boot_sector, kBootMagic) {
  set_key(key, key_len);
}

void BootSlots::set_key(const std::uint8_t* key, std::size_t key_len) {
  key_len_ = key_len > link::kMaxAuthKeyBytes ? link::kMaxAuthKeyBytes : key_len;
  for (std::size_t i = 0; i < sizeof key_; ++i) key_[i] = i < key_len_ ? key[i] : 0u;
}

std::uint32_t BootSlots::slot_base(int slot) const {
  return layout_.slot_sector[slot == 1 ? 1 : 0] * flash_.sector_size();
}

std::uint32_t BootSlots::slot_capacity() const {
  const std::uint32_t bytes = layout_.slot_sectors * flash_.sector_size();
  return bytes > kSlotBodyOffset ? bytes - kSlotBodyOffset : 0u;
}

bool BootSlots::save_state() {
  std::uint8_t p[kLogPayloadBytes] = {};
  p[0] = state_.active;
  p[1] = state_.pending;
  p[2] = state_.trial;
  if (log_.append(p)) return true;
  ++c_.state_write_failures;
  return false;
}

bool BootSlots::verify(int slot, link::ImageHeader* h) {
  if (slot < 0 || slot > 1 || layout_.slot_sectors == 0u) return false;
  std::uint8_t hdr[kSlotTagOffset + link::kImageTagBytes];
  const std::uint32_t base = slot_base(slot);
  if (flash_.read(base, hdr, sizeof hdr) != hal::FlashStatus::kOk) return false;
  if (!link::decode_image_file_header(hdr, sizeof hdr, h)) return false;
  if (h->image_bytes == 0u || h->image_bytes > slot_capacity()) return false;
  link::Sha256 sha;
  link::ImageMac mac(key_, key_len_, *h);
  std::uint8_t buf[256];
  // Bounded: slot_capacity / 256 reads.
  for (std::uint32_t off = 0; off < h->image_bytes; off += sizeof buf) {
    const std::uint32_t n = h->image_bytes - off < sizeof buf ? h->image_bytes - off : static_cast<std::uint32_t>(sizeof buf);
    if (flash_.read(base + kSlotBodyOffset + off, buf, n) != hal::FlashStatus::kOk) return false;
    sha.update(buf, n);
    mac.update(buf, n);
  }
  std::uint8_t d[link::kSha256DigestBytes];
  sha.finish(d);
  std::uint8_t tag[link::kImageTagBytes];
  mac.finish(tag);
  const bool digest_ok = link::equal_ct(d, h->digest, link::kSha256DigestBytes);
  return link::equal_ct(tag, hdr + kSlotTagOffset, link::kImageTagBytes) && digest_ok;
}

BootOutcome BootSlots::boot(std::uint32_t builtin_version) {
  ++c_.boots;
  std::uint8_t p[kLogPayloadBytes];
  if (log_.load(p)) {
    state_.active = p[0] <= 1u ? p[0] : kNoSlot;
    state_.pending = p[1] <= 1u ? p[1] : kNoSlot;
    state_.trial = p[2] <= 1u ? p[2] : kNoSlot;
  }
  running_ = kNoSlot;
  running_version_ = builtin_version;
  BootOutcome out = BootOutcome::kBuiltIn;
  link::ImageHeader h;
  if (state_.pending != kNoSlot) {
    const std::uint8_t s = state_.pending;
    state_.pending = kNoSlot;
    if (verify(s, &h)) {
      state_.trial = s;
      save_state();
      ++c_.trials;
      running_ = s;
      running_version_ = h.fw_version;
      return BootOutcome::kTrial;
    }
    ++c_.rejected;
    state_.trial = kNoSlot;
    save_state();
    out = BootOutcome::kRejected;
  } else if (state_.trial != kNoSlot) {
    state_.trial = kNoSlot;  // booted once and never confirmed
    save_state();
    ++c_.rollbacks;
    out = BootOutcome::kRolledBack;
  }
  if (state_.active != kNoSlot) {
    if (verify(state_.active, &h)) {
      running_ = state_.active;
      running_version_ = h.fw_version;
      if (out == BootOutcome::kBuiltIn) out = BootOutcome::kActive;
    } else if (out == BootOutcome::kBuiltIn) {
      out = BootOutcome::kActiveCorrupt;
    }
  }
  return out;
}

bool BootSlots::confirm() {
  if (!trial()) return false;
  state_.active = state_.trial;
  state_.trial = kNoSlot;
  ++c_.confirms;
  return save_state();
}

bool BootSlots::stage_begin(const link::ImageHeader& h) {
  staging_ = -1;
  if (layout_.slot_sectors == 0u || trial()) return false;
  if (h.image_bytes == 0u || h.image_bytes > slot_capacity()) return false;
  int s = -1;  // neither the active (rollback target) nor the running slot
  for (int k = 0; k < 2 && s < 0; ++k)
    if (state_.active != static_cast<std::uint8_t>(k) && running_ != static_cast<std::uint8_t>(k)) s = k;
  if (s < 0) return false;
  // The slot's first sector holds the header: erased first, so an interrupted update never leaves
  // a slot that looks complete. The other sectors are erased as the body reaches them.
  if (flash_.erase_sector(layout_.slot_sector[s]) != hal::FlashStatus::kOk) return false;
  if (state_.pending == static_cast<std::uint8_t>(s)) {
    state_.pending = kNoSlot;
    save_state();
  }
  staging_ = s;
  erased_sectors_ = 1;
  staged_bytes_ = 0;
  return true;
}

bool BootSlots::stage_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) {
  if (staging_ < 0 || offset != staged_bytes_ || n > slot_capacity() - offset) return false;
  const std::uint32_t ss = flash_.sector_size();
  const std::uint32_t base = slot_base(staging_);
  const std::uint32_t end = kSlotBodyOffset + offset + static_cast<std::uint32_t>(n);
  // Bounded: n <= kFwChunkMax touches at most a few sectors.
  while (erased_sectors_ * ss < end && erased_sectors_ < layout_.slot_sectors) {
    if (flash_.erase_sector(layout_.slot_sector[staging_] + erased_sectors_) != hal::FlashStatus::kOk) return false;
    ++erased_sectors_;
  }
  const std::uint32_t page = flash_.max_program_bytes() == 0u ? 256u : flash_.max_program_bytes();
  for (std::uint32_t k = 0; k < n;) {
    const std::uint32_t len = static_cast<std::uint32_t>(n) - k < page ? static_cast<std::uint32_t>(n) - k : page;
    if (flash_.program(base + kSlotBodyOffset + offset + k, data + k, len) != hal::FlashStatus::kOk) return false;
    k += len;
  }
  staged_bytes_ += static_cast<std::uint32_t>(n);
  return true;
}

bool BootSlots::stage_commit(const link::ImageHeader& h, const std::uint8_t tag[link::kImageTagBytes]) {
  if (staging_ < 0 || staged_bytes_ != h.image_bytes) return false;
  std::uint8_t hdr[kSlotTagOffset + link::kImageTagBytes];
  if (link::encode_image_file_header(h, hdr) != link::kImageFileHeaderBytes) return false;
  for (std::size_t i = 0; i < link::kImageTagBytes; ++i) hdr[kSlotTagOffset + i] = tag[i];
  if (flash_.program(slot_base(staging_), hdr, sizeof hdr) != hal::FlashStatus::kOk) return false;
  link::ImageHeader back;
  if (!verify(staging_, &back)) return false;  // what the next boot will check, checked now
  state_.pending = static_cast<std::uint8_t>(staging_);
  staging_ = -1;
  return save_state();
}

}  // namespace app
}  // namespace rins
