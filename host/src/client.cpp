#include "client.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include "common/imu_params.h"
#include "link/auth.h"
#include "link/dev_key.h"
#include "link/sha256.h"

namespace rins::host {

using namespace rins::link;

Key default_dev_key() {
  Key k(kDevKeyBytes);
  development_key(k.data());
  return k;
}

const char* dev_key_warning() {
  return "WARNING: using the public development link key: anyone can command this board and sign "
         "its firmware. Give every delivered board its own key (rins keygen --out FILE, --key FILE)";
}

std::vector<std::uint8_t> image_tag(const Key& key, const ImageHeader& h, const std::uint8_t* body) {
  ImageMac mac(key.data(), key.size(), h);
  mac.update(body, h.image_bytes);
  std::vector<std::uint8_t> tag(kImageTagBytes);
  mac.finish(tag.data());
  return tag;
}

std::string ack_detail_text(const Ack& a) {
  if (a.code == AckCode::kParamRange && a.detail < static_cast<std::uint32_t>(kNumParams)) {
    const int i = static_cast<int>(a.detail);
    const ImuParamRange& r = imu_param_range(i);
    char buf[160];
    std::snprintf(buf, sizeof buf, "parameter %s out of range [%g, %g] %s (or not finite)", imu_param_info(i).name,
                  r.min, r.max, imu_param_info(i).unit);
    return buf;
  }
  if (a.code == AckCode::kParamSingular)
    return a.detail == 0 ? "compensation matrix singular (I + S_g, gyro scale/misalignment)"
                         : "compensation matrix singular (I + S_a, accel scale/misalignment)";
  return ack_code_name(a.code);
}

Key load_key_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw LinkError(LinkErrorKind::kUsage, path + ": cannot read key file");
  const std::vector<std::uint8_t> raw((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::string hex;
  bool all_hex = true;
  for (std::uint8_t c : raw) {
    if (std::isspace(c)) continue;
    if (!std::isxdigit(c)) {
      all_hex = false;
      break;
    }
    hex += static_cast<char>(c);
  }
  Key k;
  if (all_hex && hex.size() % 2 == 0 && hex.size() >= 64 && hex.size() <= 128) {
    for (std::size_t i = 0; i < hex.size(); i += 2)
      k.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  } else {
    k = raw;
  }
  if (k.size() < 32 || k.size() > kMaxAuthKeyBytes)
    throw LinkError(LinkErrorKind::kUsage,
                    path + ": key must be 32..64 bytes (raw) or 64..128 hex digits, got " + std::to_string(k.size()) +
                        " bytes");
  return k;
}

[[noreturn]] void throw_ack(const Ack& a, const std::string& what) {
  const std::string msg = what + " refused by the board: " + ack_detail_text(a);
  switch (a.code) {
    case AckCode::kAuthFailed:
    case AckCode::kReplay:
    case AckCode::kCounterAhead:
      throw LinkError(LinkErrorKind::kAuthRefused, msg);
    case AckCode::kProtocolVersion:
      throw LinkError(LinkErrorKind::kVersionMismatch,
                      "protocol version mismatch: the board speaks protocol " + std::to_string(a.detail) +
                          ", this host speaks " + std::to_string(kProtocolVersion));
    case AckCode::kPayloadVersion:
      throw LinkError(LinkErrorKind::kVersionMismatch, msg);
    case AckCode::kBusy:
      throw LinkError(LinkErrorKind::kBusy, std::string("board busy: ") + busy_state_text(a.detail) + "; " + what +
                                                " not sent to the board");
    default:
      throw LinkError(LinkErrorKind::kRefused, msg);
  }
}

LinkClient::LinkClient(std::unique_ptr<Transport> t, Key key, int timeout_ms)
    : t_(std::move(t)), key_(std::move(key)), timeout_ms_(timeout_ms) {}

void LinkClient::send(MsgId id, std::uint16_t seq, const std::vector<std::uint8_t>& payload, std::uint8_t ver) {
  FrameHeader h;
  h.msg_id = static_cast<std::uint8_t>(id);
  h.payload_ver = ver;
  h.seq = seq;
  std::vector<std::uint8_t> buf(kMaxFrame);
  const std::size_t n = encode_frame(h, payload.data(), payload.size(), buf.data(), buf.size());
  if (n == 0) throw LinkError(LinkErrorKind::kProtocol, "request payload too long");
  t_->write(buf.data(), n);
}

void LinkClient::handle_frame(const Frame& f) {
  RawFrame r{f.hdr, std::vector<std::uint8_t>(f.payload, f.payload + f.hdr.len)};
  if (on_frame) on_frame(r, f.payload - kHeaderBytes, kHeaderBytes + f.hdr.len + kCrcBytes);
  if (f.hdr.protocol != kProtocolVersion) {
    throw LinkError(LinkErrorKind::kVersionMismatch,
                    "protocol version mismatch: the board speaks protocol " + std::to_string(f.hdr.protocol) +
                        ", this host speaks " + std::to_string(kProtocolVersion));
  }
  if (f.hdr.msg_id == static_cast<std::uint8_t>(MsgId::kTelemetry)) {
    Telemetry t;
    if (decode(f.payload, f.hdr.len, f.hdr.payload_ver, &t)) {
      if (on_telemetry) on_telemetry(t);
    }
    return;
  }
  if (f.hdr.flags & kFlagResponse) responses_.push_back(std::move(r));
}

bool LinkClient::read_some(int timeout_ms) {
  std::uint8_t buf[4096];
  const std::size_t n = t_->read(buf, sizeof buf, timeout_ms);
  const std::uint8_t* p = buf;
  std::size_t left = n;
  for (;;) {
    Frame f;
    bool got = false;
    const std::size_t used = dec_.feed(p, left, &f, &got);
    p += used;
    left -= used;
    if (got) handle_frame(f);
    else if (left == 0) break;
  }
  return n > 0;
}

bool LinkClient::poll(int timeout_ms) {
  const bool any = read_some(timeout_ms);
  responses_.clear();  // nobody waits for them
  return any;
}

RawFrame LinkClient::request(MsgId id, const std::vector<std::uint8_t>& payload, std::uint8_t ver) {
  const std::uint16_t seq = ++seq_;
  const std::uint32_t crc_before = dec_.stats().crc_errors;
  send(id, seq, payload, ver);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms_);
  for (;;) {
    for (auto it = responses_.begin(); it != responses_.end(); ++it) {
      if (it->hdr.seq == seq) {
        RawFrame r = std::move(*it);
        responses_.clear();  // older responses are stale
        if (r.hdr.msg_id == static_cast<std::uint8_t>(MsgId::kAck)) {
          Ack a;
          if (decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &a) &&
              (a.code == AckCode::kProtocolVersion || a.code == AckCode::kPayloadVersion ||
               a.code == AckCode::kUnknownMessage))
            throw_ack(a, "request");
        }
        return r;
      }
    }
    responses_.clear();
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      const std::uint32_t bad = dec_.stats().crc_errors - crc_before;
      if (bad > 0)
        throw LinkError(LinkErrorKind::kBadCrc, t_->describe() + ": no valid answer, " + std::to_string(bad) +
                                                    " frame(s) with a bad CRC received");
      throw LinkError(LinkErrorKind::kTimeout, t_->describe() + ": no answer from the board within " +
                                                   std::to_string(timeout_ms_) + " ms");
    }
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count());
    read_some(left < 50 ? (left > 0 ? left : 1) : 50);
  }
}

