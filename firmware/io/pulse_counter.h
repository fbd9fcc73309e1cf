// I/F pulse counter: turns the FPGA's free-running up/down pulse-counter snapshots into exact pulse
// counts per interval (docs/firmware.md "Pulse accounting").
//
// The FPGA counter is `width` bits wide (8..32, configured) and wraps. The difference of two
// snapshots is taken modulo 2^width in unsigned arithmetic and read as a signed value in
// [-2^(width-1), 2^(width-1)). That is exact as long as the true net pulse count between the two
// snapshots is inside that range; the caller checks the span (samples between snapshots) against the
// largest plausible rate and flags an ambiguous difference. Every difference is accumulated in a
// 64-bit integer, so the running total is exact (no floating point, no loss).
#pragma once

#include <cstdint>

namespace rins {
namespace io {

class PulseCounter {
 public:
  // width_bits outside 8..32 is refused (returns false, the counter keeps its previous width).
  bool configure(int width_bits) {
    if (width_bits < 8 || width_bits > 32) return false;
    width_ = width_bits;
    mask_ = width_bits == 32 ? 0xFFFFFFFFu : ((1u << width_bits) - 1u);
    reset();
    return true;
  }
  void reset() {
    have_ref_ = false;
    ref_ = 0;
    total_ = 0;
  }
  // Signed pulse difference since the previous snapshot (0 for the first one, which sets the
  // reference). Bits above the width are ignored and reported through *upper_bits_set.
  std::int64_t update(std::uint32_t snapshot, bool* upper_bits_set = nullptr) {
    if (upper_bits_set != nullptr) *upper_bits_set = (snapshot & ~mask_) != 0u;
    const std::uint32_t s = snapshot & mask_;
    if (!have_ref_) {
      have_ref_ = true;
      ref_ = s;
      return 0;
    }
    const std::int64_t d = wrap_diff(s, ref_);
    ref_ = s;
    total_ += d;
    return d;
  }
  // update() in 32-bit arithmetic (the difference always fits an int32): the same value, the same
  // reference and total.
  std::int32_t update32(std::uint32_t snapshot, bool* upper_bits_set) {
    if (!have_ref_) {
      *upper_bits_set = (snapshot & ~mask_) != 0u;
      have_ref_ = true;
      ref_ = snapshot & mask_;
      return 0;
    }
    return update32_next(snapshot, upper_bits_set);
  }
  // update32 once the reference is set (has_reference(): the caller knows, no test).
  std::int32_t update32_next(std::uint32_t snapshot, bool* upper_bits_set) {
    *upper_bits_set = (snapshot & ~mask_) != 0u;
    const std::uint32_t s = snapshot & mask_;
    const std::uint32_t u = (s - ref_) & mask_;
    ref_ = s;
    // u >= 2^(width-1): u - 2^width = -(mask - u) - 1, with mask - u < 2^(width-1) <= 2^31.
    const std::int32_t d = u > mask_ / 2u ? -static_cast<std::int32_t>(mask_ - u) - 1 : static_cast<std::int32_t>(u);
    total_ += d;
    return d;
  }
  // (a - b) modulo 2^width as a signed value in [-2^(width-1), 2^(width-1)).
  std::int64_t wrap_diff(std::uint32_t a, std::uint32_t b) const {
    const std::uint32_t u = (a - b) & mask_;
    const std::uint32_t half = mask_ / 2u + 1u;  // 2^(width-1)
    return u >= half ? static_cast<std::int64_t>(u) - static_cast<std::int64_t>(mask_) - 1
                     : static_cast<std::int64_t>(u);
  }
  // Largest |difference| that is unambiguous: 2^(width-1) - 1.
  std::int64_t max_unambiguous() const { return static_cast<std::int64_t>(mask_ / 2u); }
  std::int64_t total() const { return total_; }
  int width() const { return width_; }
  bool has_reference() const { return have_ref_; }

 private:
  int width_ = 32;
  std::uint32_t mask_ = 0xFFFFFFFFu;
  bool have_ref_ = false;
  std::uint32_t ref_ = 0;
  std::int64_t total_ = 0;
};

}  // namespace io
}  // namespace rins
