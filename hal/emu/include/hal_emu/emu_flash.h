// Emulated NOR flash: sectors of sector_size bytes, erase -> 0xFF, program only into erased bytes
// (a second program of a byte without an erase is refused, nothing written), reads anywhere.
// Power cut: cut_power_at_operation(k) makes operation k (0-based count of erase/program calls since
// the arming) execute only partly - erase: a random subset of the sector's bytes erased; program: a
// random-length prefix written, the next byte with a random subset of its bits programmed - after
// which every operation fails with kPowerLost until power_on(). Deterministic from the seed.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "hal/hal.h"

namespace rins::hal_emu {

struct FlashTiming {
  std::uint64_t erase_ns = 20'000'000;   // 20 ms per sector
  std::uint64_t program_ns_per_byte = 2'000;  // 2 us per byte
  std::uint64_t read_ns_per_byte = 10;
};

class EmuFlash final : public hal::Flash {
 public:
  EmuFlash(std::uint32_t sector_size = 4096, std::uint32_t sector_count = 16, std::uint32_t page = 256);
  std::uint32_t sector_size() override { return sector_size_; }
  std::uint32_t sector_count() override { return sector_count_; }
  std::uint32_t max_program_bytes() override { return page_; }
  hal::FlashStatus erase_sector(std::uint32_t sector) override;
  hal::FlashStatus program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) override;
  hal::FlashStatus read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) override;

  // Power-cut injection. k counts operations from this call on; seed drives the partial effect.
  void cut_power_at_operation(std::uint64_t k, std::uint64_t seed);
  void disarm() { armed_ = false; }
  bool powered() const { return powered_; }
  void power_on() { powered_ = true; armed_ = false; }
  std::uint64_t operations() const { return ops_; }   // since construction
  std::uint64_t refused_double_program() const { return refused_; }
  // Called with the busy time of every operation (the board advances its clock by it).
  void set_time_hook(void (*hook)(void*, std::uint64_t), void* ctx) { hook_ = hook; hook_ctx_ = ctx; }
  void set_timing(const FlashTiming& t) { timing_ = t; }
  const std::vector<std::uint8_t>& raw() const { return mem_; }
  // Replaces the whole image (a flash file from an earlier run); false if the size differs. Bytes that
  // are not 0xFF count as programmed.
  bool load_image(const std::vector<std::uint8_t>& img) {
    if (img.size() != mem_.size()) return false;
    mem_ = img;
    for (std::size_t i = 0; i < mem_.size(); ++i) programmed_[i] = mem_[i] != 0xFFu ? 1u : 0u;
    return true;
  }

 private:
  bool cut_now();
  std::uint32_t sector_size_, sector_count_, page_;
  std::vector<std::uint8_t> mem_;
  std::vector<std::uint8_t> programmed_;  // 1 = programmed since the last erase
  bool powered_ = true;
  bool armed_ = false;
  std::uint64_t cut_at_ = 0, since_arm_ = 0, ops_ = 0, refused_ = 0;
  std::mt19937_64 rng_{1};
  FlashTiming timing_;
  void (*hook_)(void*, std::uint64_t) = nullptr;
  void* hook_ctx_ = nullptr;
};

}  // namespace rins::hal_emu