namespace {
template <class T>
T decode_as(const RawFrame& r, MsgId expect, const char* what) {
  if (expect != MsgId::kAck && r.hdr.msg_id == static_cast<std::uint8_t>(MsgId::kAck)) {
    Ack a;
    if (decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &a)) throw_ack(a, what);
  }
  if (r.hdr.msg_id != static_cast<std::uint8_t>(expect))
    throw LinkError(LinkErrorKind::kProtocol, std::string(what) + ": unexpected answer (message id " +
                                                  std::to_string(r.hdr.msg_id) + ")");
  T m;
  if (!decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &m)) {
    if (r.hdr.payload_ver != 1)
      throw LinkError(LinkErrorKind::kVersionMismatch, std::string(what) + ": board sent payload version " +
                                                           std::to_string(r.hdr.payload_ver) + ", host knows 1");
    throw LinkError(LinkErrorKind::kProtocol, std::string(what) + ": malformed answer");
  }
  return m;
}
}  // namespace

Ack LinkClient::expect_ack(const RawFrame& r, MsgId req) {
  Ack a = decode_as<Ack>(r, MsgId::kAck, "command");
  if (a.request != static_cast<std::uint8_t>(req))
    throw LinkError(LinkErrorKind::kProtocol, "ack for the wrong request");
  return a;
}

