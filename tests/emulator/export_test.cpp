// rins-emu export: a generated recording as CSV (one row per frame, the values of the recording's
// own frames, time stamps on the scenario axis), --decimate/--from-s/--to-s, a link capture as the
// telemetry CSV; damaged, truncated and foreign files give exit 2 naming the offset.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "common/fpga_frame.h"
#include "common/recording.h"
#include "emu/recording.h"
#include "link/frame.h"
#include "link/messages.h"
#include "link_capture.h"

namespace {
const std::string kBin = RINS_EMU_BIN;
const std::string kScn = std::string(RINS_SOURCE_DIR) + "/scenarios/short-static.toml";
const std::string kTmp = ::testing::TempDir() + "emu_export_" + std::to_string(::getpid());

struct CmdResult {
  int status;
  std::string err;
};
CmdResult run(const std::string& args) {
  const std::string errf = kTmp + ".err";
  const int rc = std::system((kBin + " " + args + " 2> " + errf).c_str());
  std::ifstream f(errf);
  CmdResult r{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, std::string(std::istreambuf_iterator<char>(f), {})};
  std::remove(errf.c_str());
  return r;
}
std::vector<char> bytes(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(f), {});
}
void write_bytes(const std::string& p, const std::vector<char>& b) {
  std::ofstream f(p, std::ios::binary);
  f.write(b.data(), static_cast<std::streamsize>(b.size()));
}
// CSV lines split into fields; lines[0] is the header.
std::vector<std::vector<std::string>> read_csv(const std::string& p) {
  std::ifstream f(p);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

constexpr int kFrames = 2000;  // 0.5 s at 4 kHz

std::string generate(const std::string& tag) {
  const std::string rec = kTmp + "_" + tag + ".rec";
  EXPECT_EQ(run("generate --scenario " + kScn + " --out " + rec + " --duration-s 0.5 --seed 9 > /dev/null").status, 0);
  return rec;
}
}  // namespace

TEST(Export, RecordingRowsAreTheFrames) {
  const std::string rec = generate("a"), csv = kTmp + "_a.csv";
  const CmdResult r = run("export " + rec + " --out " + csv);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("2000 of 2000 frames written"), std::string::npos) << r.err;
  const auto rows = read_csv(csv);
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kFrames + 1));
  const std::vector<std::string> header = {
      "frame", "t_s", "seq", "time_us", "fog_x_counts", "fog_y_counts", "fog_z_counts", "fog_x_status",
      "fog_y_status", "fog_z_status", "flags", "piga_x_counter_pulses", "piga_y_counter_pulses",
      "piga_z_counter_pulses", "enc_outer_deg", "enc_inner_deg", "enc_outer_age_us", "enc_inner_age_us",
      "frame_check"};
  EXPECT_EQ(rows[0], header);
  rins::emu::RecordingReader reader(rec);
  const double t0 = reader.header().first_frame_time_s;
  EXPECT_DOUBLE_EQ(t0, 250e-6);  // the emulator's first frame ends at Ts
  std::uint8_t raw[rins::kFrameBytes];
  rins::FpgaFrame f;
  long nonzero_fog = 0;
  for (int n = 0; n < kFrames; ++n) {
    ASSERT_TRUE(reader.next(raw));
    ASSERT_EQ(rins::decode_frame(raw, &f), rins::FrameDecode::kOk);
    const auto& c = rows[static_cast<std::size_t>(n) + 1];
    ASSERT_EQ(c.size(), header.size()) << n;
    EXPECT_EQ(std::stoul(c[0]), static_cast<unsigned long>(n));
    EXPECT_NEAR(std::stod(c[1]), t0 + n * 250e-6, 1e-9) << n;
    EXPECT_EQ(std::stoul(c[2]), f.seq);
    EXPECT_EQ(std::stoul(c[3]), f.time_us);
    EXPECT_EQ(std::stoul(c[3]), static_cast<unsigned long>(std::lround((n + 1) * 250.0)));
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::stol(c[4 + k]), f.fog_counts[k]) << n;
      EXPECT_EQ(std::stoul(c[7 + k]), f.fog_status[k]) << n;
      EXPECT_EQ(std::stoul(c[11 + k]), f.piga_count[k]) << n;
      nonzero_fog += f.fog_counts[k] != 0;
    }
    EXPECT_EQ(std::stoul(c[10]), f.flags);
    // 2^-32 revolution per LSB: the degrees give the register back
    EXPECT_EQ(std::llround(std::stod(c[14]) / 360.0 * 4294967296.0), f.enc_outer) << n;
    EXPECT_EQ(std::llround(std::stod(c[15]) / 360.0 * 4294967296.0), f.enc_inner) << n;
    EXPECT_EQ(std::stoul(c[16]), f.enc_outer_age_us);
    EXPECT_EQ(std::stoul(c[17]), f.enc_inner_age_us);
    EXPECT_EQ(c[18], "ok");
  }
  EXPECT_GT(nonzero_fog, kFrames);  // the Earth rate moves the FOG counts: the values are not all 0
  std::remove(rec.c_str());
  std::remove(csv.c_str());
}

