// LinkServer with a fake handler: every request type, authentication (unauthenticated, wrong key,
// tampered, replayed, other board, counter jumps), payload/protocol versions, telemetry rate,
// firmware update with digest and image-MAC check.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "fake_handler.h"
#include "link/auth.h"
#include "link/wire.h"

using namespace rins::link;
using rins::link::test::FakeHandler;

namespace {
const std::uint8_t kKey[32] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
                               17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
constexpr std::uint32_t kBoard = 0xB0A4D001u;

struct Reply {
  FrameHeader hdr;
  std::vector<std::uint8_t> payload;
};

struct Rig {
  FakeHandler h;
  LinkServer s{h, kKey, sizeof kKey, kBoard};
  std::uint16_t seq = 1;
  FrameDecoder dec;

  std::vector<Reply> drain() {
    std::vector<Reply> out;
    std::uint8_t buf[512];
    for (;;) {
      const std::size_t n = s.take_tx(buf, sizeof buf);
      if (n == 0) break;
      const std::uint8_t* p = buf;
      std::size_t left = n;
      for (;;) {
        Frame f;
        bool got = false;
        const std::size_t used = dec.feed(p, left, &f, &got);
        p += used;
        left -= used;
        if (got) out.push_back({f.hdr, std::vector<std::uint8_t>(f.payload, f.payload + f.hdr.len)});
        else if (left == 0) break;
      }
    }
    return out;
  }
  void raw(std::uint8_t id, const std::vector<std::uint8_t>& payload, std::uint8_t ver = 1,
           std::uint8_t protocol = kProtocolVersion) {
    FrameHeader hdr;
    hdr.protocol = protocol;
    hdr.msg_id = id;
    hdr.payload_ver = ver;
    hdr.seq = seq++;
    std::vector<std::uint8_t> f(kMaxFrame);
    const std::size_t n = encode_frame(hdr, payload.data(), payload.size(), f.data(), f.size());
    ASSERT_GT(n, 0u);
    s.on_rx(f.data(), n);
  }
  Reply request(MsgId id, const std::vector<std::uint8_t>& payload = {}, std::uint8_t ver = 1) {
    raw(static_cast<std::uint8_t>(id), payload, ver);
    auto r = drain();
    EXPECT_EQ(r.size(), 1u);
    if (r.empty()) return {};
    EXPECT_EQ(r[0].hdr.seq, static_cast<std::uint16_t>(seq - 1));
    EXPECT_TRUE(r[0].hdr.flags & kFlagResponse);
    return r[0];
  }
  std::vector<std::uint8_t> authed(MsgId id, const std::vector<std::uint8_t>& body, std::uint64_t counter,
                                   const std::uint8_t* key = kKey, std::uint32_t board = kBoard) {
    std::vector<std::uint8_t> p(body.size() + kAuthTrailerBytes);
    const std::size_t n = auth_wrap(key, 32, static_cast<std::uint8_t>(id),
                                    auth_payload_version(static_cast<std::uint8_t>(id)), board, counter, body.data(),
                                    body.size(), p.data(), p.size());
    EXPECT_EQ(n, p.size());
    return p;
  }
  // An authenticated command at its payload version.
  Reply auth_request(MsgId id, const std::vector<std::uint8_t>& body, std::uint64_t counter) {
    return request(id, authed(id, body, counter), auth_payload_version(static_cast<std::uint8_t>(id)));
  }
};

Ack as_ack(const Reply& r) {
  Ack a;
  EXPECT_EQ(r.hdr.msg_id, static_cast<std::uint8_t>(MsgId::kAck));
  EXPECT_TRUE(decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &a));
  return a;
}

std::vector<std::uint8_t> param_write_body(int index, double value) {
  ParamWrite w;
  w.count = 1;
  w.index[0] = static_cast<std::uint8_t>(index);
  w.value[0] = value;
  std::vector<std::uint8_t> b(400);
  b.resize(encode(w, b.data(), b.size()));
  return b;
}
}  // namespace

