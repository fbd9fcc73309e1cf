// LinkClient over TCP against an emulated board (LinkServer + fake handler): every operation, and the
// failure kinds the CLI turns into one-line errors (no device, timeout, bad CRC, refused auth, version
// mismatch).
#include <gtest/gtest.h>

#include <random>

#include "client.h"
#include "link/sha256.h"
#include "tcp_board.h"

using namespace rins;
using namespace rins::host;
using rins::host::test::TcpBoard;

namespace {
LinkClient client(const TcpBoard& b, Key key = TcpBoard::key(), int timeout_ms = 800) {
  return LinkClient(open_transport("tcp://127.0.0.1:" + std::to_string(b.port)), std::move(key), timeout_ms);
}
LinkErrorKind kind_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const LinkError& e) {
    return e.kind;
  }
  ADD_FAILURE() << "no LinkError thrown";
  return LinkErrorKind::kIo;
}
std::vector<std::uint8_t> image_file(std::size_t n, std::uint32_t target, std::uint32_t seed,
                                     const Key& key = TcpBoard::key()) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> body(n);
  for (auto& b : body) b = static_cast<std::uint8_t>(rng());
  link::ImageHeader h;
  h.image_bytes = static_cast<std::uint32_t>(n);
  h.target_id = target;
  h.fw_version = 0x010200;
  link::Sha256::hash(body.data(), n, h.digest);
  std::vector<std::uint8_t> f(link::kImageFileHeaderBytes);
  link::encode_image_file_header(h, f.data());
  f.insert(f.end(), body.begin(), body.end());
  const std::vector<std::uint8_t> tag = image_tag(key, h, body.data());
  f.insert(f.end(), tag.begin(), tag.end());
  return f;
}
}  // namespace

TEST(ClientTcp, StatusResultsAndParams) {
  TcpBoard b;
  {
    std::lock_guard<std::mutex> l(b.m);
    b.h.status.mode = static_cast<std::uint8_t>(link::LinkMode::kCalibrating);
    for (int i = 0; i < link::kNumParams; ++i) b.h.results.params[i] = {1.0 / (i + 3), 0.01 * i};
  }
  {
  LinkClient c = client(b);
  const link::StatusInfo s = c.status();
  EXPECT_EQ(s.mode, static_cast<std::uint8_t>(link::LinkMode::kCalibrating));
  EXPECT_EQ(s.board_id, 0xB0A4D001u);
  const link::Results r = c.results();
  for (int i = 0; i < link::kNumParams; ++i) EXPECT_EQ(r.params[i].value, 1.0 / (i + 3));
  c.write_params({{0, 0.0123}, {33, -0.5}});
  const link::ParamValues p = c.read_params();
  EXPECT_EQ(p.value[0], 0.0123);
  EXPECT_EQ(p.value[33], -0.5);
  }  // the emulated board serves one connection at a time
  // a second client starts from the board's counter, so its commands are fresh too
  LinkClient c2 = client(b);
  c2.write_params({{1, 2.0}});
  EXPECT_EQ(c2.read_params().value[1], 2.0);
  std::lock_guard<std::mutex> l(b.m);
  EXPECT_EQ(b.h.param_writes, 2);
  EXPECT_EQ(b.h.counter, 2u);
}

TEST(ClientTcp, TelemetryStreamsAtTheRequestedRate) {
  TcpBoard b;
  LinkClient c = client(b);
  int n = 0;
  c.on_telemetry = [&](const link::Telemetry&) { ++n; };
  c.set_telemetry_rate(50.0f);
  // the fake board advances 5 ms of board time per pass: 50 Hz = one message per 4 passes
  for (int i = 0; i < 100 && n < 10; ++i) c.poll(50);
  EXPECT_GE(n, 10);
  c.set_telemetry_rate(0.0f);
}

TEST(ClientTcp, FlashWithProgressAndDigestCheck) {
  TcpBoard b;
  LinkClient c = client(b);
  const auto img = image_file(5000, 7, 1);
  std::vector<std::size_t> progress;
  c.flash(img, [&](std::size_t done, std::size_t) { progress.push_back(done); });
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.front(), 0u);
  EXPECT_EQ(progress.back(), 5000u);
  EXPECT_EQ(progress.size(), 1u + (5000 + link::kFwChunkMax - 1) / link::kFwChunkMax);
  {
    std::lock_guard<std::mutex> l(b.m);
    EXPECT_EQ(b.h.commits, 1);
    EXPECT_TRUE(std::equal(b.h.flash.begin(), b.h.flash.end(), img.begin() + link::kImageFileHeaderBytes));
  }
  // wrong target: refused by the board, one clear error
  EXPECT_EQ(kind_of([&] { c.flash(image_file(100, 9, 2)); }), LinkErrorKind::kRefused);
  // corrupted body: the host refuses before sending anything
  auto bad = image_file(100, 7, 3);
  bad[link::kImageFileHeaderBytes + 50] ^= 1;
  EXPECT_EQ(kind_of([&] { c.flash(bad); }), LinkErrorKind::kUsage);
  // an image made with another key (or a tampered MAC): the board refuses the commit
  EXPECT_EQ(kind_of([&] { c.flash(image_file(100, 7, 4, Key(32, 0x11))); }), LinkErrorKind::kAuthRefused);
  auto tampered = image_file(100, 7, 5);
  tampered.back() ^= 1;
  EXPECT_EQ(kind_of([&] { c.flash(tampered); }), LinkErrorKind::kAuthRefused);
  // no MAC at all (an image of the earlier format)
  auto untagged = image_file(100, 7, 6);
  untagged.resize(untagged.size() - link::kImageTagBytes);
  EXPECT_EQ(kind_of([&] { c.flash(untagged); }), LinkErrorKind::kUsage);
  std::lock_guard<std::mutex> l(b.m);
  EXPECT_EQ(b.h.commits, 1);
}

