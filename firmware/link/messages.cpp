#include "link/messages.h"

#include <cmath>

#include "common/crc32.h"
#include "link/wire.h"

namespace rins {
namespace link {

bool msg_requires_auth(std::uint8_t msg_id) {
  return msg_id == static_cast<std::uint8_t>(MsgId::kCalStart) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kCalAbort) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kReboot) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kParamWrite) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kFwBegin) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kFwChunk) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kFwCommit) ||
         msg_id == static_cast<std::uint8_t>(MsgId::kKeySet);
}

std::uint8_t auth_payload_version(std::uint8_t msg_id) {
  return msg_id == static_cast<std::uint8_t>(MsgId::kCalStart) ||
                 msg_id == static_cast<std::uint8_t>(MsgId::kCalAbort) ||
                 msg_id == static_cast<std::uint8_t>(MsgId::kReboot) ||
                 msg_id == static_cast<std::uint8_t>(MsgId::kFwCommit)
             ? 2u
             : 1u;
}

const char* ack_code_name(AckCode c) {
  switch (c) {
    case AckCode::kOk: return "ok";
    case AckCode::kUnknownMessage: return "unknown message";
    case AckCode::kMalformed: return "malformed payload";
    case AckCode::kPayloadVersion: return "unsupported payload version";
    case AckCode::kAuthFailed: return "authentication failed (missing or wrong MAC)";
    case AckCode::kReplay: return "replayed command (counter not fresh)";
    case AckCode::kWrongState: return "not allowed in the current state";
    case AckCode::kRejected: return "rejected by the board";
    case AckCode::kBadOffset: return "firmware chunk at the wrong offset";
    case AckCode::kDigestMismatch: return "firmware image digest mismatch";
    case AckCode::kProtocolVersion: return "protocol version mismatch";
    case AckCode::kBusy: return "board busy";
    case AckCode::kCounterAhead: return "command counter too far ahead of the board's";
    case AckCode::kParamRange: return "parameter out of range";
    case AckCode::kParamSingular: return "compensation matrix singular";
  }
  return "unknown code";
}

const char* busy_state_text(std::uint32_t detail) {
  switch (detail) {
    case static_cast<std::uint32_t>(BusyState::kCalibration): return "calibration running (started by another client)";
    case static_cast<std::uint32_t>(BusyState::kFirmwareUpdate): return "firmware update in progress (another client)";
    default: return "another client holds a write in progress";
  }
}

const char* link_mode_name(std::uint8_t mode) {
  static const char* const names[] = {"boot", "idle", "coarse-align", "fine-align",
                                      "calibrating", "navigating", "fault", "updating"};
  return mode < 8 ? names[mode] : "unknown";
}

const char* cal_state_name(std::uint8_t s) {
  static const char* const names[] = {"none", "running", "done", "aborted", "failed"};
  return s < 5 ? names[s] : "unknown";
}

namespace {
std::size_t finish(const Writer& w) { return w.ok() ? w.size() : 0; }
}  // namespace

// ---- StatusInfo -----------------------------------------------------------------------------------
std::size_t encode(const StatusInfo& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u32(m.fw_version);
  w.u8(m.protocol);
  w.u8(m.mode);
  w.u8(m.cal_state);
  w.u32(m.uptime_ms);
  w.f32(m.cal_progress);
  w.f32(m.cal_elapsed_s);
  w.f32(m.cal_total_s);
  w.f32(m.telemetry_rate_hz);
  w.u32(m.board_id);
  w.u64(m.auth_counter);
  w.u32(m.rx_frames);
  w.u32(m.rx_crc_errors);
  w.u32(m.auth_failures);
  w.u32(m.tx_dropped);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, StatusInfo* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->fw_version = r.u32();
  m->protocol = r.u8();
  m->mode = r.u8();
  m->cal_state = r.u8();
  m->uptime_ms = r.u32();
  m->cal_progress = r.f32();
  m->cal_elapsed_s = r.f32();
  m->cal_total_s = r.f32();
  m->telemetry_rate_hz = r.f32();
  m->board_id = r.u32();
  m->auth_counter = r.u64();
  m->rx_frames = r.u32();
  m->rx_crc_errors = r.u32();
  m->auth_failures = r.u32();
  m->tx_dropped = r.u32();
  return r.done();
}