StatusInfo LinkClient::status() { return decode_as<StatusInfo>(request(MsgId::kGetStatus), MsgId::kStatus, "status"); }

void LinkClient::set_telemetry_rate(float hz) {
  std::vector<std::uint8_t> p(8);
  p.resize(encode(TelemetryRate{hz}, p.data(), p.size()));
  const Ack a = expect_ack(request(MsgId::kSetTelemetry, p), MsgId::kSetTelemetry);
  if (a.code != AckCode::kOk) throw_ack(a, "telemetry rate");
}

void LinkClient::start_calibration() {
  const Ack a = request_auth(MsgId::kCalStart, {});
  if (a.code != AckCode::kOk) throw_ack(a, "calibration start");
}
void LinkClient::abort_calibration() {
  const Ack a = request_auth(MsgId::kCalAbort, {});
  if (a.code != AckCode::kOk) throw_ack(a, "calibration abort");
}
void LinkClient::reboot() {
  const Ack a = request_auth(MsgId::kReboot, {});
  if (a.code != AckCode::kOk) throw_ack(a, "reboot");
}
EmuTime LinkClient::step(std::uint32_t cycles) {
  std::vector<std::uint8_t> p(8);
  p.resize(encode(EmuStep{cycles}, p.data(), p.size()));
  // The bridge answers when the cycles have run: allow them at least real-time speed (5 ms each).
  const int saved = timeout_ms_;
  timeout_ms_ = static_cast<int>(std::min<std::uint64_t>(INT32_MAX, saved + 5ull * cycles));
  RawFrame r;
  try {
    r = request(MsgId::kEmuStep, p);
  } catch (...) {
    timeout_ms_ = saved;
    throw;
  }
  timeout_ms_ = saved;
  return decode_as<EmuTime>(r, MsgId::kEmuTime, "step");
}

Results LinkClient::results() { return decode_as<Results>(request(MsgId::kGetResults), MsgId::kResults, "results"); }
ParamValues LinkClient::read_params() {
  return decode_as<ParamValues>(request(MsgId::kParamRead), MsgId::kParams, "parameter read");
}

Ack LinkClient::request_auth(MsgId id, const std::vector<std::uint8_t>& body) {
  return request_auth_with(id, [&body](std::uint64_t, std::uint32_t) { return body; });
}

Ack LinkClient::request_auth_with(MsgId id,
                                  const std::function<std::vector<std::uint8_t>(std::uint64_t, std::uint32_t)>& make_body) {
  if (!warned_ && is_development_key(key_.data(), key_.size())) {
    warned_ = true;
    if (on_warning) on_warning(dev_key_warning());
  }
  // Two attempts: a stale counter (the board restarted and moved to its replay mark since this
  // client read it) is refused without effect; the counter is read again and the command re-signed.
  Ack a;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!have_counter_) {
      const AuthInfo ai = decode_as<AuthInfo>(request(MsgId::kGetAuthInfo), MsgId::kAuthInfo, "auth info");
      counter_ = ai.last_counter;
      board_id_ = ai.board_id;
      have_counter_ = true;
    }
    const std::uint8_t ver = auth_payload_version(static_cast<std::uint8_t>(id));
    ++counter_;
    const std::vector<std::uint8_t> body = make_body(counter_, board_id_);
    std::vector<std::uint8_t> p(body.size() + kAuthTrailerBytes);
    const std::size_t n = auth_wrap(key_.data(), key_.size(), static_cast<std::uint8_t>(id), ver, board_id_,
                                    counter_, body.data(), body.size(), p.data(), p.size());
    p.resize(n);
    a = expect_ack(request(id, p, ver), id);
    if (a.code != AckCode::kReplay && a.code != AckCode::kCounterAhead) break;
    have_counter_ = false;
  }
  return a;
}

void LinkClient::write_params(const std::vector<std::pair<int, double>>& values) {
  for (std::size_t start = 0; start < values.size(); start += kNumParams) {
    ParamWrite w;
    w.count = static_cast<std::uint8_t>(std::min<std::size_t>(kNumParams, values.size() - start));
    for (int i = 0; i < w.count; ++i) {
      w.index[i] = static_cast<std::uint8_t>(values[start + i].first);
      w.value[i] = values[start + i].second;
    }
    std::vector<std::uint8_t> b(kMaxPayload);
    b.resize(encode(w, b.data(), b.size()));
    const Ack a = request_auth(MsgId::kParamWrite, b);
    if (a.code != AckCode::kOk) throw_ack(a, "parameter write");
  }
}

