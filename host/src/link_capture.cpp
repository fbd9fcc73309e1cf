#include "link_capture.h"

#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/imu_params.h"
#include "common/units.h"
#include "link/messages.h"

namespace rins::host {

void encode_capture_record_header(std::uint64_t host_time_us, std::uint32_t frame_bytes,
                                  std::uint8_t out[kCaptureRecordHeaderBytes]) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(host_time_us >> (8 * i));
  for (int i = 0; i < 4; ++i) out[8 + i] = static_cast<std::uint8_t>(frame_bytes >> (8 * i));
}

std::string telemetry_csv_header() {
  std::string s =
      "t_s,mode,cal_state,cal_progress,lat_deg,lon_deg,h_m,vE_mps,vN_mps,vU_mps,roll_deg,pitch_deg,heading_deg";
  for (int i = 0; i < link::kNumParams; ++i) {
    s += ',';
    s += imu_param_info(i).name;
    s += ',';
    s += imu_param_info(i).name;
    s += ".sigma";
  }
  s += '\n';
  return s;
}

std::string telemetry_csv_row(const link::Telemetry& t) {
  std::ostringstream f;
  f.precision(10);
  f << t.t_s << ',' << link::link_mode_name(t.mode) << ',' << link::cal_state_name(t.cal_state) << ',' << t.cal_progress
    << ',' << t.lat_rad / units::kDeg_rad << ',' << t.lon_rad / units::kDeg_rad << ',' << t.height_m << ',' << t.vel_enu_mps[0] << ',' << t.vel_enu_mps[1] << ',' << t.vel_enu_mps[2]
    << ',' << t.roll_deg << ',' << t.pitch_deg << ',' << t.heading_deg;
  for (int i = 0; i < link::kNumParams; ++i) f << ',' << t.est[i] << ',' << t.sigma[i];
  f << '\n';
  return f.str();
}

CaptureStats read_capture(const std::string& path,
                          const std::function<void(std::uint64_t, const link::Telemetry&)>& on_telemetry) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CaptureError(path + ": cannot open", 0);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (b.size() < sizeof kCaptureMagic || std::memcmp(b.data(), kCaptureMagic, sizeof kCaptureMagic) != 0)
    throw CaptureError(path + ": not a rins link capture (no RINSLNK1 magic)", 0);
  CaptureStats st;
  std::size_t off = sizeof kCaptureMagic;
  auto bad = [&](std::uint64_t at, std::uint64_t* counter) {
    if (st.bad_frames + st.bad_telemetry == 0) st.first_bad_offset = at;
    ++*counter;
  };
  while (off < b.size()) {
    if (b.size() - off < kCaptureRecordHeaderBytes) {
      st.truncated = true;
      st.truncated_offset = off;
      break;
    }
    std::uint64_t us = 0;
    std::uint32_t len = 0;
    for (int i = 0; i < 8; ++i) us |= static_cast<std::uint64_t>(b[off + i]) << (8 * i);
    for (int i = 0; i < 4; ++i) len |= static_cast<std::uint32_t>(b[off + 8 + i]) << (8 * i);
    const std::size_t rec = off;
    off += kCaptureRecordHeaderBytes;
    if (len > b.size() - off) {
      st.truncated = true;
      st.truncated_offset = rec;
      break;
    }
    ++st.records;
    // One record must be exactly one good frame.
    link::FrameDecoder dec;
    link::Frame fr;
    bool got = false;
    const std::size_t used = len <= link::kMaxFrame ? dec.feed(&b[off], len, &fr, &got) : 0;
    if (!got || used != len || dec.stats().discarded_bytes != 0) {
      bad(rec, &st.bad_frames);
    } else if (fr.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kTelemetry)) {
      link::Telemetry t;
      if (link::decode(fr.payload, fr.hdr.len, fr.hdr.payload_ver, &t)) {
        ++st.telemetry;
        on_telemetry(us, t);
      } else {
        bad(rec, &st.bad_telemetry);
      }
    } else {
      ++st.other_frames;
    }
    off += len;
  }
  return st;
}

}  // namespace rins::host