TEST(LinkServer, StatusCarriesBoardIdentityAndCounters) {
  Rig r;
  r.h.status.fw_version = 0x010203;
  r.h.status.mode = static_cast<std::uint8_t>(LinkMode::kFineAlign);
  r.h.status.cal_progress = 0.25f;
  r.h.counter = 77;
  auto rep = r.request(MsgId::kGetStatus);
  ASSERT_EQ(rep.hdr.msg_id, static_cast<std::uint8_t>(MsgId::kStatus));
  StatusInfo s;
  ASSERT_TRUE(decode(rep.payload.data(), rep.payload.size(), 1, &s));
  EXPECT_EQ(s.fw_version, 0x010203u);
  EXPECT_EQ(s.mode, static_cast<std::uint8_t>(LinkMode::kFineAlign));
  EXPECT_FLOAT_EQ(s.cal_progress, 0.25f);
  EXPECT_EQ(s.board_id, kBoard);
  EXPECT_EQ(s.auth_counter, 77u);
  EXPECT_EQ(s.rx_frames, 1u);
}

TEST(LinkServer, CommandsReachTheHandler) {
  Rig r;
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalStart, {}, 1)).code, AckCode::kOk);
  EXPECT_EQ(r.h.cal_starts, 1);
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalStart, {}, 2)).code, AckCode::kWrongState);  // already running
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, 3)).code, AckCode::kOk);
  EXPECT_EQ(r.h.cal_aborts, 1);
  EXPECT_FALSE(r.s.reboot_requested());
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kReboot, {}, 4)).code, AckCode::kOk);
  EXPECT_TRUE(r.s.reboot_requested());
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalStart, {1}, 5)).code, AckCode::kMalformed);  // empty body only
  EXPECT_EQ(as_ack(r.request(static_cast<MsgId>(0x77))).code, AckCode::kUnknownMessage);
}

TEST(LinkServer, UnauthenticatedCalStartAbortRebootRefused) {
  Rig r;
  std::uint8_t other[32] = {9};
  std::uint64_t ctr = 0;
  for (MsgId id : {MsgId::kCalStart, MsgId::kCalAbort, MsgId::kReboot}) {
    ++ctr;
    // the version-1 form (empty payload, no MAC) and the version-2 form without a trailer
    EXPECT_EQ(as_ack(r.request(id, {}, 1)).code, AckCode::kAuthFailed);
    EXPECT_EQ(as_ack(r.request(id, {}, 2)).code, AckCode::kAuthFailed);
    // wrong key, and a correct tag over payload version 1 (the tag covers the version)
    EXPECT_EQ(as_ack(r.request(id, r.authed(id, {}, 1, other), 2)).code, AckCode::kAuthFailed);
    std::vector<std::uint8_t> v1(kAuthTrailerBytes);
    auth_wrap(kKey, 32, static_cast<std::uint8_t>(id), 1, kBoard, ctr, nullptr, 0, v1.data(), v1.size());
    EXPECT_EQ(as_ack(r.request(id, v1, 1)).code, AckCode::kPayloadVersion);
  }
  EXPECT_EQ(r.h.cal_starts, 0);
  EXPECT_EQ(r.h.cal_aborts, 0);
  EXPECT_EQ(r.h.reboots, 0);
  EXPECT_FALSE(r.s.reboot_requested());
  // a board without a usable key (none, or the development key refused on a production build)
  // accepts no authenticated command, not even one tagged with the empty key
  FakeHandler h;
  LinkServer keyless(h, nullptr, 0, kBoard);
  std::vector<std::uint8_t> p(kAuthTrailerBytes);
  auth_wrap(nullptr, 0, static_cast<std::uint8_t>(MsgId::kReboot), 2, kBoard, 1, nullptr, 0, p.data(), p.size());
  FrameHeader hdr;
  hdr.msg_id = static_cast<std::uint8_t>(MsgId::kReboot);
  hdr.payload_ver = 2;
  hdr.seq = 1;
  std::vector<std::uint8_t> f(kMaxFrame);
  keyless.on_rx(f.data(), encode_frame(hdr, p.data(), p.size(), f.data(), f.size()));
  EXPECT_EQ(h.reboots, 0);
  EXPECT_FALSE(keyless.reboot_requested());
  EXPECT_EQ(keyless.stats().auth_failures, 1u);
}