// ---- Telemetry ------------------------------------------------------------------------------------
std::size_t encode(const Telemetry& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.f64(m.t_s);
  w.u8(m.mode);
  w.u8(m.cal_state);
  w.f32(m.cal_progress);
  w.f64(m.lat_rad);
  w.f64(m.lon_rad);
  w.f32(m.height_m);
  for (int i = 0; i < 3; ++i) w.f32(m.vel_enu_mps[i]);
  w.f32(m.roll_deg);
  w.f32(m.pitch_deg);
  w.f32(m.heading_deg);
  w.u8(static_cast<std::uint8_t>(kNumParams));
  for (int i = 0; i < kNumParams; ++i) w.f32(m.est[i]);
  for (int i = 0; i < kNumParams; ++i) w.f32(m.sigma[i]);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Telemetry* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->t_s = r.f64();
  m->mode = r.u8();
  m->cal_state = r.u8();
  m->cal_progress = r.f32();
  m->lat_rad = r.f64();
  m->lon_rad = r.f64();
  m->height_m = r.f32();
  for (int i = 0; i < 3; ++i) m->vel_enu_mps[i] = r.f32();
  m->roll_deg = r.f32();
  m->pitch_deg = r.f32();
  m->heading_deg = r.f32();
  if (r.u8() != kNumParams) return false;
  for (int i = 0; i < kNumParams; ++i) m->est[i] = r.f32();
  for (int i = 0; i < kNumParams; ++i) m->sigma[i] = r.f32();
  return r.done();
}

// ---- Results --------------------------------------------------------------------------------------
std::size_t encode(const Results& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u8(m.cal_state);
  w.u8(m.model);
  w.f64(m.duration_s);
  w.u8(static_cast<std::uint8_t>(kNumParams));
  for (int i = 0; i < kNumParams; ++i) {
    w.f64(m.params[i].value);
    w.f64(m.params[i].sigma);
  }
  const ValueSigma* att[3] = {&m.roll_deg, &m.pitch_deg, &m.heading_deg};
  for (int i = 0; i < 3; ++i) {
    w.f64(att[i]->value);
    w.f64(att[i]->sigma);
  }
  for (int i = 0; i < 3; ++i) {  // v2
    w.f64(m.lever_total_mm[i].value);
    w.f64(m.lever_total_mm[i].sigma);
  }
  w.f64(m.path_s);
  w.u32(m.epochs);
  w.u32(m.scalar_updates);
  w.u32(m.gated);
  w.u32(m.recoveries);
  w.u32(m.covariance_resets);
  w.u8(m.calibrated_start);
  w.u8(m.reference_attitude);
  w.f64(m.relinearised_at_path_s);  // v3
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Results* m) {
  if (ver < 1 || ver > 3) return false;
  Reader r(p, n);
  m->cal_state = r.u8();
  m->model = r.u8();
  m->duration_s = r.f64();
  if (r.u8() != kNumParams) return false;
  for (int i = 0; i < kNumParams; ++i) {
    m->params[i].value = r.f64();
    m->params[i].sigma = r.f64();
  }
  ValueSigma* att[3] = {&m->roll_deg, &m->pitch_deg, &m->heading_deg};
  for (int i = 0; i < 3; ++i) {
    att[i]->value = r.f64();
    att[i]->sigma = r.f64();
  }
  m->have_filter = ver >= 2;
  if (ver >= 2) {
    for (int i = 0; i < 3; ++i) {
      m->lever_total_mm[i].value = r.f64();
      m->lever_total_mm[i].sigma = r.f64();
    }
    m->path_s = r.f64();
    m->epochs = r.u32();
    m->scalar_updates = r.u32();
    m->gated = r.u32();
    m->recoveries = r.u32();
    m->covariance_resets = r.u32();
    m->calibrated_start = r.u8();
    m->reference_attitude = r.u8();
  }
  m->relinearised_at_path_s = ver >= 3 ? r.f64() : -1.0;
  return r.done();
}

// ---- ParamValues ----------------------------------------------------------------------------------
std::size_t encode(const ParamValues& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u8(static_cast<std::uint8_t>(kNumParams));
  for (int i = 0; i < kNumParams; ++i) w.f64(m.value[i]);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ParamValues* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  if (r.u8() != kNumParams) return false;
  for (int i = 0; i < kNumParams; ++i) m->value[i] = r.f64();
  return r.done();
}

// ---- ParamWrite -----------------------------------------------------------------------------------
std::size_t encode(const ParamWrite& m, std::uint8_t* out, std::size_t cap) {
  if (m.count == 0 || m.count > kNumParams) return 0;
  Writer w(out, cap);
  w.u8(m.count);
  for (int i = 0; i < m.count; ++i) {
    w.u8(m.index[i]);
    w.f64(m.value[i]);
  }
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ParamWrite* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->count = r.u8();
  if (!r.ok() || m->count == 0 || m->count > kNumParams) return false;
  for (int i = 0; i < m->count; ++i) {
    m->index[i] = r.u8();
    m->value[i] = r.f64();
    if (m->index[i] >= kNumParams || !std::isfinite(m->value[i])) return false;
  }
  return r.done();
}

