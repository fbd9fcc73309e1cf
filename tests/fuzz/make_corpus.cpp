// Writes the seed corpus of every fuzz target (tests/fuzz/corpus/<name>/) with the real encoders, so
// the seeds are valid inputs the fuzzer then mutates. Run: make_corpus tests/fuzz/corpus
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/fpga_frame.h"
#include "common/recording.h"
#include "link/auth.h"
#include "link/frame.h"
#include "link/messages.h"

using namespace rins;
using namespace rins::link;
namespace fs = std::filesystem;

namespace {
fs::path root;
void put(const std::string& target, const std::string& name, const std::vector<std::uint8_t>& b) {
  fs::create_directories(root / target);
  std::ofstream f(root / target / name, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
std::vector<std::uint8_t> frame(std::uint8_t id, std::uint16_t seq, const std::vector<std::uint8_t>& p) {
  FrameHeader h;
  h.msg_id = id;
  h.seq = seq;
  std::vector<std::uint8_t> out(kMaxFrame);
  out.resize(encode_frame(h, p.data(), p.size(), out.data(), out.size()));
  return out;
}
template <class T>
std::vector<std::uint8_t> enc(const T& m) {
  std::vector<std::uint8_t> out(kMaxPayload);
  out.resize(encode(m, out.data(), out.size()));
  return out;
}
std::vector<std::uint8_t> cat(std::vector<std::uint8_t> a, const std::vector<std::uint8_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  root = argv[1];
  StatusInfo st;
  st.fw_version = 0x010000;
  Telemetry tm;
  tm.est[3] = 1.5f;
  Results rs;
  rs.cal_state = 2;
  ParamValues pv;
  pv.value[0] = -0.017;
  ParamWrite pw;
  pw.count = 2;
  pw.index[0] = 3;
  pw.value[0] = 12.5;
  pw.index[1] = 33;
  pw.value[1] = 0.2;
  ImageHeader ih;
  ih.image_bytes = 4096;
  std::vector<std::uint8_t> chunk_data(100, 0xAB);
  FwChunk fc;
  fc.len = 100;
  fc.data = chunk_data.data();
  Ack ack;
  ack.code = AckCode::kReplay;
  // frame decoder: single frames, back-to-back frames, garbage between, corrupted CRC
  const auto f_status = frame(0x81, 1, enc(st));
  const auto f_tm = frame(0x80, 2, enc(tm));
  const auto f_empty = frame(0x01, 3, {});
  put("frame", "status", cat({7}, f_status));
  put("frame", "telemetry", cat({0}, f_tm));
  put("frame", "two_frames", cat(cat({13}, f_empty), f_status));
  auto bad = f_status;
  bad[12] ^= 1;
  put("frame", "bad_crc_then_good", cat(cat(cat({3}, bad), {0xA5, 0x5A, 1, 2, 3}), f_empty));
  put("frame", "oversize_len", {1, 0xA5, 0x5A, 1, 1, 1, 0, 0, 0, 0xFF, 0xFF, 0xA5});
  // messages: selector byte + payload
  put("messages", "status", cat({0}, enc(st)));
  put("messages", "telemetry", cat({1}, enc(tm)));
  put("messages", "results", cat({2}, enc(rs)));
  put("messages", "params", cat({3}, enc(pv)));
  put("messages", "param_write", cat({4}, enc(pw)));
  put("messages", "auth_info", cat({5}, enc(AuthInfo{9, 100})));
  put("messages", "telemetry_rate", cat({6}, enc(TelemetryRate{10.0f})));
  put("messages", "image_header", cat({7}, enc(ih)));
  put("messages", "fw_chunk", cat({8}, enc(fc)));
  put("messages", "ack", cat({9}, enc(ack)));
  std::vector<std::uint8_t> ifh(kImageFileHeaderBytes);
  encode_image_file_header(ih, ifh.data());
  put("messages", "image_file_header", cat({10}, ifh));
  // server: request frames, one authenticated write with the fuzz target's key, chunk-length prefixes
  const std::uint8_t key[32] = {7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7,
                                7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7};
  const auto body = enc(pw);
  std::vector<std::uint8_t> authed(body.size() + kAuthTrailerBytes);
  auth_wrap(key, 32, 0x31, 1, 1, 5, body.data(), body.size(), authed.data(), authed.size());
  auto with_len = [](const std::vector<std::uint8_t>& f) {
    std::vector<std::uint8_t> out;
    for (std::size_t i = 0; i < f.size(); i += 96) {
      const std::size_t n = std::min<std::size_t>(96, f.size() - i);
      out.push_back(static_cast<std::uint8_t>(n - 1));
      out.insert(out.end(), f.begin() + static_cast<long>(i), f.begin() + static_cast<long>(i + n));
    }
    return out;
  };
  put("server", "get_status", with_len(frame(0x01, 1, {})));
  put("server", "param_write_authed", with_len(frame(0x31, 2, authed)));
  put("server", "param_write_unauth", with_len(frame(0x31, 3, body)));
  put("server", "set_telemetry", with_len(frame(0x02, 4, enc(TelemetryRate{100.0f}))));
  put("server", "results_and_params", with_len(cat(frame(0x20, 5, {}), frame(0x30, 6, {}))));
  // isotp: 10-byte records (id selector, dlc, 8 data): FC CTS, SF, FF + CFs
  put("isotp", "fc_cts", {1, 8, 0x30, 0, 0, 0xCC, 0xCC, 0xCC, 0xCC, 0xCC});
  put("isotp", "single", {1, 8, 0x03, 1, 2, 3, 0xCC, 0xCC, 0xCC, 0xCC});
  put("isotp", "multi", {1, 8, 0x10, 20, 1, 2, 3, 4, 5, 6, 3, 8, 0x21, 7, 8, 9, 10, 11, 12, 13, 3, 8, 0x22, 14, 15,
                         16, 17, 18, 19, 20});
  // recording: a header, a header + two blocks, a header + damaged block
  rec::FileHeader h;
  h.fog_lsb_rad = 1e-7;
  h.piga_lsb_mps = 1e-6;
  std::vector<std::uint8_t> hdr(rec::kFileHeaderBytes);
  rec::encode_file_header(h, hdr.data());
  put("recording", "header_only", hdr);
  std::vector<std::uint8_t> frames(3 * kFrameBytes, 0x11);
  std::vector<std::uint8_t> blk(rec::kMaxBlockBytes);
  blk.resize(rec::encode_block(0, 0, frames.data(), 3, blk.data(), blk.size()));
  std::vector<std::uint8_t> blk2(rec::kMaxBlockBytes);
  blk2.resize(rec::encode_block(1, 3, frames.data(), 2, blk2.data(), blk2.size()));
  put("recording", "two_blocks", cat(cat(hdr, blk), blk2));
  auto dmg = blk;
  dmg[30] ^= 0xFF;
  put("recording", "damaged_block", cat(cat(hdr, dmg), blk2));
  put("recording", "truncated", cat(hdr, std::vector<std::uint8_t>(blk.begin(), blk.begin() + 40)));
  std::printf("corpus written to %s\n", root.string().c_str());
  return 0;
}