TEST(LinkServer, CounterJumpsAreRefusedSoNoCommandLocksTheBoardOut) {
  Rig r;
  // the captured-write probe: counter 2^64 - 1, correctly signed, is refused and consumes nothing
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, ~std::uint64_t{0})).code, AckCode::kCounterAhead);
  EXPECT_EQ(r.h.counter, 0u);
  EXPECT_EQ(r.h.cal_aborts, 0);
  // later normal commands still work
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, 1)).code, AckCode::kOk);
  // exactly the largest step is accepted, one more is not
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, 1 + kMaxCounterStep)).code, AckCode::kOk);
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, 2 + 2 * kMaxCounterStep)).code, AckCode::kCounterAhead);
  EXPECT_EQ(r.h.counter, 1 + kMaxCounterStep);
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kCalAbort, {}, 2 + kMaxCounterStep)).code, AckCode::kOk);
  EXPECT_EQ(r.h.cal_aborts, 3);
  EXPECT_EQ(r.s.stats().counter_jumps, 2u);
}

TEST(LinkServer, CommandRefusedWhenTheCounterCannotBePersisted) {
  Rig r;
  r.h.persist_ok = false;
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kReboot, {}, 1)).code, AckCode::kRejected);
  EXPECT_EQ(r.h.reboots, 0);
  EXPECT_FALSE(r.s.reboot_requested());
  r.h.persist_ok = true;
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kReboot, {}, 1)).code, AckCode::kReplay);  // consumed anyway
  EXPECT_EQ(as_ack(r.auth_request(MsgId::kReboot, {}, 2)).code, AckCode::kOk);
}

TEST(LinkServer, ResultsAndParamsRoundTripExactly) {
  Rig r;
  for (int i = 0; i < kNumParams; ++i) {
    r.h.results.params[i] = {0.1 * i - 1.7e-3, 1e-4 * (i + 1)};
    r.h.params.value[i] = -3.25 * i;
  }
  r.h.results.cal_state = static_cast<std::uint8_t>(CalState::kDone);
  r.h.results.duration_s = 2100.0;
  r.h.results.heading_deg = {123.456789012345, 0.01};
  r.h.results.lever_total_mm[2] = {42.5, 0.18};
  r.h.results.epochs = 18000;
  r.h.results.calibrated_start = 1;
  r.h.results.relinearised_at_path_s = 900.005;
  auto rep = r.request(MsgId::kGetResults);
  EXPECT_EQ(rep.hdr.payload_ver, kResultsVersion);
  Results res;
  ASSERT_TRUE(decode(rep.payload.data(), rep.payload.size(), rep.hdr.payload_ver, &res));
  EXPECT_TRUE(res.have_filter);
  EXPECT_EQ(res.lever_total_mm[2].value, 42.5);
  EXPECT_EQ(res.lever_total_mm[2].sigma, 0.18);
  EXPECT_EQ(res.epochs, 18000u);
  EXPECT_EQ(res.calibrated_start, 1u);
  EXPECT_EQ(res.relinearised_at_path_s, 900.005);
  for (int i = 0; i < kNumParams; ++i) {
    EXPECT_EQ(res.params[i].value, r.h.results.params[i].value);  // bit-exact doubles
    EXPECT_EQ(res.params[i].sigma, r.h.results.params[i].sigma);
  }
  EXPECT_EQ(res.heading_deg.value, 123.456789012345);
  EXPECT_EQ(res.duration_s, 2100.0);
  rep = r.request(MsgId::kParamRead);
  ParamValues pv;
  ASSERT_TRUE(decode(rep.payload.data(), rep.payload.size(), 1, &pv));
  for (int i = 0; i < kNumParams; ++i) EXPECT_EQ(pv.value[i], -3.25 * i);
}

TEST(LinkServer, AuthenticatedParamWriteAcceptedOnce) {
  Rig r;
  const auto body = param_write_body(3, 12.5);
  const auto p = r.authed(MsgId::kParamWrite, body, 5);
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, p)).code, AckCode::kOk);
  EXPECT_EQ(r.h.params.value[3], 12.5);
  EXPECT_EQ(r.h.counter, 5u);
  // the very same frame again: replay
  r.h.params.value[3] = 0.0;
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, p)).code, AckCode::kReplay);
  EXPECT_EQ(r.h.params.value[3], 0.0);
  // an older counter, correctly signed: still a replay
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, r.authed(MsgId::kParamWrite, body, 4))).code, AckCode::kReplay);
  EXPECT_EQ(r.h.param_writes, 1);
  EXPECT_EQ(r.s.stats().replays, 2u);
}

