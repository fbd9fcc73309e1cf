#include "hal_emu/emu_flash.h"

namespace rins::hal_emu {

using hal::FlashStatus;

EmuFlash::EmuFlash(std::uint32_t sector_size, std::uint32_t sector_count, std::uint32_t page)
    : sector_size_(sector_size), sector_count_(sector_count), page_(page),
      mem_(static_cast<std::size_t>(sector_size) * sector_count, 0xFFu),
      programmed_(mem_.size(), 0u) {}

void EmuFlash::cut_power_at_operation(std::uint64_t k, std::uint64_t seed) {
  armed_ = true;
  cut_at_ = k;
  since_arm_ = 0;
  rng_.seed(seed);
}

bool EmuFlash::cut_now() {
  const bool cut = armed_ && since_arm_ == cut_at_;
  ++since_arm_;
  ++ops_;
  return cut;
}

FlashStatus EmuFlash::erase_sector(std::uint32_t sector) {
  if (!powered_) return FlashStatus::kPowerLost;
  if (sector >= sector_count_) return FlashStatus::kRange;
  const std::size_t base = static_cast<std::size_t>(sector) * sector_size_;
  if (cut_now()) {
    // Partial erase: a random subset of bytes reach 0xFF, the rest keep their (now meaningless)
    // contents, some bits of those are already set.
    for (std::size_t i = 0; i < sector_size_; ++i) {
      const std::uint64_t r = rng_();
      if ((r & 3u) == 0u) {
        mem_[base + i] = 0xFFu;
        programmed_[base + i] = 0;
      } else if ((r & 3u) == 1u) {
        mem_[base + i] = static_cast<std::uint8_t>(mem_[base + i] | (r >> 8));
        programmed_[base + i] = 1;  // not cleanly erased: may not be programmed without erase
      }
    }
    powered_ = false;
    return FlashStatus::kPowerLost;
  }
  for (std::size_t i = 0; i < sector_size_; ++i) {
    mem_[base + i] = 0xFFu;
    programmed_[base + i] = 0;
  }
  if (hook_) hook_(hook_ctx_, timing_.erase_ns);
  return FlashStatus::kOk;
}

FlashStatus EmuFlash::program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) {
  if (!powered_) return FlashStatus::kPowerLost;
  if (len > page_ || static_cast<std::uint64_t>(address) + len > mem_.size()) return FlashStatus::kRange;
  for (std::uint32_t i = 0; i < len; ++i)
    if (programmed_[address + i]) {
      ++refused_;
      ++ops_;
      return FlashStatus::kNotErased;
    }
  if (cut_now()) {
    const std::uint32_t done = len == 0 ? 0 : static_cast<std::uint32_t>(rng_() % (len + 1u));
    for (std::uint32_t i = 0; i < done; ++i) {
      mem_[address + i] = static_cast<std::uint8_t>(mem_[address + i] & data[i]);
      programmed_[address + i] = 1;
    }
    if (done < len) {  // the byte being programmed: some of its zero bits made it
      const std::uint8_t partial = static_cast<std::uint8_t>(data[done] | static_cast<std::uint8_t>(rng_()));
      mem_[address + done] = static_cast<std::uint8_t>(mem_[address + done] & partial);
      programmed_[address + done] = 1;
    }
    powered_ = false;
    return FlashStatus::kPowerLost;
  }
  for (std::uint32_t i = 0; i < len; ++i) {
    mem_[address + i] = static_cast<std::uint8_t>(mem_[address + i] & data[i]);
    programmed_[address + i] = 1;
  }
  if (hook_) hook_(hook_ctx_, timing_.program_ns_per_byte * len);
  return FlashStatus::kOk;
}

FlashStatus EmuFlash::read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) {
  if (!powered_) return FlashStatus::kPowerLost;
  if (static_cast<std::uint64_t>(address) + len > mem_.size()) return FlashStatus::kRange;
  for (std::uint32_t i = 0; i < len; ++i) out[i] = mem_[address + i];
  if (hook_) hook_(hook_ctx_, timing_.read_ns_per_byte * len);
  return FlashStatus::kOk;
}

}  // namespace rins::hal_emu