// ---- AuthInfo, TelemetryRate ----------------------------------------------------------------------
std::size_t encode(const AuthInfo& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u32(m.board_id);
  w.u64(m.last_counter);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, AuthInfo* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->board_id = r.u32();
  m->last_counter = r.u64();
  return r.done();
}
std::size_t encode(const TelemetryRate& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.f32(m.rate_hz);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, TelemetryRate* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->rate_hz = r.f32();
  return r.done() && std::isfinite(m->rate_hz) && m->rate_hz >= 0.0f;
}

// ---- ImageHeader, FwChunk -------------------------------------------------------------------------
std::size_t encode(const ImageHeader& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u32(m.magic);
  w.u32(m.image_bytes);
  w.u32(m.fw_version);
  w.u32(m.target_id);
  w.bytes(m.digest, kSha256DigestBytes);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ImageHeader* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->magic = r.u32();
  m->image_bytes = r.u32();
  m->fw_version = r.u32();
  m->target_id = r.u32();
  r.bytes(m->digest, kSha256DigestBytes);
  return r.done() && m->magic == kImageMagic;
}
std::size_t encode(const FwChunk& m, std::uint8_t* out, std::size_t cap) {
  if (m.len > kFwChunkMax) return 0;
  Writer w(out, cap);
  w.u32(m.offset);
  w.u16(m.len);
  w.bytes(m.data, m.len);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, FwChunk* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->offset = r.u32();
  m->len = r.u16();
  if (!r.ok() || m->len == 0 || m->len > kFwChunkMax) return false;
  m->data = r.cursor();
  r.skip(m->len);
  return r.done();
}

std::size_t encode(const KeySet& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u8(m.key_len);
  w.bytes(m.wrapped, kKeyWrapBytes);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, KeySet* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->key_len = r.u8();
  r.bytes(m->wrapped, kKeyWrapBytes);
  return r.done();
}

std::size_t encode(const FwCommit& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.bytes(m.tag, kImageTagBytes);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, FwCommit* m) {
  if (ver != 2) return false;
  Reader r(p, n);
  r.bytes(m->tag, kImageTagBytes);
  return r.done();
}

// ---- Ack ------------------------------------------------------------------------------------------
std::size_t encode(const Ack& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u8(m.request);
  w.u8(static_cast<std::uint8_t>(m.code));
  w.u32(m.detail);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Ack* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->request = r.u8();
  const std::uint8_t c = r.u8();
  m->detail = r.u32();
  if (c > kMaxAckCode) return false;
  m->code = static_cast<AckCode>(c);
  return r.done();
}

// ---- EmuStep, EmuTime (bridge-level) -------------------------------------------------------------
std::size_t encode(const EmuStep& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u32(m.cycles);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, EmuStep* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->cycles = r.u32();
  return r.done() && m->cycles >= 1 && m->cycles <= kEmuStepMax;
}
std::size_t encode(const EmuTime& m, std::uint8_t* out, std::size_t cap) {
  Writer w(out, cap);
  w.u64(m.cycles);
  w.f64(m.t_s);
  return finish(w);
}
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, EmuTime* m) {
  if (ver != 1) return false;
  Reader r(p, n);
  m->cycles = r.u64();
  m->t_s = r.f64();
  return r.done();
}

// ---- image file header ----------------------------------------------------------------------------
std::size_t encode_image_file_header(const ImageHeader& h, std::uint8_t out[kImageFileHeaderBytes]) {
  for (std::size_t i = 0; i < kImageFileHeaderBytes; ++i) out[i] = 0;
  if (encode(h, out, 48) != 48) return 0;
  const std::uint32_t crc = crc32(out, 60);
  for (int i = 0; i < 4; ++i) out[60 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
  return kImageFileHeaderBytes;
}
bool decode_image_file_header(const std::uint8_t* p, std::size_t n, ImageHeader* h) {
  if (n < kImageFileHeaderBytes) return false;
  Reader r(p + 60, 4);
  if (r.u32() != crc32(p, 60)) return false;
  for (int i = 48; i < 60; ++i) {
    if (p[i] != 0) return false;
  }
  return decode(p, 48, 1, h);
}

}  // namespace link
}  // namespace rins