void LinkClient::set_key(const Key& new_key) {
  if (new_key.size() < kMinAuthKeyBytes || new_key.size() > kMaxAuthKeyBytes)
    throw LinkError(LinkErrorKind::kUsage, "new key must be 32..64 bytes");
  const Ack a = request_auth_with(MsgId::kKeySet, [&](std::uint64_t counter, std::uint32_t board_id) {
    std::uint8_t plain[kKeyWrapBytes] = {};
    std::memcpy(plain, new_key.data(), new_key.size());
    KeySet k;
    k.key_len = static_cast<std::uint8_t>(new_key.size());
    key_wrap(key_.data(), key_.size(), board_id, counter, plain, k.wrapped);
    std::vector<std::uint8_t> b(kMaxPayload);
    b.resize(encode(k, b.data(), b.size()));
    return b;
  });
  if (a.code != AckCode::kOk) throw_ack(a, "key set");
  if (a.detail != key_check(new_key.data(), new_key.size()))
    throw LinkError(LinkErrorKind::kProtocol, "key set: the board acknowledged with another key check value");
  key_ = new_key;
}

void LinkClient::flash(const std::vector<std::uint8_t>& file, const std::function<void(std::size_t, std::size_t)>& progress) {
  ImageHeader h;
  if (!decode_image_file_header(file.data(), file.size(), &h))
    throw LinkError(LinkErrorKind::kUsage, "image: not a rins firmware image (bad magic or header CRC)");
  if (file.size() != kImageFileHeaderBytes + std::size_t{h.image_bytes} + kImageTagBytes)
    throw LinkError(LinkErrorKind::kUsage, "image: header says " + std::to_string(h.image_bytes) +
                                               " body bytes + " + std::to_string(kImageTagBytes) +
                                               "-byte MAC, file has " +
                                               std::to_string(file.size() - kImageFileHeaderBytes) +
                                               " bytes after the header");
  std::uint8_t d[kSha256DigestBytes];
  Sha256::hash(file.data() + kImageFileHeaderBytes, h.image_bytes, d);
  if (!equal_ct(d, h.digest, kSha256DigestBytes))
    throw LinkError(LinkErrorKind::kUsage, "image: body does not match the header's SHA-256 digest");
  std::vector<std::uint8_t> b(64);
  b.resize(encode(h, b.data(), b.size()));
  Ack a = request_auth(MsgId::kFwBegin, b);
  if (a.code != AckCode::kOk) throw_ack(a, "firmware update");
  std::uint32_t off = 0;
  if (progress) progress(0, h.image_bytes);
  while (off < h.image_bytes) {
    FwChunk c;
    c.offset = off;
    c.len = static_cast<std::uint16_t>(std::min<std::size_t>(kFwChunkMax, h.image_bytes - off));
    c.data = file.data() + kImageFileHeaderBytes + off;
    std::vector<std::uint8_t> cb(kMaxPayload);
    cb.resize(encode(c, cb.data(), cb.size()));
    a = request_auth(MsgId::kFwChunk, cb);
    if (a.code != AckCode::kOk) throw_ack(a, "firmware chunk at offset " + std::to_string(off));
    off += c.len;
    if (a.detail != off) throw LinkError(LinkErrorKind::kProtocol, "firmware chunk: board is at a different offset");
    if (progress) progress(off, h.image_bytes);
  }
  FwCommit fc;
  std::memcpy(fc.tag, file.data() + kImageFileHeaderBytes + h.image_bytes, kImageTagBytes);
  std::vector<std::uint8_t> cm(kImageTagBytes);
  cm.resize(encode(fc, cm.data(), cm.size()));
  a = request_auth(MsgId::kFwCommit, cm);
  if (a.code == AckCode::kAuthFailed)
    throw LinkError(LinkErrorKind::kAuthRefused,
                    "firmware commit refused by the board: the image MAC does not verify (image not made with "
                    "this board's key: rins --key FILE mkimage)");
  if (a.code != AckCode::kOk) throw_ack(a, "firmware commit");
}

}  // namespace rins::host
