// app::LinkService in app::Firmware on the emulated board, across restarts (a new board with the old
// flash): a captured authenticated command is refused after the restart, the replay mark is written
// once per kCounterReserve commands (not per command) and bounds what a restart accepts; a power cut
// during the mark write refuses the command and keeps the old mark; parameter sets out of range or
// with a singular compensation matrix are refused with their ack code and nothing is stored.
// KEY_SET: the new key is stored in flash and replaces the old one across restarts; a captured
// KEY_SET does not replay; a power cut during the key save leaves the old or the new key in force;
// a production build (compiled a second time without RINS_DEVELOPMENT_BOARD) never uses the
// development key.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "../io/synth_frames.h"
#include "app/firmware.h"
#include "app/link_service.h"
#include "app/param_store.h"
#include "common/units.h"
#include "hal_emu/emu_board.h"
#include "link/auth.h"
#include "link/dev_key.h"
#include "link/frame.h"
#include "nav/earth.h"
#include "nav_config.h"

using namespace rins;

namespace {

constexpr double kLat = 0.4921;
constexpr double kH = 50.0;
constexpr std::uint32_t kBoard = 0x0B0A4D11u;
const std::uint8_t kKey[32] = {3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5, 8, 9, 7, 9, 3,
                               2, 3, 8, 4, 6, 2, 6, 4, 3, 3, 8, 3, 2, 7, 9, 5};

struct Reply {
  link::FrameHeader hdr;
  std::vector<std::uint8_t> payload;
};

std::vector<std::uint8_t> frame(link::MsgId id, const std::vector<std::uint8_t>& payload, std::uint8_t ver,
                                std::uint16_t seq) {
  link::FrameHeader h;
  h.msg_id = static_cast<std::uint8_t>(id);
  h.payload_ver = ver;
  h.seq = seq;
  std::vector<std::uint8_t> f(link::kMaxFrame);
  f.resize(link::encode_frame(h, payload.data(), payload.size(), f.data(), f.size()));
  return f;
}

using KeyBytes = std::vector<std::uint8_t>;
const KeyBytes kFactory(kKey, kKey + sizeof kKey);

std::vector<std::uint8_t> authed(link::MsgId id, const std::vector<std::uint8_t>& body, std::uint64_t counter,
                                 std::uint16_t seq, const KeyBytes& key = kFactory) {
  const std::uint8_t ver = link::auth_payload_version(static_cast<std::uint8_t>(id));
  std::vector<std::uint8_t> p(body.size() + link::kAuthTrailerBytes);
  link::auth_wrap(key.data(), key.size(), static_cast<std::uint8_t>(id), ver, kBoard, counter, body.data(),
                  body.size(), p.data(), p.size());
  return frame(id, p, ver, seq);
}

// KEY_SET of new_key, wrapped and signed under key.
std::vector<std::uint8_t> key_set(const KeyBytes& new_key, std::uint64_t counter, std::uint16_t seq,
                                  const KeyBytes& key = kFactory) {
  std::uint8_t plain[link::kKeyWrapBytes] = {};
  std::memcpy(plain, new_key.data(), new_key.size());
  link::KeySet k;
  k.key_len = static_cast<std::uint8_t>(new_key.size());
  link::key_wrap(key.data(), key.size(), kBoard, counter, plain, k.wrapped);
  std::vector<std::uint8_t> b(link::kMaxPayload);
  b.resize(link::encode(k, b.data(), b.size()));
  return authed(link::MsgId::kKeySet, b, counter, seq, key);
}

std::vector<std::uint8_t> param_write(const std::vector<std::pair<int, double>>& v, std::uint64_t counter,
                                      std::uint16_t seq, const KeyBytes& key = kFactory) {
  link::ParamWrite w;
  w.count = static_cast<std::uint8_t>(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    w.index[i] = static_cast<std::uint8_t>(v[i].first);
    w.value[i] = v[i].second;
  }
  std::vector<std::uint8_t> b(link::kMaxPayload);
  b.resize(link::encode(w, b.data(), b.size()));
  return authed(link::MsgId::kParamWrite, b, counter, seq, key);
}

KeyBytes test_key(std::uint8_t seed, std::size_t len = 32) {
  KeyBytes k(len);
  for (std::size_t i = 0; i < len; ++i) k[i] = static_cast<std::uint8_t>(seed * 37u + i * 11u + 1u);
  return k;
}

// One boot of a board (the flash image of the previous boot, if any): the firmware navigating with
// its link service; `requests` arrive on the host link at once, the board runs 0.5 s.
struct Boot {
  test::SynthConfig sc;
  std::unique_ptr<test::SynthFrames> src;
  hal_emu::EmuBoard board;
  std::unique_ptr<app::Firmware> fw;
  std::unique_ptr<app::LinkService> link;
  std::vector<Reply> replies;

