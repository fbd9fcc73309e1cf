#include "link/isotp.h"

#include <cstring>

namespace rins {
namespace link {
namespace {
constexpr std::uint8_t kPad = 0xCC;
void pad(CanFrame* f, std::size_t used) {
  for (std::size_t i = used; i < 8; ++i) f->data[i] = kPad;
  f->dlc = 8;
}
// STmin encoding (ISO 15765-2): 0x00-0x7F ms, 0xF1-0xF9 = 100-900 us, others reserved -> 127 ms.
std::uint64_t stmin_us(std::uint8_t v) {
  if (v <= 0x7F) return static_cast<std::uint64_t>(v) * 1000u;
  if (v >= 0xF1 && v <= 0xF9) return static_cast<std::uint64_t>(v - 0xF0) * 100u;
  return 127000u;
}
}  // namespace

IsoTp::IsoTp(std::uint32_t tx_id, std::uint32_t rx_id, std::uint8_t block_size, std::uint8_t st_min_ms)
    : tx_id_(tx_id), rx_id_(rx_id), my_bs_(block_size), my_stmin_(st_min_ms) {}

bool IsoTp::send(const std::uint8_t* data, std::size_t n, std::uint64_t now_us) {
  (void)now_us;
  if (tx_state_ != TxState::kIdle || n == 0 || n > kMaxMessage) return false;
  std::memcpy(tx_buf_, data, n);
  tx_len_ = n;
  tx_pos_ = 0;
  tx_state_ = TxState::kSendFirst;
  return true;
}

void IsoTp::check_timeouts(std::uint64_t now_us) {
  if (tx_state_ == TxState::kWaitFc && now_us > fc_deadline_us_) {
    ++stats_.timeouts;
    tx_state_ = TxState::kIdle;
  }
  if (rx_active_ && now_us > cf_deadline_us_) {
    ++stats_.timeouts;
    rx_active_ = false;
  }
}

void IsoTp::on_frame(const CanFrame& f, std::uint64_t now_us) {
  check_timeouts(now_us);
  if (f.id != rx_id_ || f.dlc < 1) {
    ++stats_.ignored;
    return;
  }
  const std::uint8_t type = f.data[0] >> 4;
  switch (type) {
    case 0: {  // single frame
      const std::size_t n = f.data[0] & 0x0Fu;
      if (n == 0 || n > 7 || n + 1 > f.dlc) break;
      if (rx_done_) ++stats_.overflows;  // previous message not taken: replaced
      std::memcpy(rx_buf_, f.data + 1, n);
      rx_len_ = n;
      rx_done_ = true;
      rx_active_ = false;
      ++stats_.rx_messages;
      return;
    }
    case 1: {  // first frame
      if (f.dlc < 8) break;
      const std::size_t n = (static_cast<std::size_t>(f.data[0] & 0x0Fu) << 8) | f.data[1];
      if (n < 8) break;
      if (rx_done_) {  // no room for a second message: refuse it
        fc_pending_ = true;
        fc_status_ = 2;
        ++stats_.overflows;
        return;
      }
      std::memcpy(rx_buf_, f.data + 2, 6);
      rx_len_ = n;
      rx_pos_ = 6;
      rx_sn_ = 1;
      rx_active_ = true;
      rx_block_count_ = 0;
      cf_deadline_us_ = now_us + kTimeoutUs;
      fc_pending_ = true;
      fc_status_ = 0;
      return;
    }
    case 2: {  // consecutive frame
      if (!rx_active_) break;
      if ((f.data[0] & 0x0Fu) != rx_sn_) {
        ++stats_.sequence_errors;
        rx_active_ = false;
        return;
      }
      std::size_t take = rx_len_ - rx_pos_;
      if (take > 7) take = 7;
      if (take + 1 > f.dlc) break;
      std::memcpy(rx_buf_ + rx_pos_, f.data + 1, take);
      rx_pos_ += take;
      rx_sn_ = static_cast<std::uint8_t>((rx_sn_ + 1u) & 0x0Fu);
      cf_deadline_us_ = now_us + kTimeoutUs;
      if (rx_pos_ == rx_len_) {
        rx_active_ = false;
        rx_done_ = true;
        ++stats_.rx_messages;
      } else if (my_bs_ != 0 && ++rx_block_count_ == my_bs_) {
        rx_block_count_ = 0;
        fc_pending_ = true;
        fc_status_ = 0;
      }
      return;
    }
    case 3: {  // flow control for our transmission
      if (tx_state_ != TxState::kWaitFc) break;
      const std::uint8_t fs = f.data[0] & 0x0Fu;
      if (fs == 0) {
        peer_bs_ = f.data[1];
        bs_left_ = peer_bs_;
        peer_stmin_us_ = stmin_us(f.data[2]);
        next_cf_us_ = now_us;
        tx_state_ = TxState::kSendCf;
      } else if (fs == 1) {
        fc_deadline_us_ = now_us + kTimeoutUs;  // wait: keep waiting
      } else {
        ++stats_.overflows;
        tx_state_ = TxState::kIdle;
      }
      return;
    }
    default:
      break;
  }
  ++stats_.ignored;
}

bool IsoTp::poll_tx(CanFrame* out, std::uint64_t now_us) {
  check_timeouts(now_us);
  if (fc_pending_) {
    fc_pending_ = false;
    out->id = tx_id_;
    out->data[0] = static_cast<std::uint8_t>(0x30u | fc_status_);
    out->data[1] = my_bs_;
    out->data[2] = my_stmin_;
    pad(out, 3);
    return true;
  }
  switch (tx_state_) {
    case TxState::kIdle:
    case TxState::kWaitFc:
      return false;
    case TxState::kSendFirst:
      out->id = tx_id_;
      if (tx_len_ <= 7) {
        out->data[0] = static_cast<std::uint8_t>(tx_len_);
        std::memcpy(out->data + 1, tx_buf_, tx_len_);
        pad(out, 1 + tx_len_);
        tx_state_ = TxState::kIdle;
        ++stats_.tx_messages;
        return true;
      }
      out->data[0] = static_cast<std::uint8_t>(0x10u | (tx_len_ >> 8));
      out->data[1] = static_cast<std::uint8_t>(tx_len_);
      std::memcpy(out->data + 2, tx_buf_, 6);
      out->dlc = 8;
      tx_pos_ = 6;
      tx_sn_ = 1;
      tx_state_ = TxState::kWaitFc;
      fc_deadline_us_ = now_us + kTimeoutUs;
      return true;
    case TxState::kSendCf: {
      if (now_us < next_cf_us_) return false;
      std::size_t take = tx_len_ - tx_pos_;
      if (take > 7) take = 7;
      out->id = tx_id_;
      out->data[0] = static_cast<std::uint8_t>(0x20u | tx_sn_);
      std::memcpy(out->data + 1, tx_buf_ + tx_pos_, take);
      pad(out, 1 + take);
      tx_pos_ += take;
      tx_sn_ = static_cast<std::uint8_t>((tx_sn_ + 1u) & 0x0Fu);
      next_cf_us_ = now_us + peer_stmin_us_;
      if (tx_pos_ == tx_len_) {
        tx_state_ = TxState::kIdle;
        ++stats_.tx_messages;
      } else if (peer_bs_ != 0 && --bs_left_ == 0) {
        tx_state_ = TxState::kWaitFc;
        fc_deadline_us_ = now_us + kTimeoutUs;
      }
      return true;
    }
  }
  return false;
}

bool IsoTp::take_rx(std::uint8_t* out, std::size_t cap, std::size_t* n) {
  if (!rx_done_) return false;
  rx_done_ = false;
  if (rx_len_ > cap) {
    ++stats_.overflows;
    return false;
  }
  std::memcpy(out, rx_buf_, rx_len_);
  *n = rx_len_;
  return true;
}

}  // namespace link
}  // namespace rins