TEST(LinkServer, UnauthenticatedTamperedOrForeignCommandsRejected) {
  Rig r;
  const auto body = param_write_body(0, 1.0);
  // no trailer at all
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, body)).code, AckCode::kAuthFailed);
  // wrong key
  std::uint8_t other[32] = {9};
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, r.authed(MsgId::kParamWrite, body, 1, other))).code,
            AckCode::kAuthFailed);
  // signed for another board
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, r.authed(MsgId::kParamWrite, body, 1, kKey, kBoard + 1))).code,
            AckCode::kAuthFailed);
  // every single-bit flip of body, counter or tag (the frame CRC is recomputed, so only the MAC can catch it)
  const auto good = r.authed(MsgId::kParamWrite, body, 1);
  for (std::size_t byte = 0; byte < good.size(); ++byte) {
    auto t = good;
    t[byte] ^= static_cast<std::uint8_t>(1u << (byte % 8));
    ASSERT_EQ(as_ack(r.request(MsgId::kParamWrite, t)).code, AckCode::kAuthFailed) << "byte " << byte;
  }
  // a tag for another message id (param-write tag used on fw-begin)
  EXPECT_EQ(as_ack(r.request(MsgId::kFwBegin, good)).code, AckCode::kAuthFailed);
  EXPECT_EQ(r.h.param_writes, 0);
  EXPECT_EQ(r.h.counter, 0u);  // nothing consumed the counter
  // the untampered one still works afterwards
  EXPECT_EQ(as_ack(r.request(MsgId::kParamWrite, good)).code, AckCode::kOk);
  EXPECT_EQ(r.h.param_writes, 1);
}

TEST(LinkServer, VersionMismatchesAreAnswered) {
  Rig r;
  r.raw(static_cast<std::uint8_t>(MsgId::kGetStatus), {}, 1, 2);  // protocol 2
  auto rep = r.drain();
  ASSERT_EQ(rep.size(), 1u);
  const Ack a = as_ack(rep[0]);
  EXPECT_EQ(a.code, AckCode::kProtocolVersion);
  EXPECT_EQ(a.detail, kProtocolVersion);
  std::vector<std::uint8_t> rate(4);
  Writer w(rate.data(), 4);
  w.f32(10.0f);
  EXPECT_EQ(as_ack(r.request(MsgId::kSetTelemetry, rate, 9)).code, AckCode::kPayloadVersion);
}

TEST(LinkServer, TelemetryAtTheChosenRate) {
  Rig r;
  r.h.telem.est[0] = 0.5f;
  std::vector<std::uint8_t> rate(4);
  Writer w(rate.data(), 4);
  w.f32(10.0f);
  EXPECT_EQ(as_ack(r.request(MsgId::kSetTelemetry, rate)).code, AckCode::kOk);
  int frames = 0;
  for (std::uint64_t t_us = 0; t_us < 2000000; t_us += 5000) {  // 2 s of a 200 Hz loop
    r.s.tick(t_us);
    for (const auto& rep : r.drain()) {
      ASSERT_EQ(rep.hdr.msg_id, static_cast<std::uint8_t>(MsgId::kTelemetry));
      Telemetry t;
      ASSERT_TRUE(decode(rep.payload.data(), rep.payload.size(), 1, &t));
      EXPECT_EQ(t.est[0], 0.5f);
      ++frames;
    }
  }
  EXPECT_EQ(frames, 20);  // 10 Hz for 2 s
  w = Writer(rate.data(), 4);
  w.f32(1000.0f);  // clamped to the 200 Hz loop
  r.request(MsgId::kSetTelemetry, rate);
  EXPECT_FLOAT_EQ(r.s.telemetry_rate_hz(), 200.0f);
}