  Boot(const std::vector<std::uint8_t>* flash_image, const std::vector<std::vector<std::uint8_t>>& requests,
       std::int64_t cut_at_op = -1, const KeyBytes& factory_key = kFactory, std::uint64_t cut_seed = 7) {
    if (flash_image != nullptr) {
      EXPECT_TRUE(board.flash().load_image(*flash_image));
    }
    src = std::make_unique<test::SynthFrames>(sc, test::static_level_imu(kLat, nav::normal_gravity_mps2(kLat, kH)));
    board.set_frame_source(src.get());
    app::FirmwareConfig cfg = test::nav_config(sc, kLat, 0.0, kH);
    cfg.use_store = true;
    fw = std::make_unique<app::Firmware>(board.hal(), cfg, nullptr);
    app::LinkConfig lc;
    std::memcpy(lc.key, factory_key.data(), factory_key.size());
    lc.key_len = factory_key.size();
    lc.board_id = kBoard;
    link = std::make_unique<app::LinkService>(*fw, lc);
    fw->attach_link(link.get());
    for (const auto& r : requests) board.host_send(r.data(), r.size());
    if (cut_at_op >= 0) board.flash().cut_power_at_operation(static_cast<std::uint64_t>(cut_at_op), cut_seed);
    board.stop_at(500'000'000);
    board.start();
    EXPECT_TRUE(fw->boot());
    fw->run();
    board.flash().power_on();
    link::FrameDecoder dec;
    const std::vector<std::uint8_t> rx = board.host_receive();
    const std::uint8_t* p = rx.data();
    std::size_t left = rx.size();
    for (;;) {
      link::Frame f;
      bool got = false;
      const std::size_t used = dec.feed(p, left, &f, &got);
      p += used;
      left -= used;
      if (got) replies.push_back({f.hdr, std::vector<std::uint8_t>(f.payload, f.payload + f.hdr.len)});
      else if (left == 0) break;
    }
  }
  // The ack of request seq (code 0xFF when there is none).
  link::Ack ack(std::uint16_t seq) const {
    link::Ack a;
    a.code = static_cast<link::AckCode>(0xFF);
    for (const Reply& r : replies)
      if (r.hdr.seq == seq && r.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kAck)) {
        EXPECT_TRUE(link::decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &a));
      }
    return a;
  }
  std::uint64_t auth_info(std::uint16_t seq) const {
    for (const Reply& r : replies) {
      link::AuthInfo ai;
      if (r.hdr.seq == seq && link::decode(r.payload.data(), r.payload.size(), r.hdr.payload_ver, &ai))
        return ai.last_counter;
    }
    ADD_FAILURE() << "no AUTH_INFO for seq " << seq;
    return 0;
  }
  std::vector<std::uint8_t> flash() { return board.flash().raw(); }
};

}  // namespace

TEST(LinkService, ReplayAfterRestartRefusedWithoutAFlashWritePerCommand) {
  // Boot 1: ten authenticated commands (CAL_ABORT in navigation: refused kWrongState, but each one
  // consumes its counter) and a parameter write; one mark write for all of them.
  std::vector<std::vector<std::uint8_t>> req;
  for (std::uint16_t i = 1; i <= 10; ++i) req.push_back(authed(link::MsgId::kCalAbort, {}, i, i));
  const std::vector<std::uint8_t> captured = param_write({{0, 0.5}}, 11, 11);
  req.push_back(captured);
  Boot b1(nullptr, req);
  for (std::uint16_t i = 1; i <= 10; ++i) EXPECT_EQ(b1.ack(i).code, link::AckCode::kWrongState) << i;
  EXPECT_EQ(b1.ack(11).code, link::AckCode::kOk);
  EXPECT_EQ(b1.link->counters().counter_mark_writes, 1u);
  EXPECT_EQ(b1.link->load_auth_counter(), 11u);

  // Boot 2 (the board restarted, or lost power): the captured write and every counter up to the
  // mark (1 + kCounterReserve) are refused; AUTH_INFO tells the host where to continue.
  const std::uint64_t mark = 1 + link::kCounterReserve;
  const std::vector<std::uint8_t> img1 = b1.flash();
  Boot b2(&img1, {captured, param_write({{0, 0.7}}, 12, 2), param_write({{0, 0.7}}, mark, 3),
                  frame(link::MsgId::kGetAuthInfo, {}, 1, 4), param_write({{0, 0.7}}, mark + 1, 5)});
  EXPECT_EQ(b2.ack(11).code, link::AckCode::kReplay);
  EXPECT_EQ(b2.ack(2).code, link::AckCode::kReplay);
  EXPECT_EQ(b2.ack(3).code, link::AckCode::kReplay);
  EXPECT_EQ(b2.auth_info(4), mark);
  EXPECT_EQ(b2.ack(5).code, link::AckCode::kOk);
  EXPECT_EQ(b2.link->counters().counter_mark_writes, 1u);  // mark + 1 passed the old mark

  // Boot 3: the write accepted in boot 2 does not replay either.
  const std::vector<std::uint8_t> img2 = b2.flash();
  Boot b3(&img2, {param_write({{0, 0.7}}, mark + 1, 5)});
  EXPECT_EQ(b3.ack(5).code, link::AckCode::kReplay);
  app::ParamStore st(b3.board.flash());
  app::StoredParams sp;
  ASSERT_EQ(st.load(&sp), app::StoreStatus::kOk);
  EXPECT_DOUBLE_EQ(sp.params.b_g_radps.x() / units::kDph_radps, 0.7);
}