TEST(Export, DecimateAndWindow) {
  const std::string rec = generate("b"), csv = kTmp + "_b.csv";
  ASSERT_EQ(run("export " + rec + " --out " + csv + " --decimate 40 --from-s 0.1 --to-s 0.2").status, 0);
  const auto rows = read_csv(csv);
  // frames n with n % 40 == 0 and 0.1 <= (n + 1) / 4000 <= 0.2: n = 400, 440, ..., 760
  ASSERT_EQ(rows.size(), 1u + 10u);
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(std::stoul(rows[i][0]), 400 + 40 * (i - 1));
  // To stdout by default.
  const std::string out = kTmp + "_b.stdout";
  ASSERT_EQ(run("export " + rec + " --decimate 1000 > " + out).status, 0);
  EXPECT_EQ(read_csv(out).size(), 1u + 2u);  // frames 0 and 1000
  EXPECT_EQ(run("export " + rec + " --decimate 0").status, 2);
  EXPECT_EQ(run("export " + rec + " --from-s 2 --to-s 1").status, 2);
}

TEST(Export, DamagedTruncatedForeign) {
  const std::string rec = generate("c"), bad = kTmp + "_c_bad.rec", csv = kTmp + "_c.csv";
  auto b = bytes(rec);
  // A flipped byte in the third block: exit 2 naming its offset, the other blocks exported.
  const std::size_t off = rins::rec::kFileHeaderBytes + 2 * (rins::rec::kBlockHeaderBytes + 256 * 64);
  auto d = b;
  d[off + 100] ^= 0x20;
  write_bytes(bad, d);
  CmdResult r = run("export " + bad + " --out " + csv);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("offset " + std::to_string(off) + ": bad block"), std::string::npos) << r.err;
  auto rows = read_csv(csv);
  ASSERT_EQ(rows.size(), 1u + kFrames - 256u);
  EXPECT_EQ(rows[512][0], "511");
  EXPECT_EQ(rows[513][0], "768");  // frames 512..767 were in the damaged block
  // Cut inside the last block.
  d.assign(b.begin(), b.end() - 1000);
  write_bytes(bad, d);
  r = run("export " + bad + " --out " + csv);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  // Not a recording, too short, missing.
  write_bytes(bad, std::vector<char>(200, 'x'));
  r = run("export " + bad);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("offset 0: not a rins recording (RINSREC) or link capture (RINSLNK1)"), std::string::npos) << r.err;
  write_bytes(bad, std::vector<char>(b.begin(), b.begin() + 60));
  r = run("export " + bad);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("offset 0"), std::string::npos) << r.err;
  r = run("export " + kTmp + "_does_not_exist.rec");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cannot open"), std::string::npos) << r.err;
}

namespace {
// A capture of `n` telemetry frames (t_s = 0.01 k, est[i] = k + i / 8) with an ACK between them;
// bad_at >= 0 corrupts the CRC of that telemetry frame.
std::vector<char> make_capture(int n, int bad_at, std::vector<rins::link::Telemetry>* sent) {
  using namespace rins;
  std::vector<char> out(host::kCaptureMagic, host::kCaptureMagic + sizeof host::kCaptureMagic);
  auto add = [&](std::uint8_t id, const std::uint8_t* payload, std::size_t len, std::uint64_t us, bool corrupt) {
    link::FrameHeader h;
    h.msg_id = id;
    h.len = static_cast<std::uint16_t>(len);
    std::uint8_t frame[link::kMaxFrame];
    const std::size_t fl = link::encode_frame(h, payload, len, frame, sizeof frame);
    if (corrupt) frame[fl - 1] ^= 0x01;
    std::uint8_t rh[host::kCaptureRecordHeaderBytes];
    host::encode_capture_record_header(us, static_cast<std::uint32_t>(fl), rh);
    out.insert(out.end(), rh, rh + sizeof rh);
    out.insert(out.end(), frame, frame + fl);
  };
  for (int k = 0; k < n; ++k) {
    link::Telemetry t;
    t.t_s = 0.01 * k;
    t.mode = static_cast<std::uint8_t>(k % 4);
    t.cal_progress = 0.5f;
    t.lat_rad = 0.49218 + 1e-9 * k;
    t.heading_deg = 123.25f;
    for (int i = 0; i < link::kNumParams; ++i) {
      t.est[i] = static_cast<float>(k) + static_cast<float>(i) / 8.0f;
      t.sigma[i] = i == 5 ? NAN : 0.25f;
    }
    std::uint8_t p[link::kMaxPayload];
    add(static_cast<std::uint8_t>(link::MsgId::kTelemetry), p, link::encode(t, p, sizeof p), 1000u * k, k == bad_at);
    if (k != bad_at) sent->push_back(t);
    link::Ack a;
    std::uint8_t q[16];
    add(static_cast<std::uint8_t>(link::MsgId::kAck), q, link::encode(a, q, sizeof q), 1000u * k + 1, false);
  }
  return out;
}
}  // namespace