TEST(ClientTcp, CalibrationAndRebootAreSignedAndDevKeyWarned) {
  TcpBoard b;
  std::vector<std::string> warnings;
  {
    LinkClient c = client(b);
    c.on_warning = [&](const char* w) { warnings.emplace_back(w); };
    c.start_calibration();
    c.abort_calibration();
    c.reboot();
    std::lock_guard<std::mutex> l(b.m);
    EXPECT_EQ(b.h.cal_starts, 1);
    EXPECT_EQ(b.h.cal_aborts, 1);
    EXPECT_EQ(b.h.reboots, 1);
    EXPECT_EQ(b.h.counter, 3u);
  }  // the emulated board serves one connection at a time
  EXPECT_TRUE(warnings.empty());  // the board's own key
  {
    // the board moved on behind this client's back (a restart to its replay mark): the stale
    // counter is refused without effect, the client reads the counter again and re-signs
    LinkClient c = client(b);
    c.abort_calibration();
    {
      std::lock_guard<std::mutex> l(b.m);
      b.h.counter += 5000;
    }
    c.abort_calibration();
    std::lock_guard<std::mutex> l(b.m);
    EXPECT_EQ(b.h.cal_aborts, 3);
    EXPECT_EQ(b.h.counter, 5005u);
  }
  // the development key: warned once, before the first signed command
  LinkClient d = client(b, default_dev_key());
  d.on_warning = [&](const char* w) { warnings.emplace_back(w); };
  EXPECT_EQ(kind_of([&] { d.reboot(); }), LinkErrorKind::kAuthRefused);
  EXPECT_EQ(kind_of([&] { d.reboot(); }), LinkErrorKind::kAuthRefused);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("WARNING: using the public development link key"), std::string::npos);
}

TEST(ClientTcp, RefusalsNameTheParameterAndItsRange) {
  link::Ack a;
  a.code = link::AckCode::kParamRange;
  a.detail = 0;
  EXPECT_EQ(ack_detail_text(a), "parameter gyro.bias.x out of range [-1000, 1000] deg/h (or not finite)");
  a.detail = 33;
  EXPECT_EQ(ack_detail_text(a), "parameter timing.accel_lag out of range [-20, 20] ms (or not finite)");
  a.code = link::AckCode::kParamSingular;
  a.detail = 1;
  EXPECT_EQ(ack_detail_text(a), "compensation matrix singular (I + S_a, accel scale/misalignment)");
  a.code = link::AckCode::kCounterAhead;
  EXPECT_EQ(ack_detail_text(a), "command counter too far ahead of the board's");
}

TEST(ClientTcp, WrongKeyIsRefusedAuth) {
  TcpBoard b;
  LinkClient c = client(b, Key(32, 0x11));
  try {
    c.write_params({{0, 1.0}});
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_EQ(e.kind, LinkErrorKind::kAuthRefused);
    EXPECT_NE(std::string(e.what()).find("authentication failed"), std::string::npos) << e.what();
  }
  std::lock_guard<std::mutex> l(b.m);
  EXPECT_EQ(b.h.param_writes, 0);
}

TEST(ClientTcp, FailureKinds) {
  // nobody listening: pick a port that was just released
  int port;
  {
    TcpBoard tmp;
    port = tmp.port;
  }
  EXPECT_EQ(kind_of([&] { open_transport("tcp://127.0.0.1:" + std::to_string(port)); }), LinkErrorKind::kNoDevice);
  EXPECT_EQ(kind_of([&] { open_transport("tcpx://nope"); }), LinkErrorKind::kUsage);
  EXPECT_EQ(kind_of([&] { open_transport("tcp://127.0.0.1:99999"); }), LinkErrorKind::kUsage);

  TcpBoard b;
  b.fault = TcpBoard::Fault::kSilent;
  LinkClient c = client(b, TcpBoard::key(), 300);
  EXPECT_EQ(kind_of([&] { c.status(); }), LinkErrorKind::kTimeout);

  TcpBoard b2;
  b2.fault = TcpBoard::Fault::kCorruptTx;
  LinkClient c2 = client(b2, TcpBoard::key(), 300);
  EXPECT_EQ(kind_of([&] { c2.status(); }), LinkErrorKind::kBadCrc);
  EXPECT_GE(c2.decoder_stats().crc_errors, 1u);

  TcpBoard b3;
  b3.fault = TcpBoard::Fault::kProtocol2;
  LinkClient c3 = client(b3, TcpBoard::key(), 300);
  try {
    c3.status();
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_EQ(e.kind, LinkErrorKind::kVersionMismatch);
    EXPECT_NE(std::string(e.what()).find("board speaks protocol 2"), std::string::npos) << e.what();
  }
}