TEST(LinkService, PowerCutDuringTheMarkWriteRefusesTheCommand) {
  // The first authenticated command writes the mark: the cut hits that program. The command is
  // refused (kRejected), nothing is done, and after the restart the counter is not accepted again
  // unless it is above the old mark (none: 0), i.e. a fresh command still works.
  Boot b1(nullptr, {param_write({{1, 0.25}}, 1, 1)}, 0);
  EXPECT_EQ(b1.ack(1).code, link::AckCode::kRejected);
  EXPECT_EQ(b1.link->counters().counter_store_failures, 1u);
  const std::vector<std::uint8_t> img = b1.flash();
  Boot b2(&img, {param_write({{1, 0.25}}, 2, 1)});
  EXPECT_EQ(b2.ack(1).code, link::AckCode::kOk);
}

TEST(LinkService, OutOfRangeAndSingularParameterSetsRefused) {
  Boot b(nullptr, {param_write({{0, 1e30}}, 1, 1),                    // gyro.bias.x 1e30 deg/h
                   param_write({{9, 5e-324}}, 2, 2),                  // accel.bias.x subnormal
                   param_write({{3, -1e6}}, 3, 3),                    // gyro.scale.x -1e6 ppm: I + S_g singular
                   param_write({{13, -1e6}}, 4, 4),                   // accel.scale.y: I + S_a singular
                   param_write({{33, 25.0}}, 5, 5),                   // timing.accel_lag 25 ms
                   param_write({{6, 3601.0}}, 6, 6),                  // misalignment above 1 deg
                   param_write({{4, 10001.0}}, 7, 7),                 // scale above 10 000 ppm
                   param_write({{33, -25.0}}, 8, 8),                 // lag -25 ms
                   param_write({{4, 9999.0}, {6, -3599.0}, {33, 20.0}}, 9, 9)});  // inside: accepted
  const struct {
    link::AckCode code;
    std::uint32_t detail;
  } expect[8] = {{link::AckCode::kParamRange, 0},     {link::AckCode::kParamRange, 9},
                 {link::AckCode::kParamSingular, 0},  {link::AckCode::kParamSingular, 1},
                 {link::AckCode::kParamRange, 33},    {link::AckCode::kParamRange, 6},
                 {link::AckCode::kParamRange, 4},     {link::AckCode::kParamRange, 33}};
  for (std::uint16_t seq = 1; seq <= 8; ++seq) {
    EXPECT_EQ(b.ack(seq).code, expect[seq - 1].code) << seq;
    EXPECT_EQ(b.ack(seq).detail, expect[seq - 1].detail) << seq;
  }
  EXPECT_EQ(b.link->counters().param_refused, 8u);
  EXPECT_EQ(b.ack(9).code, link::AckCode::kOk);
  EXPECT_EQ(b.link->counters().param_writes, 1u);
  app::ParamStore st(b.board.flash());
  app::StoredParams sp;
  ASSERT_EQ(st.load(&sp), app::StoreStatus::kOk);
  EXPECT_EQ(st.valid_copies(), 1);  // only the accepted set was ever stored
  EXPECT_DOUBLE_EQ(sp.params.S_g(1, 1) / units::kPpm, 9999.0);
  EXPECT_EQ(sp.params.b_g_radps.x(), 0.0);
}