TEST(LinkServer, TinyNegativeOrNanTelemetryRatesSwitchTelemetryOff) {
  // Regression for a libFuzzer find: 2.7e-23 Hz made the period 1e6 / r overflow uint64 (UB).
  for (float bad : {2.7e-23f, 1e-4f, -5.0f, std::numeric_limits<float>::quiet_NaN()}) {
    Rig r;
    std::vector<std::uint8_t> rate(4);
    Writer w(rate.data(), 4);
    w.f32(bad);
    r.request(MsgId::kSetTelemetry, rate);
    EXPECT_EQ(r.s.telemetry_rate_hz(), 0.0f) << bad;
    r.s.tick(0);
    r.s.tick(5000000);
    EXPECT_TRUE(r.drain().empty()) << bad;
  }
  Rig r;  // the slowest accepted rate still gives a finite period: one frame per 1000 s
  r.s.set_telemetry_rate_hz(LinkServer::kMinTelemetryRateHz);
  int frames = 0;
  for (std::uint64_t t_us = 0; t_us <= 2000000000ull; t_us += 100000000ull) {
    r.s.tick(t_us);
    frames += static_cast<int>(r.drain().size());
  }
  EXPECT_EQ(frames, 3);  // t = 0, 1000 s, 2000 s
}

TEST(LinkServer, FirmwareUpdateVerifiesDigest) {
  Rig r;
  std::mt19937 rng(5);
  std::vector<std::uint8_t> image(3000);
  for (auto& b : image) b = static_cast<std::uint8_t>(rng());
  ImageHeader hdr;
  hdr.image_bytes = static_cast<std::uint32_t>(image.size());
  hdr.fw_version = 0x020000;
  hdr.target_id = 7;
  Sha256::hash(image.data(), image.size(), hdr.digest);
  std::uint64_t ctr = 1;
  auto begin = [&](const ImageHeader& h) {
    std::vector<std::uint8_t> b(64);
    b.resize(encode(h, b.data(), b.size()));
    return as_ack(r.request(MsgId::kFwBegin, r.authed(MsgId::kFwBegin, b, ctr++))).code;
  };
  auto chunk = [&](std::uint32_t off, std::size_t n, const std::vector<std::uint8_t>& img) {
    FwChunk c;
    c.offset = off;
    c.len = static_cast<std::uint16_t>(n);
    c.data = img.data() + off;
    std::vector<std::uint8_t> b(1024);
    b.resize(encode(c, b.data(), b.size()));
    return as_ack(r.request(MsgId::kFwChunk, r.authed(MsgId::kFwChunk, b, ctr++)));
  };
  auto tag_of = [&](const std::vector<std::uint8_t>& img, const std::uint8_t* key) {
    ImageMac mac(key, 32, hdr);
    mac.update(img.data(), img.size());
    FwCommit c;
    mac.finish(c.tag);
    return c;
  };
  FwCommit tag = tag_of(image, kKey);
  auto commit = [&]() {
    std::vector<std::uint8_t> b(kImageTagBytes);
    b.resize(encode(tag, b.data(), b.size()));
    return as_ack(r.auth_request(MsgId::kFwCommit, b, ctr++)).code;
  };

  ImageHeader wrong_target = hdr;
  wrong_target.target_id = 8;
  EXPECT_EQ(begin(wrong_target), AckCode::kRejected);
  EXPECT_EQ(chunk(0, 100, image).code, AckCode::kWrongState);  // no session
  ASSERT_EQ(begin(hdr), AckCode::kOk);
  EXPECT_EQ(chunk(100, 100, image).code, AckCode::kBadOffset);  // gap
  std::uint32_t off = 0;
  while (off < image.size()) {
    const std::size_t n = std::min<std::size_t>(kFwChunkMax, image.size() - off);
    const Ack a = chunk(off, n, image);
    ASSERT_EQ(a.code, AckCode::kOk);
    off += static_cast<std::uint32_t>(n);
    EXPECT_EQ(a.detail, off);
  }
  EXPECT_EQ(commit(), AckCode::kOk);
  EXPECT_EQ(r.h.commits, 1);
  EXPECT_EQ(r.h.flash, image);
  EXPECT_EQ(r.h.committed.fw_version, 0x020000u);
  EXPECT_EQ(0, std::memcmp(r.h.committed_tag, tag.tag, kImageTagBytes));
  auto upload = [&](const std::vector<std::uint8_t>& img) {
    ASSERT_EQ(begin(hdr), AckCode::kOk);
    for (std::uint32_t o = 0; o < img.size();) {
      const std::size_t n = std::min<std::size_t>(kFwChunkMax, img.size() - o);
      ASSERT_EQ(chunk(o, n, img).code, AckCode::kOk);
      o += static_cast<std::uint32_t>(n);
    }
  };
  // the right bytes with the MAC of another key (an image not made for this board), or a MAC with
  // one bit flipped: refused at commit, never handed to the board
  const std::uint8_t other[32] = {7};
  tag = tag_of(image, other);
  upload(image);
  EXPECT_EQ(commit(), AckCode::kAuthFailed);
  tag = tag_of(image, kKey);
  tag.tag[5] ^= 1;
  upload(image);
  EXPECT_EQ(commit(), AckCode::kAuthFailed);
  EXPECT_EQ(r.h.commits, 1);
  tag.tag[5] ^= 1;

  // an image whose bytes differ from the header's digest is refused at commit
  auto bad = image;
  bad[1234] ^= 0x10;
  ASSERT_EQ(begin(hdr), AckCode::kOk);
  for (off = 0; off < bad.size();) {
    const std::size_t n = std::min<std::size_t>(kFwChunkMax, bad.size() - off);
    ASSERT_EQ(chunk(off, n, bad).code, AckCode::kOk);
    off += static_cast<std::uint32_t>(n);
  }
  EXPECT_EQ(commit(), AckCode::kDigestMismatch);
  EXPECT_EQ(r.h.commits, 1);
}

