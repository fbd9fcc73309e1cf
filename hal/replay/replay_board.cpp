#include "hal_replay/replay_board.h"

#include <cstring>

namespace rins {
namespace hal_replay {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Encoder word (LSB 2^-32 revolution) -> angle in (-pi, pi].
double encoder_rad(std::uint32_t w) {
  const double a = static_cast<double>(w) * (2.0 * kPi / 4294967296.0);
  return a > kPi ? a - 2.0 * kPi : a;
}
}  // namespace

// ---- clock ----------------------------------------------------------------------------------------
void ReplayClock::edge() {
  edge_cycles_ += cfg_.cycles_per_second / 200u;
  edge_stamp_ = cfg_.stamp != nullptr ? cfg_.stamp() : 0u;
}

std::uint64_t ReplayClock::now64() {
  if (cfg_.stamp == nullptr) return edge_cycles_;
  const std::uint32_t d = (cfg_.stamp() - edge_stamp_) & cfg_.stamp_mask;
  const std::uint32_t num = cfg_.cycles_per_stamp_num;
  if (num == 0u || d <= 0xFFFFFFFFu / num)  // the product fits 32 bits: the CPU's divide, no 64-bit helper
    return edge_cycles_ + d * num / cfg_.cycles_per_stamp_den;
  return edge_cycles_ + static_cast<std::uint64_t>(d) * num / cfg_.cycles_per_stamp_den;
}

// ---- motion UART ----------------------------------------------------------------------------------
std::size_t ReplayUart::write(const std::uint8_t* data, std::size_t len) {
  std::size_t n = 0;
  for (; n < len && tx_len_ < kCap; ++n) {
    tx_[(tx_head_ + tx_len_) % kCap] = data[n];
    ++tx_len_;
  }
  if (n < len) ++tx_refused_;
  return n;
}

std::size_t ReplayUart::read(std::uint8_t* out, std::size_t max_len) {
  std::size_t n = 0;
  for (; n < max_len && rx_len_ > 0; ++n) {
    out[n] = rx_[rx_head_];
    rx_head_ = (rx_head_ + 1) % kCap;
    --rx_len_;
  }
  return n;
}

bool ReplayUart::pop_tx(std::uint8_t* b) {
  if (tx_len_ == 0) return false;
  *b = tx_[tx_head_];
  tx_head_ = (tx_head_ + 1) % kCap;
  --tx_len_;
  return true;
}

void ReplayUart::push_rx(const std::uint8_t* data, int len) {
  for (int i = 0; i < len && rx_len_ < kCap; ++i) {
    rx_[(rx_head_ + rx_len_) % kCap] = data[i];
    ++rx_len_;
  }
}

// ---- flash ----------------------------------------------------------------------------------------
RamFlash::RamFlash() { std::memset(mem_, 0xFF, sizeof mem_); }

hal::FlashStatus RamFlash::erase_sector(std::uint32_t sector) {
  if (sector >= kSectors) return hal::FlashStatus::kRange;
  std::memset(mem_ + sector * kSectorBytes, 0xFF, kSectorBytes);
  return hal::FlashStatus::kOk;
}

hal::FlashStatus RamFlash::program(std::uint32_t address, const std::uint8_t* data, std::uint32_t len) {
  if (len > kPageBytes || address > sizeof mem_ || len > sizeof mem_ - address) return hal::FlashStatus::kRange;
  for (std::uint32_t i = 0; i < len; ++i)
    if (mem_[address + i] != 0xFFu) return hal::FlashStatus::kNotErased;
  std::memcpy(mem_ + address, data, len);
  ++programs_;
  return hal::FlashStatus::kOk;
}

hal::FlashStatus RamFlash::read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) {
  if (address > sizeof mem_ || len > sizeof mem_ - address) return hal::FlashStatus::kRange;
  std::memcpy(out, mem_ + address, len);
  return hal::FlashStatus::kOk;
}

// ---- board ----------------------------------------------------------------------------------------
bool ReplayCpu::wait_for_interrupt() { return b_.next_cycle(); }

ReplayBoard::ReplayBoard(const ReplayBoardConfig& cfg, FrameFeed& feed)
    : cfg_(cfg), feed_(feed), clock_(cfg_), cpu_(*this), motion_(cfg.motion),
      board_{fifo_, irq_, clock_, uart_, host_, flash_, wdog_, cpu_} {}

bool ReplayBoard::next_cycle() {
  if (obs_ != nullptr) obs_->idle_begin();
  // The motion controller answers what the firmware sent during the last pass (bounded by the ring).
  std::uint8_t b = 0;
  for (int i = 0; i < ReplayUart::kCap && uart_.pop_tx(&b); ++i) {
    std::uint8_t line[hal::motion::kMaxLine];
    const int n = motion_.on_byte(b, line, static_cast<int>(sizeof line));
    if (n > 0) uart_.push_rx(line, n);
  }
  // The FPGA latches the next cycle's frames.
  const int n = feed_.pump(static_cast<std::uint64_t>(edges_ + 1u) * kCycleFrames, &fifo_);
  if (feed_.ended() && n < kCycleFrames) return false;
  ++edges_;
  FpgaFrame f;
  if (n > 0 && decode_frame_words(fifo_.last(), &f) == FrameDecode::kOk)
    motion_.set_state(static_cast<double>(edges_) * kCycleFrames * cfg_.frame_dt_s,
                      encoder_rad(f.enc_outer), encoder_rad(f.enc_inner));
  clock_.edge();
  if (obs_ != nullptr) obs_->isr_begin();
  irq_.raise();
  if (obs_ != nullptr) obs_->isr_end();
  return true;
}

}  // namespace hal_replay
}  // namespace rins