TEST(LinkService, UnauthenticatedCalStartAndRebootChangeNothing) {
  // In navigation an authenticated CAL_START would start a new path; unauthenticated, nothing starts.
  Boot b(nullptr, {frame(link::MsgId::kCalStart, {}, 1, 1), frame(link::MsgId::kReboot, {}, 1, 2),
                   frame(link::MsgId::kCalAbort, {}, 2, 3)});
  EXPECT_EQ(b.ack(1).code, link::AckCode::kAuthFailed);
  EXPECT_EQ(b.ack(2).code, link::AckCode::kAuthFailed);
  EXPECT_EQ(b.ack(3).code, link::AckCode::kAuthFailed);
  EXPECT_FALSE(b.link->reboot_requested());
  EXPECT_EQ(b.link->cal_state(), link::CalState::kNone);
  EXPECT_EQ(b.link->server().stats().auth_failures, 3u);
}

#if RINS_DEVELOPMENT_BOARD
TEST(LinkService, KeySetReplacesTheKeyInFlashAcrossARestart) {
  const KeyBytes k2 = test_key(2);
  Boot b1(nullptr, {key_set(k2, 1, 1), param_write({{0, 0.5}}, 2, 2), param_write({{0, 0.5}}, 3, 3, k2)});
  EXPECT_EQ(b1.ack(1).code, link::AckCode::kOk);
  EXPECT_EQ(b1.ack(1).detail, link::key_check(k2.data(), k2.size()));
  EXPECT_EQ(b1.ack(2).code, link::AckCode::kAuthFailed);  // the old key is refused at once
  EXPECT_EQ(b1.ack(3).code, link::AckCode::kOk);
  EXPECT_EQ(b1.link->key_source(), app::KeySource::kStored);
  // Restart with the same factory key in the image: the stored key is in force, the old one refused.
  const std::vector<std::uint8_t> img = b1.flash();
  Boot b2(&img, {param_write({{0, 0.7}}, 2000, 1), param_write({{0, 0.7}}, 2001, 2, k2)});
  EXPECT_EQ(b2.link->key_source(), app::KeySource::kStored);
  EXPECT_EQ(b2.ack(1).code, link::AckCode::kAuthFailed);
  EXPECT_EQ(b2.ack(2).code, link::AckCode::kOk);
  app::KeyStore ks(b2.board.flash(), app::flash_layout(b2.board.flash().sector_count()).key_sector);
  std::uint8_t stored[link::kMaxAuthKeyBytes];
  std::size_t n = 0;
  ASSERT_EQ(ks.load(stored, &n), app::StoreStatus::kOk);
  EXPECT_EQ(KeyBytes(stored, stored + n), k2);
}

TEST(LinkService, CapturedKeySetDoesNotReplayEvenUnderTheKeyItWasSignedWith) {
  // K1 -> K2 -> K1 again: the first KEY_SET's MAC verifies again, its counter does not.
  const KeyBytes k2 = test_key(2, 64);
  // (the replays carry the captured payload under another frame seq: the seq is not authenticated)
  const std::vector<std::uint8_t> captured = key_set(k2, 1, 1);
  Boot b1(nullptr, {captured, key_set(kFactory, 2, 2, k2), key_set(k2, 1, 3)});
  EXPECT_EQ(b1.ack(1).code, link::AckCode::kOk);
  EXPECT_EQ(b1.ack(2).code, link::AckCode::kOk);
  EXPECT_EQ(b1.ack(3).code, link::AckCode::kReplay);
  EXPECT_EQ(b1.link->server().stats().replays, 1u);
  EXPECT_EQ(b1.link->counters().key_sets, 2u);
  const std::vector<std::uint8_t> img = b1.flash();
  Boot b2(&img, {captured, param_write({{0, 0.5}}, 2000, 2)});
  EXPECT_EQ(b2.ack(1).code, link::AckCode::kReplay);
  EXPECT_EQ(b2.ack(2).code, link::AckCode::kOk);  // K1 is still the key
  EXPECT_EQ(b2.link->counters().key_sets, 0u);
}

