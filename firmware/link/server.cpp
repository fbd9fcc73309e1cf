#include "link/server.h"

#include <cstring>

#include "link/dev_key.h"

namespace rins {
namespace link {

LinkServer::LinkServer(LinkHandler& handler, const std::uint8_t* key, std::size_t key_len,
                       std::uint32_t board_id)
    : h_(handler), key_len_(0), board_id_(board_id), fw_mac_(key, key_len, ImageHeader()) {
  set_key(key, key_len);
}

void LinkServer::set_key(const std::uint8_t* key, std::size_t key_len) {
  key_len_ = key_len > kMaxAuthKeyBytes ? kMaxAuthKeyBytes : key_len;
  std::memset(key_, 0, sizeof key_);
  if (key_len_ > 0) std::memcpy(key_, key, key_len_);
}

void LinkServer::set_telemetry_rate_hz(float r) {
  // Rates below kMinTelemetryRateHz (including NaN and negatives) switch telemetry off: the period
  // 1e6 / r must stay representable in microseconds (a fuzzed 1e-20 Hz overflowed it).
  if (!(r >= kMinTelemetryRateHz)) r = 0.0f;
  if (r > max_rate_hz_) r = max_rate_hz_;
  telemetry_rate_hz_ = r;
  next_telemetry_us_ = last_t_us_;
}

void LinkServer::on_rx(const std::uint8_t* data, std::size_t n) {
  // Bounded: each feed consumes >= 1 byte or delivers a frame; at most n + kMaxFrame frames.
  for (std::size_t guard = 0; guard < n + kMaxFrame; ++guard) {
    Frame f;
    bool got = false;
    const std::size_t used = dec_.feed(data, n, &f, &got);
    data += used;
    n -= used;
    if (got) {
      handle(f);
    } else if (n == 0) {
      break;
    }
  }
}

void LinkServer::tick(std::uint64_t t_us) {
  last_t_us_ = t_us;
  if (telemetry_rate_hz_ <= 0.0f) return;
  if (t_us + 1u < next_telemetry_us_) return;  // 1 us slack for rounding
  const std::uint64_t period_us = static_cast<std::uint64_t>(1e6 / telemetry_rate_hz_ + 0.5);
  next_telemetry_us_ = (next_telemetry_us_ + period_us > t_us) ? next_telemetry_us_ + period_us : t_us + period_us;
  Telemetry t;
  h_.fill_telemetry(&t);
  const std::size_t n = encode(t, payload_, sizeof payload_);
  if (n > 0) {
    send(static_cast<std::uint8_t>(MsgId::kTelemetry), 0, tx_seq_++, payload_, n);
    ++stats_.telemetry_sent;
  }
}

std::size_t LinkServer::take_tx(std::uint8_t* out, std::size_t cap) {
  const std::size_t n = tx_len_ < cap ? tx_len_ : cap;
  if (n == 0) return 0;
  std::memcpy(out, tx_, n);
  consume_tx(n);
  return n;
}

void LinkServer::consume_tx(std::size_t n) {
  if (n >= tx_len_) {
    tx_len_ = 0;
    return;
  }
  std::memmove(tx_, tx_ + n, tx_len_ - n);
  tx_len_ -= n;
}

void LinkServer::send(std::uint8_t msg_id, std::uint8_t flags, std::uint16_t seq, const std::uint8_t* p,
                      std::size_t n, std::uint8_t payload_ver) {
  FrameHeader hdr;
  hdr.msg_id = msg_id;
  hdr.payload_ver = payload_ver;
  hdr.flags = flags;
  hdr.seq = seq;
  const std::size_t len = encode_frame(hdr, p, n, scratch_, sizeof scratch_);
  if (len == 0 || len > kTxBufferBytes - tx_len_) {
    ++stats_.tx_dropped;
    return;
  }
  std::memcpy(tx_ + tx_len_, scratch_, len);
  tx_len_ += len;
}

void LinkServer::ack(const Frame& f, AckCode c, std::uint32_t detail) {
  Ack a;
  a.request = f.hdr.msg_id;
  a.code = c;
  a.detail = detail;
  std::uint8_t buf[16];
  const std::size_t n = encode(a, buf, sizeof buf);
  send(static_cast<std::uint8_t>(MsgId::kAck), kFlagResponse, f.hdr.seq, buf, n);
}

void LinkServer::handle(const Frame& f) {
  ++stats_.requests;
  if (f.hdr.protocol != kProtocolVersion) {
    ack(f, AckCode::kProtocolVersion, kProtocolVersion);
    return;
  }
  if (f.hdr.flags & kFlagResponse) return;  // not a request: ignore
  if (msg_requires_auth(f.hdr.msg_id)) {
    if (key_len_ < kMinAuthKeyBytes) {  // no key (e.g. the development key on a production build)
      ++stats_.auth_failures;
      ack(f, AckCode::kAuthFailed);
      return;
    }
    std::size_t body_len = 0;
    std::uint64_t counter = 0;
    const AuthResult ar = auth_verify(key_, key_len_, f.hdr.msg_id, f.hdr.payload_ver, board_id_,
                                      f.payload, f.hdr.len, h_.load_auth_counter(), &body_len, &counter);
    if (ar == AuthResult::kReplay) {
      ++stats_.replays;
      ack(f, AckCode::kReplay);
      return;
    }
    if (ar == AuthResult::kTooFarAhead) {
      ++stats_.counter_jumps;
      ack(f, AckCode::kCounterAhead);
      return;
    }
    if (ar != AuthResult::kOk) {
      ++stats_.auth_failures;
      ack(f, AckCode::kAuthFailed);
      return;
    }
    // The counter is consumed even if the command is then refused: a captured frame never replays.
    if (!h_.store_auth_counter(counter)) {
      ack(f, AckCode::kRejected);  // replay protection not persistent: nothing done
      return;
    }
    handle_auth(f, f.payload, body_len, counter);
    return;
  }
  const std::uint8_t ver = f.hdr.payload_ver;
  const std::uint16_t seq = f.hdr.seq;
  switch (static_cast<MsgId>(f.hdr.msg_id)) {
    case MsgId::kGetStatus: {
      if (f.hdr.len != 0) break;
      StatusInfo s;
      h_.fill_status(&s);
      s.protocol = kProtocolVersion;
      s.board_id = board_id_;
      s.auth_counter = h_.load_auth_counter();
      s.telemetry_rate_hz = telemetry_rate_hz_;
      s.rx_frames = dec_.stats().frames;
      s.rx_crc_errors = dec_.stats().crc_errors;
      s.auth_failures = stats_.auth_failures + stats_.replays;
      s.tx_dropped = stats_.tx_dropped;
      const std::size_t n = encode(s, payload_, sizeof payload_);
      send(static_cast<std::uint8_t>(MsgId::kStatus), kFlagResponse, seq, payload_, n);
      return;
    }
    case MsgId::kSetTelemetry: {
      TelemetryRate r;
      if (ver != 1) {
        ack(f, AckCode::kPayloadVersion);
        return;
      }
      if (!decode(f.payload, f.hdr.len, ver, &r)) break;
      set_telemetry_rate_hz(r.rate_hz);
      ack(f, AckCode::kOk);
      return;
    }
    case MsgId::kGetResults: {
      if (f.hdr.len != 0) break;
      Results r;
      h_.fill_results(&r);
      const std::size_t n = encode(r, payload_, sizeof payload_);
      send(static_cast<std::uint8_t>(MsgId::kResults), kFlagResponse, seq, payload_, n, kResultsVersion);
      return;
    }
    case MsgId::kParamRead: {
      if (f.hdr.len != 0) break;
      ParamValues p;
      h_.read_params(&p);
      const std::size_t n = encode(p, payload_, sizeof payload_);
      send(static_cast<std::uint8_t>(MsgId::kParams), kFlagResponse, seq, payload_, n);
      return;
    }
    case MsgId::kGetAuthInfo: {
      if (f.hdr.len != 0) break;
      AuthInfo a;
      a.board_id = board_id_;
      a.last_counter = h_.load_auth_counter();
      const std::size_t n = encode(a, payload_, sizeof payload_);
      send(static_cast<std::uint8_t>(MsgId::kAuthInfo), kFlagResponse, seq, payload_, n);
      return;
    }
    default:
      ack(f, AckCode::kUnknownMessage);
      return;
  }
  ++stats_.malformed;
  ack(f, AckCode::kMalformed);
}

void LinkServer::handle_key_set(const Frame& f, const std::uint8_t* body, std::size_t n, std::uint64_t counter) {
  KeySet k;
  if (!decode(body, n, f.hdr.payload_ver, &k) || k.key_len < kMinAuthKeyBytes || k.key_len > kMaxAuthKeyBytes) {
    ++stats_.malformed;
    ack(f, AckCode::kMalformed);
    return;
  }
  if (fw_active_) {  // the upload's image MAC runs under the current key
    ack(f, AckCode::kWrongState);
    return;
  }
  std::uint8_t plain[kKeyWrapBytes];
  key_wrap(key_, key_len_, board_id_, counter, k.wrapped, plain);
  bool padded = true;  // the bytes after the key are zero: a wrong unwrap is refused, not stored
  for (std::size_t i = k.key_len; i < kKeyWrapBytes; ++i) padded = padded && plain[i] == 0u;
  const AckCode c = padded ? h_.set_key(plain, k.key_len) : AckCode::kMalformed;
  std::uint32_t check = 0;
  if (c == AckCode::kOk) {
    set_key(plain, k.key_len);
    check = key_check(key_, key_len_);
  }
  std::memset(plain, 0, sizeof plain);
  ack(f, c, check);
}

void LinkServer::handle_auth(const Frame& f, const std::uint8_t* body, std::size_t n, std::uint64_t counter) {
  const std::uint8_t ver = f.hdr.payload_ver;
  if (ver != auth_payload_version(f.hdr.msg_id)) {
    ack(f, AckCode::kPayloadVersion);
    return;
  }
  switch (static_cast<MsgId>(f.hdr.msg_id)) {
    case MsgId::kKeySet:
      handle_key_set(f, body, n, counter);
      return;
    case MsgId::kCalStart:
      if (n != 0) break;
      ack(f, h_.start_calibration());
      return;
    case MsgId::kCalAbort:
      if (n != 0) break;
      ack(f, h_.abort_calibration());
      return;
    case MsgId::kReboot: {
      if (n != 0) break;
      const AckCode c = h_.reboot();
      if (c == AckCode::kOk) reboot_requested_ = true;
      ack(f, c);
      return;
    }
    case MsgId::kParamWrite: {
      ParamWrite w;
      if (!decode(body, n, ver, &w)) break;
      std::uint32_t detail = 0;
      const AckCode c = h_.write_params(w, &detail);
      ack(f, c, detail);
      return;
    }
    case MsgId::kFwBegin: {
      ImageHeader hdr;
      if (!decode(body, n, ver, &hdr)) break;
      const AckCode c = h_.fw_begin(hdr);
      if (c == AckCode::kOk) {
        fw_active_ = true;
        fw_hdr_ = hdr;
        fw_received_ = 0;
        fw_sha_.reset();
        fw_mac_ = ImageMac(key_, key_len_, hdr);
      }
      ack(f, c);
      return;
    }
    case MsgId::kFwChunk: {
      FwChunk c;
      if (!decode(body, n, ver, &c)) break;
      if (!fw_active_) {
        ack(f, AckCode::kWrongState);
        return;
      }
      if (c.offset != fw_received_ || c.len > fw_hdr_.image_bytes - fw_received_) {
        ack(f, AckCode::kBadOffset, fw_received_);
        return;
      }
      const AckCode r = h_.fw_write(c.offset, c.data, c.len);
      if (r == AckCode::kOk) {
        fw_sha_.update(c.data, c.len);
        fw_mac_.update(c.data, c.len);
        fw_received_ += c.len;
      }
      ack(f, r, fw_received_);
      return;
    }
    case MsgId::kFwCommit: {
      FwCommit c;
      if (!decode(body, n, ver, &c)) break;
      if (!fw_active_ || fw_received_ != fw_hdr_.image_bytes) {
        ack(f, AckCode::kWrongState, fw_received_);
        return;
      }
      std::uint8_t digest[kSha256DigestBytes];
      fw_sha_.finish(digest);
      std::uint8_t tag[kImageTagBytes];
      fw_mac_.finish(tag);
      fw_active_ = false;
      if (!equal_ct(digest, fw_hdr_.digest, kSha256DigestBytes)) {
        ack(f, AckCode::kDigestMismatch);
        return;
      }
      if (!equal_ct(tag, c.tag, kImageTagBytes)) {  // not made with this board's key
        ++stats_.auth_failures;
        ack(f, AckCode::kAuthFailed);
        return;
      }
      ack(f, h_.fw_commit(fw_hdr_, c.tag), fw_received_);
      return;
    }
    default:
      ack(f, AckCode::kUnknownMessage);
      return;
  }
  ++stats_.malformed;
  ack(f, AckCode::kMalformed);
}

}  // namespace link
}  // namespace rins
