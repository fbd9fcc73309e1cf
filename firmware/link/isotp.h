// ISO 15765-2 (ISO-TP) transport over classic CAN (8-byte frames), heap-free and event-driven, used on
// both ends of the CAN link (docs/protocol.md section 5). One endpoint sends on tx_id and receives on
// rx_id (11-bit or 29-bit ids; the CAN driver sets the EFF flag). Each link frame is carried as one
// ISO-TP message (single frame when <= 7 bytes, else first frame + consecutive frames under the
// receiver's flow control). Frames are padded to 8 bytes with 0xCC.
//
// The endpoint never blocks: on_frame() takes received CAN frames, poll_tx() yields the next CAN frame
// to put on the bus (flow control first, then data respecting the peer's block size and STmin), and
// take_rx() returns a completed message. Timeouts (N_Bs waiting for flow control, N_Cr waiting for a
// consecutive frame) abort the transfer and are counted.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace link {

struct CanFrame {
  std::uint32_t id = 0;
  std::uint8_t dlc = 0;
  std::uint8_t data[8] = {0, 0, 0, 0, 0, 0, 0, 0};
};

struct IsoTpStats {
  std::uint32_t rx_messages = 0;
  std::uint32_t tx_messages = 0;
  std::uint32_t sequence_errors = 0;  // consecutive frame with the wrong sequence number
  std::uint32_t timeouts = 0;         // N_Bs or N_Cr expired
  std::uint32_t overflows = 0;        // peer refused (FC overflow) or a message was not taken in time
  std::uint32_t ignored = 0;          // frames with other ids or invalid PCI
};

class IsoTp {
 public:
  static constexpr std::size_t kMaxMessage = 4095;
  static constexpr std::uint64_t kTimeoutUs = 1000000;  // N_Bs and N_Cr, 1 s

  // block_size / st_min: what this endpoint asks its peer for in its flow-control frames.
  IsoTp(std::uint32_t tx_id, std::uint32_t rx_id, std::uint8_t block_size = 0, std::uint8_t st_min_ms = 0);

  // Queues a message for transmission; false when a transfer is still running or n is out of range.
  bool send(const std::uint8_t* data, std::size_t n, std::uint64_t now_us);
  bool tx_busy() const { return tx_state_ != TxState::kIdle; }
  void on_frame(const CanFrame& f, std::uint64_t now_us);
  bool poll_tx(CanFrame* out, std::uint64_t now_us);
  // Copies a completed message; false when none (or cap too small: the message is dropped, counted).
  bool take_rx(std::uint8_t* out, std::size_t cap, std::size_t* n);
  const IsoTpStats& stats() const { return stats_; }

 private:
  enum class TxState : std::uint8_t { kIdle, kSendFirst, kWaitFc, kSendCf };
  void check_timeouts(std::uint64_t now_us);

  std::uint32_t tx_id_, rx_id_;
  std::uint8_t my_bs_, my_stmin_;
  // transmit side
  TxState tx_state_ = TxState::kIdle;
  std::uint8_t tx_buf_[kMaxMessage];
  std::size_t tx_len_ = 0, tx_pos_ = 0;
  std::uint8_t tx_sn_ = 0;
  std::uint8_t peer_bs_ = 0, bs_left_ = 0;
  std::uint64_t peer_stmin_us_ = 0, next_cf_us_ = 0, fc_deadline_us_ = 0;
  // receive side
  bool rx_active_ = false;
  std::uint8_t rx_buf_[kMaxMessage];
  std::size_t rx_len_ = 0, rx_pos_ = 0;
  std::uint8_t rx_sn_ = 0, rx_block_count_ = 0;
  std::uint64_t cf_deadline_us_ = 0;
  bool rx_done_ = false;
  bool fc_pending_ = false;
  std::uint8_t fc_status_ = 0;  // 0 CTS, 2 overflow
  IsoTpStats stats_;
};

}  // namespace link
}  // namespace rins