TEST(Export, LinkCaptureAsTelemetryCsv) {
  std::vector<rins::link::Telemetry> sent;
  const std::string cap = kTmp + "_cap.rlk", csv = kTmp + "_cap.csv";
  write_bytes(cap, make_capture(12, -1, &sent));
  CmdResult r = run("export " + cap + " --out " + csv);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("12 of 12 telemetry messages written (24 frames, 12 other messages)"), std::string::npos) << r.err;
  auto rows = read_csv(csv);
  ASSERT_EQ(rows.size(), 13u);
  ASSERT_EQ(rows[0].size(), 13u + 2u * 34u);
  EXPECT_EQ(rows[0][0], "t_s");
  EXPECT_EQ(rows[0][13], "gyro.bias.x");
  EXPECT_EQ(rows[0][14], "gyro.bias.x.sigma");
  for (std::size_t k = 0; k < sent.size(); ++k) {
    const auto& c = rows[k + 1];
    ASSERT_EQ(c.size(), rows[0].size());
    EXPECT_DOUBLE_EQ(std::stod(c[0]), sent[k].t_s);
    EXPECT_EQ(c[1], rins::link::link_mode_name(sent[k].mode));
    EXPECT_NEAR(std::stod(c[4]), sent[k].lat_rad * 180.0 / M_PI, 1e-8);
    EXPECT_EQ(std::stof(c[12]), sent[k].heading_deg);
    for (int i = 0; i < 34; ++i) EXPECT_EQ(std::stof(c[13 + 2 * i]), sent[k].est[i]) << k << " " << i;
    EXPECT_EQ(c[13 + 2 * 5 + 1], "nan");
  }
  ASSERT_EQ(run("export " + cap + " --out " + csv + " --decimate 5").status, 0);
  EXPECT_EQ(read_csv(csv).size(), 1u + 3u);  // messages 0, 5, 10
  ASSERT_EQ(run("export " + cap + " --out " + csv + " --from-s 0.035 --to-s 0.07").status, 0);
  EXPECT_EQ(read_csv(csv).size(), 1u + 4u);  // t = 0.04 .. 0.07

  // A frame with a bad CRC: counted, the rest exported, exit 2 naming the record's offset.
  sent.clear();
  auto b = make_capture(12, 3, &sent);
  write_bytes(cap, b);
  r = run("export " + cap + " --out " + csv);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("1 record(s) not a good link frame"), std::string::npos) << r.err;
  // records: 12-byte header + frame (10 + payload + 4); telemetry payload 331 bytes, ACK 6 bytes
  const std::size_t bad_off = 8 + 3 * ((12 + 10 + 331 + 4) + (12 + 10 + 6 + 4));
  EXPECT_NE(r.err.find(": offset " + std::to_string(bad_off) + ": 1 record(s)"), std::string::npos) << r.err;
  EXPECT_EQ(read_csv(csv).size(), 1u + 11u);
  // Cut in the middle of the last record.
  b.resize(b.size() - 7);
  write_bytes(cap, b);
  r = run("export " + cap + " --out " + csv);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("cut inside the record"), std::string::npos) << r.err;
}

TEST(Export, EncoderAnglesWhileRotating) {
  // calib-store-short.toml: the path starts at 120 s, the first stage (outer axis) after 10 s static.
  const std::string rec = kTmp + "_rot.rec", csv = kTmp + "_rot.csv";
  ASSERT_EQ(run("generate --scenario " + std::string(RINS_SOURCE_DIR) +
                "/tests/app/scenarios/calib-store-short.toml --out " + rec + " --duration-s 132 > /dev/null")
                .status,
            0);
  ASSERT_EQ(run("export " + rec + " --out " + csv + " --from-s 131 --to-s 131.25").status, 0);
  const auto rows = read_csv(csv);
  ASSERT_EQ(rows.size(), 1u + 1001u);  // (n + 1) / 4000 s in [131, 131.25]
  rins::emu::RecordingReader reader(rec);
  std::uint8_t raw[rins::kFrameBytes];
  rins::FpgaFrame f;
  bool more = reader.next(raw);
  while (more && reader.frame_index() < 523999) more = reader.next(raw);  // frame 523999 ends at 131 s
  ASSERT_TRUE(more);
  double first = 0.0, last = 0.0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(std::stoull(rows[i][0]), reader.frame_index());
    ASSERT_EQ(rins::decode_frame(raw, &f), rins::FrameDecode::kOk);
    EXPECT_EQ(std::llround(std::stod(rows[i][14]) / 360.0 * 4294967296.0), f.enc_outer) << i;
    EXPECT_EQ(std::llround(std::stod(rows[i][15]) / 360.0 * 4294967296.0), f.enc_inner) << i;
    if (i == 1) first = std::stod(rows[i][14]);
    last = std::stod(rows[i][14]);
    if (i + 1 < rows.size()) {
      ASSERT_TRUE(reader.next(raw));
    }
  }
  // At the path's 20 deg/s from 131 s on (20 deg/s^2 from 130 s): 5 deg over the 0.25 s.
  EXPECT_NEAR(std::fabs(last - first), 5.0, 0.01);
  std::remove(rec.c_str());
  std::remove(csv.c_str());
}