TEST(ImageFile, HeaderRoundTripAndCrc) {
  ImageHeader h;
  h.image_bytes = 1000;
  h.fw_version = 5;
  h.target_id = 3;
  for (int i = 0; i < 32; ++i) h.digest[i] = static_cast<std::uint8_t>(i * 7);
  std::uint8_t buf[kImageFileHeaderBytes];
  ASSERT_EQ(encode_image_file_header(h, buf), kImageFileHeaderBytes);
  ImageHeader g;
  ASSERT_TRUE(decode_image_file_header(buf, sizeof buf, &g));
  EXPECT_EQ(g.image_bytes, 1000u);
  EXPECT_EQ(g.digest[31], 31 * 7);
  buf[20] ^= 1;
  EXPECT_FALSE(decode_image_file_header(buf, sizeof buf, &g));
}

TEST(Messages, PayloadSizesMatchDocsProtocolMd) {
  std::uint8_t buf[kMaxPayload];
  EXPECT_EQ(encode(StatusInfo(), buf, sizeof buf), 55u);
  EXPECT_EQ(encode(Telemetry(), buf, sizeof buf), 331u);
  EXPECT_EQ(encode(Results(), buf, sizeof buf), 689u);  // v3; v2 and v1 are its first 681 and 603 bytes
  EXPECT_EQ(encode(ParamValues(), buf, sizeof buf), 273u);
  EXPECT_EQ(encode(ImageHeader(), buf, sizeof buf), 48u);
  EXPECT_EQ(encode(Ack(), buf, sizeof buf), 6u);
  EXPECT_EQ(encode(AuthInfo(), buf, sizeof buf), 12u);
  EXPECT_EQ(encode(FwCommit(), buf, sizeof buf), 32u);
  FwCommit fc;
  EXPECT_TRUE(decode(buf, 32, 2, &fc));
  EXPECT_FALSE(decode(buf, 32, 1, &fc));  // version 1 had no body
  EXPECT_FALSE(decode(buf, 31, 2, &fc));
  // too small a buffer: nothing written, 0 returned
  EXPECT_EQ(encode(Results(), buf, 688), 0u);
  // a truncated or over-long payload never decodes; a v1 board's 603 bytes still do
  Results r;
  const std::size_t n = encode(Results(), buf, sizeof buf);
  EXPECT_FALSE(decode(buf, n - 1, 3, &r));
  EXPECT_FALSE(decode(buf, n + 1, 3, &r));
  EXPECT_TRUE(decode(buf, n, 3, &r));
  EXPECT_TRUE(r.have_filter);
  EXPECT_EQ(r.relinearised_at_path_s, -1.0);
  EXPECT_FALSE(decode(buf, n, 2, &r));
  EXPECT_FALSE(decode(buf, n, 1, &r));
  r.relinearised_at_path_s = 5.0;
  EXPECT_TRUE(decode(buf, 681, 2, &r));  // a v2 board: no relinearisation field
  EXPECT_TRUE(r.have_filter);
  EXPECT_EQ(r.relinearised_at_path_s, -1.0);
  EXPECT_TRUE(decode(buf, 603, 1, &r));
  EXPECT_FALSE(r.have_filter);
  EXPECT_FALSE(decode(buf, n, 4, &r));
}
