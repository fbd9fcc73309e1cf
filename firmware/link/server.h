// Board-side link endpoint. The app's loop feeds it the bytes the HAL received from the host link
// (on_rx), calls tick() once per cycle with the board time, and drains take_tx() into the HAL's
// host-link output. Requests are dispatched to a LinkHandler (implemented by the app); the server does
// framing, payload versions, authentication with replay protection, the telemetry rate and the
// firmware-update session (sequential chunks, SHA-256 and the image MAC over the received image). No
// heap: all buffers are members of fixed size.
#pragma once

#include <cstddef>
#include <cstdint>

#include "link/auth.h"
#include "link/frame.h"
#include "link/messages.h"
#include "link/sha256.h"

namespace rins {
namespace link {

class LinkHandler {
 public:
  virtual void fill_status(StatusInfo* s) = 0;      // mode, calibration progress, fw version
  virtual void fill_telemetry(Telemetry* t) = 0;    // current navigation state and filter estimates
  virtual AckCode start_calibration() = 0;         // authenticated already
  virtual AckCode abort_calibration() = 0;         // authenticated already
  virtual AckCode reboot() = 0;                    // authenticated already; the ack is sent first
  virtual void fill_results(Results* r) = 0;
  virtual void read_params(ParamValues* p) = 0;
  // Authenticated already; *detail: the ack detail (kParamRange: parameter index, kParamSingular: 0 gyro, 1 accel).
  virtual AckCode write_params(const ParamWrite& w, std::uint32_t* detail) = 0;
  virtual AckCode fw_begin(const ImageHeader& h) = 0;     // erase staging, check target/size
  virtual AckCode fw_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) = 0;
  // Digest and image MAC verified already; tag: the image MAC, kept with the image. Activate.
  virtual AckCode fw_commit(const ImageHeader& h, const std::uint8_t tag[kImageTagBytes]) = 0;
  // Replay protection: the last accepted counter, and the newly accepted one. The board persists
  // enough (auth.h kCounterReserve) that after a restart no counter at or below c is accepted again;
  // false when that could not be made persistent (the command is then refused, the counter consumed).
  // KEY_SET, authenticated already, the new key unwrapped (32..64 bytes): store it (power-cut safe)
  // and use it from now on; kOk only once it is stored.
  virtual AckCode set_key(const std::uint8_t* key, std::size_t key_len) = 0;
  virtual std::uint64_t load_auth_counter() = 0;
  virtual bool store_auth_counter(std::uint64_t c) = 0;

 protected:
  ~LinkHandler() = default;
};

struct ServerStats {
  std::uint32_t requests = 0;
  std::uint32_t auth_failures = 0;   // missing/bad tag
  std::uint32_t replays = 0;         // stale counter
  std::uint32_t counter_jumps = 0;   // counter more than kMaxCounterStep ahead (refused)
  std::uint32_t malformed = 0;
  std::uint32_t tx_dropped = 0;      // frames that did not fit the TX buffer
  std::uint32_t telemetry_sent = 0;
};

class LinkServer {
 public:
  static constexpr std::size_t kTxBufferBytes = 8192;

  // key: the shared MAC key (copied, at most kMaxAuthKeyBytes); board_id binds tags to this board.
  LinkServer(LinkHandler& handler, const std::uint8_t* key, std::size_t key_len, std::uint32_t board_id);

  // Replaces the MAC key (the board's key store at boot, an accepted KEY_SET).
  void set_key(const std::uint8_t* key, std::size_t key_len);
  void on_rx(const std::uint8_t* data, std::size_t n);
  // Board time in microseconds; emits telemetry when due.
  void tick(std::uint64_t t_us);
  std::size_t take_tx(std::uint8_t* out, std::size_t cap);
  // Zero-copy alternative for a non-blocking byte stream that may accept fewer bytes than offered
  // (hal::ByteStream::write): n = stream.write(tx_data(), tx_pending()); consume_tx(n);
  const std::uint8_t* tx_data() const { return tx_; }
  void consume_tx(std::size_t n);
  std::size_t tx_pending() const { return tx_len_; }

  float telemetry_rate_hz() const { return telemetry_rate_hz_; }
  static constexpr float kMinTelemetryRateHz = 1e-3f;  // slower requests turn telemetry off
  void set_telemetry_rate_hz(float r);
  bool reboot_requested() const { return reboot_requested_; }
  const ServerStats& stats() const { return stats_; }
  const DecoderStats& decoder_stats() const { return dec_.stats(); }
  // Loop rate limit for telemetry (Hz); the app sets its cycle rate.
  void set_max_rate_hz(float r) { max_rate_hz_ = r; }

 private:
  void handle(const Frame& f);
  void send(std::uint8_t msg_id, std::uint8_t flags, std::uint16_t seq, const std::uint8_t* p, std::size_t n,
            std::uint8_t payload_ver = 1);
  void ack(const Frame& f, AckCode c, std::uint32_t detail = 0);
  void handle_auth(const Frame& f, const std::uint8_t* body, std::size_t n, std::uint64_t counter);
  void handle_key_set(const Frame& f, const std::uint8_t* body, std::size_t n, std::uint64_t counter);

  LinkHandler& h_;
  std::uint8_t key_[kMaxAuthKeyBytes];
  std::size_t key_len_;
  std::uint32_t board_id_;
  FrameDecoder dec_;
  std::uint8_t tx_[kTxBufferBytes];
  std::size_t tx_len_ = 0;
  std::uint8_t scratch_[kMaxFrame];
  std::uint8_t payload_[kMaxPayload];
  std::uint16_t tx_seq_ = 0;          // seq of unsolicited frames
  float telemetry_rate_hz_ = 0.0f;
  float max_rate_hz_ = 200.0f;
  std::uint64_t next_telemetry_us_ = 0;
  std::uint64_t last_t_us_ = 0;
  bool reboot_requested_ = false;
  // firmware update session
  bool fw_active_ = false;
  ImageHeader fw_hdr_;
  std::uint32_t fw_received_ = 0;
  Sha256 fw_sha_;
  ImageMac fw_mac_;
  ServerStats stats_;
};

}  // namespace link
}  // namespace rins
