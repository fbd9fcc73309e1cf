// Firmware image slots and the boot decision (MCUboot-style, docs/firmware.md "Image slots").
// Two image slots in flash; a slot: the 64-byte image file header (docs/protocol.md section 5:
// ImageHeader + reserved + CRC-32) and the 32-byte image MAC in its first page, the image body from
// byte kSlotBodyOffset on. An image is verified by header CRC, size, SHA-256 of the body and its MAC
// (HMAC-SHA256 under the board key, link::ImageMac): one made without the board's key never boots.
// The boot state (a FlashLog record) names the active (confirmed) slot, a pending slot (committed by
// an update, to be tried at the next boot) and a trial slot (booted once, not yet confirmed).
// At boot:
//   pending slot  -> verify (header CRC, size, SHA-256, MAC): good -> boot it as a trial;
//                    bad -> never booted, the pending mark is dropped (rejected), the old image runs
//   trial slot    -> the previous boot of it never confirmed itself: roll back to the active slot
//   otherwise     -> the active slot (verified again; a corrupt one falls back to the built-in image)
// The running image confirms itself (confirm()) once it runs healthy; then it is the active slot.
// An update always goes into the slot that is neither active nor running, so the running image and
// the rollback target are never overwritten. The emulated firmware "boots" an image by reporting its
// version from the slot header (the code running is the same). Firmware code: no heap, bounded.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/flash_log.h"
#include "hal/hal.h"
#include "link/auth.h"
#include "link/messages.h"

namespace rins {
namespace app {

constexpr std::uint32_t kSlotBodyOffset = 256;  // header page (file header, image MAC), then the body
constexpr std::uint32_t kSlotTagOffset = 64;    // the image MAC, after the file header
constexpr std::uint8_t kNoSlot = 0xFFu;

// Sectors of the flash (docs/firmware.md "Flash layout").
struct FlashLayout {
  std::uint32_t param_sector = 0;   // app::ParamStore, 2 sectors
  std::uint32_t auth_sector = 2;    // replay counter log, 2 sectors
  std::uint32_t boot_sector = 4;    // boot state log, 2 sectors
  std::uint32_t key_sector = 6;     // app::KeyStore (the board's link key), 2 sectors
  std::uint32_t slot_sector[2] = {8, 8};
  std::uint32_t slot_sectors = 0;   // per slot; 0: no room for image slots
};
// Sectors 0..7 as above; the rest split into two equal slots.
FlashLayout flash_layout(std::uint32_t sector_count);

enum class BootOutcome : std::uint8_t { kBuiltIn, kActive, kTrial, kRolledBack, kRejected, kActiveCorrupt };
const char* boot_outcome_name(BootOutcome o);

struct BootCounters {
  std::uint32_t boots = 0, trials = 0, confirms = 0, rollbacks = 0, rejected = 0, state_write_failures = 0;
};

class BootSlots {
 public:
  // key: the board key the image MAC is checked with (copied, at most link::kMaxAuthKeyBytes).
  BootSlots(hal::Flash& flash, const FlashLayout& layout, const std::uint8_t* key, std::size_t key_len);
  // The boot decision; builtin_version: the version of the image in the part's boot region (used
  // when no slot image is active). Bounded: one SHA-256 over at most a slot.
  BootOutcome boot(std::uint32_t builtin_version);
  std::uint32_t running_version() const { return running_version_; }
  int running_slot() const { return running_ == kNoSlot ? -1 : running_; }
  bool trial() const { return state_.trial != kNoSlot && state_.trial == running_; }
  // The running trial image marks itself good: it becomes the active slot.
  bool confirm();
  std::uint32_t slot_capacity() const;  // bytes of body per slot
  // The key image MACs are verified with from now on (the key store at boot, a KEY_SET).
  void set_key(const std::uint8_t* key, std::size_t key_len);
  // Update into the staging slot (neither active nor running). False: refused (no slots, too large,
  // trial not yet confirmed) or a flash error.
  bool stage_begin(const link::ImageHeader& h);
  bool stage_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n);
  // Writes the header page with the image MAC (the slot is complete only now), verifies the slot as
  // boot() will and marks it pending.
  bool stage_commit(const link::ImageHeader& h, const std::uint8_t tag[link::kImageTagBytes]);
  int staging_slot() const { return staging_; }
  // Header, SHA-256 and MAC check of a slot (what boot() does before booting it).
  bool verify(int slot, link::ImageHeader* h);
  const BootCounters& counters() const { return c_; }

 private:
  struct State {
    std::uint8_t active = kNoSlot, pending = kNoSlot, trial = kNoSlot;
  };
  bool save_state();
  std::uint32_t slot_base(int slot) const;
  hal::Flash& flash_;
  FlashLayout layout_;
  std::uint8_t key_[link::kMaxAuthKeyBytes];
  std::size_t key_len_;
  FlashLog log_;
  State state_;
  std::uint8_t running_ = kNoSlot;
  std::uint32_t running_version_ = 0;
  int staging_ = -1;
  std::uint32_t erased_sectors_ = 0;  // sectors of the staging slot erased so far
  std::uint32_t staged_bytes_ = 0;
  BootCounters c_;
};

}  // namespace app
}  // namespace rins