TEST(LinkService, UnauthenticatedOrMalformedKeySetIsRefused) {
  const KeyBytes k2 = test_key(2);
  std::vector<std::uint8_t> bare = key_set(k2, 1, 1);
  link::FrameDecoder dec;
  link::Frame f;
  bool got = false;
  dec.feed(bare.data(), bare.size(), &f, &got);
  ASSERT_TRUE(got);
  const std::vector<std::uint8_t> body(f.payload, f.payload + 1 + link::kKeyWrapBytes);  // no MAC trailer
  std::vector<std::uint8_t> tampered = key_set(k2, 2, 3);
  tampered[12] ^= 0x01u;  // one bit of the wrapped key; framed again below with a good CRC
  std::vector<std::uint8_t> t2(tampered.begin() + 10, tampered.end() - 4);
  Boot b(nullptr, {frame(link::MsgId::kKeySet, body, 1, 1), key_set(k2, 2, 2, test_key(9)),
                   frame(link::MsgId::kKeySet, t2, 1, 3), key_set(test_key(3, 31), 4, 4),
                   param_write({{0, 0.5}}, 5, 5)});
  EXPECT_EQ(b.ack(1).code, link::AckCode::kAuthFailed);  // no MAC
  EXPECT_EQ(b.ack(2).code, link::AckCode::kAuthFailed);  // signed with another key
  EXPECT_EQ(b.ack(3).code, link::AckCode::kAuthFailed);  // tampered
  EXPECT_EQ(b.ack(4).code, link::AckCode::kMalformed);   // a 31-byte key
  EXPECT_EQ(b.ack(5).code, link::AckCode::kOk);          // the factory key is still in force
  EXPECT_EQ(b.link->counters().key_sets, 0u);
  EXPECT_EQ(b.link->key_source(), app::KeySource::kFactory);
}

TEST(LinkService, PowerCutDuringTheKeySaveLeavesTheOldOrTheNewKey) {
  // Every flash operation of the first save into the empty key store (factory key -> K2) and of a
  // save over a stored key (K2 -> K3, the other copy), with partial-effect seeds: after the restart
  // exactly one of the two keys is accepted, and the new one whenever the KEY_SET was acknowledged.
  const KeyBytes k2 = test_key(2), k3 = test_key(3, 48);
  Boot base(nullptr, {key_set(k2, 1, 1)});
  ASSERT_EQ(base.ack(1).code, link::AckCode::kOk);
  const std::vector<std::uint8_t> with_k2 = base.flash();
  struct Case {
    const std::vector<std::uint8_t>* img;
    KeyBytes old_key, new_key;
    std::uint64_t c0;
  } cases[2] = {{nullptr, kFactory, k2, 1}, {&with_k2, k2, k3, 2000}};
  int acked_new = 0, kept_old = 0;
  for (const Case& cs : cases) {
    for (std::int64_t op = 0; op < 6; ++op) {
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        Boot b1(cs.img, {key_set(cs.new_key, cs.c0, 1, cs.old_key)}, op, kFactory, seed);
        const bool acked = b1.ack(1).code == link::AckCode::kOk;
        const std::vector<std::uint8_t> img = b1.flash();
        Boot b2(&img, {param_write({{0, 0.5}}, cs.c0 + 5000, 1, cs.old_key),
                       param_write({{0, 0.5}}, cs.c0 + 5001, 2, cs.new_key)});
        const bool old_ok = b2.ack(1).code == link::AckCode::kOk;
        const bool new_ok = b2.ack(2).code == link::AckCode::kOk;
        EXPECT_NE(old_ok, new_ok) << "op " << op << " seed " << seed;
        if (acked) {
          EXPECT_TRUE(new_ok) << "op " << op << " seed " << seed;
        }
        acked_new += new_ok ? 1 : 0;
        kept_old += old_ok ? 1 : 0;
      }
    }
  }
  EXPECT_GT(acked_new, 0);  // both outcomes occur: the cuts hit the save
  EXPECT_GT(kept_old, 0);
}
#else
TEST(LinkServiceProduction, DevelopmentKeyIsNeverUsed) {
  KeyBytes dev(link::kDevKeyBytes);
  link::development_key(dev.data());
  // A factory key that is the development key: nothing authenticated is accepted, KEY_SET neither.
  Boot b1(nullptr, {key_set(test_key(2), 1, 1, dev), param_write({{0, 0.5}}, 2, 2, dev)}, -1, dev);
  EXPECT_FALSE(b1.link->key_accepted());
  EXPECT_EQ(b1.ack(1).code, link::AckCode::kAuthFailed);
  EXPECT_EQ(b1.ack(2).code, link::AckCode::kAuthFailed);
  // A board key cannot be replaced by the development key either.
  Boot b2(nullptr, {key_set(dev, 1, 1), param_write({{0, 0.5}}, 2, 2)});
  EXPECT_EQ(b2.ack(1).code, link::AckCode::kRejected);
  EXPECT_EQ(b2.ack(2).code, link::AckCode::kOk);
  EXPECT_EQ(b2.link->counters().key_set_refused, 1u);
}
#endif
