// LinkClient: the host end of the protocol (docs/protocol.md) over any Transport. Requests carry a
// sequence number and wait for the response with the same seq; telemetry that arrives meanwhile goes to
// the telemetry callback. Authenticated commands (calibration start/abort, reboot, parameter write,
// firmware update) fetch the board's last accepted counter once (GET_AUTH_INFO) and count up from it.
// Every failure is a LinkError (no answer -> kTimeout, or kBadCrc when only corrupt frames arrived;
// board refusal -> kAuthRefused / kVersionMismatch / kRefused).
#pragma once

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "link/frame.h"
#include "link/messages.h"
#include "transport.h"

namespace rins::host {

using Key = std::vector<std::uint8_t>;
// The development key both rins and rins-emu hil use when no key file is given:
// SHA-256("rins development link key v1"). Real boards are provisioned with their own key.
Key default_dev_key();
// The line both tools print (stderr) whenever the development key is in use.
const char* dev_key_warning();
// The image MAC (docs/protocol.md section 5) of an image with header h and body (h.image_bytes bytes).
std::vector<std::uint8_t> image_tag(const Key& key, const link::ImageHeader& h, const std::uint8_t* body);
// The board's refusal in words: "parameter gyro.bias.x out of range [-1000, 1000] deg/h", ...
std::string ack_detail_text(const link::Ack& a);
// A key file holds 32..64 raw bytes, or 64..128 hex digits (whitespace ignored). Throws LinkError(kUsage).
Key load_key_file(const std::string& path);

struct RawFrame {
  link::FrameHeader hdr;
  std::vector<std::uint8_t> payload;
};

class LinkClient {
 public:
  LinkClient(std::unique_ptr<Transport> t, Key key, int timeout_ms = 1500);

  link::StatusInfo status();
  void set_telemetry_rate(float hz);
  void start_calibration();
  void abort_calibration();
  void reboot();
  link::Results results();
  // rins-emu hil --clock lockstep only (bridge-level EMU_STEP): runs the board `cycles` 200 Hz cycles,
  // returns the board time after them.
  link::EmuTime step(std::uint32_t cycles);
  link::ParamValues read_params();
  // Writes (index, value in reporting units) pairs; authenticated.
  void write_params(const std::vector<std::pair<int, double>>& values);
  // KEY_SET (docs/protocol.md section 4a): the board stores new_key (wrapped under the current key)
  // and uses it from then on; this client signs with new_key afterwards. Checks the board's key check
  // value. Authenticated.
  void set_key(const Key& new_key);
  // Sends an image file (64-byte header + body + 32-byte image MAC); progress(bytes_sent, total).
  // Authenticated.
  void flash(const std::vector<std::uint8_t>& image_file,
             const std::function<void(std::size_t, std::size_t)>& progress = {});

  // Waits up to timeout_ms for traffic, dispatching telemetry; returns false when nothing arrived.
  bool poll(int timeout_ms);
  std::function<void(const link::Telemetry&)> on_telemetry;
  // Called once, before the first authenticated command signed with the development key.
  std::function<void(const char*)> on_warning;
  // Every good frame received (for `rins record`).
  std::function<void(const RawFrame&, const std::uint8_t* raw, std::size_t raw_len)> on_frame;

  // Low level: send a request and return the response frame.
  RawFrame request(link::MsgId id, const std::vector<std::uint8_t>& payload = {}, std::uint8_t ver = 1);
  // Sends an authenticated command and checks the ack (throws on refusal). Returns the ack.
  link::Ack request_auth(link::MsgId id, const std::vector<std::uint8_t>& body);
  // The same with a body that depends on the command's counter and the board id (KEY_SET).
  link::Ack request_auth_with(link::MsgId id,
                              const std::function<std::vector<std::uint8_t>(std::uint64_t counter, std::uint32_t board_id)>& body);
  const link::DecoderStats& decoder_stats() const { return dec_.stats(); }
  Transport& transport() { return *t_; }
  int timeout_ms() const { return timeout_ms_; }

 private:
  void send(link::MsgId id, std::uint16_t seq, const std::vector<std::uint8_t>& payload, std::uint8_t ver);
  // Reads and decodes; returns frames (responses and others) via handle_frame.
  bool read_some(int timeout_ms);
  void handle_frame(const link::Frame& f);
  link::Ack expect_ack(const RawFrame& r, link::MsgId req);

  std::unique_ptr<Transport> t_;
  Key key_;
  int timeout_ms_;
  link::FrameDecoder dec_;
  std::uint16_t seq_ = 0;
  std::vector<RawFrame> responses_;
  bool have_counter_ = false;
  bool warned_ = false;
  std::uint64_t counter_ = 0;
  std::uint32_t board_id_ = 0;
};

// Throws LinkError(kRefused/kAuthRefused/...) for a non-ok ack.
[[noreturn]] void throw_ack(const link::Ack& a, const std::string& what);

}  // namespace rins::host
