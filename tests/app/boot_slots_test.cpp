// The link service's flash pieces: FlashLog (replay counter, boot state) keeps the newest record
// across sector changes and power cuts (also the first append into empty flash and across the
// sequence-number wrap); BootSlots boots a verified new image as a trial, rolls back when it does not
// confirm itself, never boots an image whose SHA-256 or MAC fails (unsigned, signed with another key,
// tampered) and keeps the old one; a written parameter reads back within 1 ulp (the store holds SI
// doubles).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "app/boot_slots.h"
#include "app/flash_log.h"
#include "app/link_service.h"
#include "common/crc32.h"
#include "common/imu_params.h"
#include "hal_emu/emu_board.h"
#include "hal_emu/emu_flash.h"
#include "link/sha256.h"

using namespace rins;

namespace {

hal_emu::EmuFlash board_flash() {
  const hal_emu::BoardConfig bc;
  return hal_emu::EmuFlash(bc.flash_sector_size, bc.flash_sectors, bc.flash_page);
}

std::uint64_t load_u64(app::FlashLog& log, bool* ok) {
  std::uint8_t p[app::kLogPayloadBytes];
  *ok = log.load(p);
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return *ok ? v : 0;
}
bool append_u64(app::FlashLog& log, std::uint64_t v) {
  std::uint8_t p[app::kLogPayloadBytes] = {};
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return log.append(p);
}

const std::uint8_t kBoardKey[32] = {0x5A, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
                                    16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31};

app::BootSlots slots(hal_emu::EmuFlash& fl) {
  return app::BootSlots(fl, app::flash_layout(fl.sector_count()), kBoardKey, sizeof kBoardKey);
}

// The log keeps working after a cut: the next append is what loads.
void expect_log_keeps_working(hal_emu::EmuFlash& fl, app::FlashLog& log) {
  ASSERT_TRUE(append_u64(log, 2000u));
  app::FlashLog again(fl, 2, 0xABCDu);
  bool ok = false;
  EXPECT_EQ(load_u64(again, &ok), 2000u);
}

struct Image {
  link::ImageHeader h;
  std::vector<std::uint8_t> body;
  std::uint8_t tag[link::kImageTagBytes];
};
Image make_image(std::uint32_t version, std::size_t n, std::uint8_t salt) {
  Image im;
  im.body.resize(n);
  for (std::size_t i = 0; i < n; ++i) im.body[i] = static_cast<std::uint8_t>(i * 7 + salt);
  im.h.image_bytes = static_cast<std::uint32_t>(n);
  im.h.fw_version = version;
  im.h.target_id = app::kEmuTargetId;
  link::Sha256::hash(im.body.data(), n, im.h.digest);
  link::ImageMac mac(kBoardKey, sizeof kBoardKey, im.h);
  mac.update(im.body.data(), n);
  mac.finish(im.tag);
  return im;
}
bool upload(app::BootSlots& s, const Image& im) {
  if (!s.stage_begin(im.h)) return false;
  for (std::size_t off = 0; off < im.body.size(); off += link::kFwChunkMax) {
    const std::size_t n = std::min<std::size_t>(link::kFwChunkMax, im.body.size() - off);
    if (!s.stage_write(static_cast<std::uint32_t>(off), im.body.data() + off, n)) return false;
  }
  return s.stage_commit(im.h, im.tag);
}

}  // namespace

TEST(FlashLog, NewestRecordSurvivesSectorChangesAndReload) {
  hal_emu::EmuFlash fl = board_flash();
  app::FlashLog log(fl, 2, 0x1234u);
  bool ok = true;
  load_u64(log, &ok);
  EXPECT_FALSE(ok);
  // 4096 / 32 = 128 records per sector: 300 appends change sector twice (one erase each time).
  for (std::uint64_t v = 1; v <= 300; ++v) ASSERT_TRUE(append_u64(log, v * 11));
  app::FlashLog fresh(fl, 2, 0x1234u);  // as at the next boot
  EXPECT_EQ(load_u64(fresh, &ok), 3300u);
  EXPECT_TRUE(ok);
  ASSERT_TRUE(append_u64(fresh, 3301u));
  app::FlashLog again(fl, 2, 0x1234u);
  EXPECT_EQ(load_u64(again, &ok), 3301u);
  // Another log's magic in the same sectors is not ours.
  app::FlashLog other(fl, 2, 0x9999u);
  load_u64(other, &ok);
  EXPECT_FALSE(ok);
}

TEST(FlashLog, PowerCutAtEveryOperationKeepsOldOrNew) {
  // Around a sector change (record 128 -> erase + first record of the other sector) and in between.
  for (int before : {5, 127, 128}) {
    for (std::uint64_t k = 0; k < 4; ++k) {
      for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        hal_emu::EmuFlash fl = board_flash();
        {
          app::FlashLog log(fl, 2, 0xABCDu);
          for (int i = 1; i <= before; ++i) ASSERT_TRUE(append_u64(log, static_cast<std::uint64_t>(i)));
          fl.cut_power_at_operation(k, seed);
          append_u64(log, 1000u);
        }
        fl.power_on();
        app::FlashLog fresh(fl, 2, 0xABCDu);
        bool ok = false;
        const std::uint64_t v = load_u64(fresh, &ok);
        ASSERT_TRUE(ok) << before << " " << k << " " << seed;
        EXPECT_TRUE(v == static_cast<std::uint64_t>(before) || v == 1000u) << v;
        expect_log_keeps_working(fl, fresh);
      }
    }
  }
}

TEST(FlashLog, PowerCutDuringTheFirstAppendIntoEmptyFlash) {
  int none_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k < 3; ++k) {
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      hal_emu::EmuFlash fl = board_flash();
      {
        app::FlashLog log(fl, 2, 0xABCDu);
        fl.cut_power_at_operation(k, seed);
        const bool ok = append_u64(log, 1000u);
        if (k >= 1) {
          EXPECT_TRUE(ok);  // one program per append: a cut armed later never hits it
        }
      }
      fl.power_on();
      app::FlashLog fresh(fl, 2, 0xABCDu);
      bool ok = false;
      const std::uint64_t v = load_u64(fresh, &ok);
      ASSERT_TRUE(!ok || v == 1000u) << k << " " << seed << " " << v;
      none_seen += !ok;
      new_seen += ok;
      expect_log_keeps_working(fl, fresh);
    }
  }
  EXPECT_GT(none_seen, 0);
  EXPECT_GT(new_seen, 0);
}

// Across the sequence-number wrap and a sector change at once: sector 2 full with sequence numbers
// 0xFFFFFF80 .. 0xFFFFFFFF, the next append erases sector 3 and writes sequence 0 there.
TEST(FlashLog, PowerCutAcrossTheSequenceNumberWrap) {
  auto raw_record = [](hal_emu::EmuFlash& fl, std::uint32_t addr, std::uint32_t seq, std::uint64_t v) {
    std::uint8_t r[app::kLogRecordBytes] = {};
    const std::uint32_t magic = 0xABCDu;
    for (int i = 0; i < 4; ++i) r[i] = static_cast<std::uint8_t>(magic >> (8 * i));
    for (int i = 0; i < 4; ++i) r[4 + i] = static_cast<std::uint8_t>(seq >> (8 * i));
    for (int i = 0; i < 8; ++i) r[8 + i] = static_cast<std::uint8_t>(v >> (8 * i));
    const std::uint32_t c = crc32(r, 28);
    for (int i = 0; i < 4; ++i) r[28 + i] = static_cast<std::uint8_t>(c >> (8 * i));
    ASSERT_EQ(fl.program(addr, r, sizeof r), hal::FlashStatus::kOk);
  };
  int old_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k < 4; ++k) {
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      hal_emu::EmuFlash fl = board_flash();
      const std::uint32_t per = fl.sector_size() / app::kLogRecordBytes;
      for (std::uint32_t i = 0; i < per; ++i)
        raw_record(fl, 2 * fl.sector_size() + i * app::kLogRecordBytes, 0xFFFFFF80u + i, 500u + i);
      {
        app::FlashLog log(fl, 2, 0xABCDu);
        bool ok = false;
        ASSERT_EQ(load_u64(log, &ok), 500u + per - 1u);  // seq 0xFFFFFFFF
        fl.cut_power_at_operation(k, seed);
        const bool done = append_u64(log, 1000u);
        if (k >= 2) {
          EXPECT_TRUE(done);  // erase + program
        }
      }
      fl.power_on();
      app::FlashLog fresh(fl, 2, 0xABCDu);
      bool ok = false;
      const std::uint64_t v = load_u64(fresh, &ok);
      ASSERT_TRUE(ok) << k << " " << seed;
      ASSERT_TRUE(v == 500u + per - 1u || v == 1000u) << k << " " << seed << " " << v;
      if (k >= 2) {
        EXPECT_EQ(v, 1000u);
      }
      old_seen += v != 1000u;
      new_seen += v == 1000u;
      expect_log_keeps_working(fl, fresh);  // after the wrap: the next record wins over sector 2
    }
  }
  EXPECT_GT(old_seen, 0);
  EXPECT_GT(new_seen, 0);
}

TEST(BootSlots, UnsignedForeignOrTamperedImagesAreNeverBooted) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  const std::uint32_t builtin = app::kFirmwareVersion;
  Image im = make_image(0x090909u, 9000, 9);  // "9.9.9"
  {
    // signed with another key: the commit's own verification refuses it, it is never pending
    app::BootSlots s = slots(fl);
    s.boot(builtin);
    Image foreign = im;
    const std::uint8_t other[32] = {1};
    link::ImageMac mac(other, sizeof other, foreign.h);
    mac.update(foreign.body.data(), foreign.body.size());
    mac.finish(foreign.tag);
    EXPECT_FALSE(upload(s, foreign));
  }
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kBuiltIn);
  }
  // A random image written straight into a slot (header CRC and SHA-256 right, no MAC / a MAC of
  // garbage / a header changed after signing) and marked pending behind the firmware's back.
  for (int variant = 0; variant < 3; ++variant) {
    std::vector<std::uint8_t> img = fl.raw();
    const std::uint32_t base = lay.slot_sector[0] * fl.sector_size();
    link::ImageHeader h = im.h;
    std::uint8_t tag[link::kImageTagBytes];
    std::memcpy(tag, im.tag, sizeof tag);
    if (variant == 0) std::memset(tag, 0xFF, sizeof tag);  // never signed (erased)
    if (variant == 1) tag[17] ^= 0x01;                    // tampered MAC
    if (variant == 2) h.fw_version = 0x0A0000u;            // version changed after signing
    std::uint8_t hdr[link::kImageFileHeaderBytes];
    link::encode_image_file_header(h, hdr);
    std::memcpy(img.data() + base, hdr, sizeof hdr);
    std::memcpy(img.data() + base + app::kSlotTagOffset, tag, sizeof tag);
    std::memcpy(img.data() + base + app::kSlotBodyOffset, im.body.data(), im.body.size());
    ASSERT_TRUE(fl.load_image(img));
    {
      app::FlashLog state(fl, lay.boot_sector, 0x31534252u);  // "RBS1": active none, pending 0, trial none
      std::uint8_t p[app::kLogPayloadBytes] = {app::kNoSlot, 0, app::kNoSlot};
      ASSERT_TRUE(state.append(p));
    }
    link::ImageHeader back;
    app::BootSlots s = slots(fl);
    EXPECT_FALSE(s.verify(0, &back)) << variant;
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kRejected) << variant;
    EXPECT_EQ(s.running_version(), builtin) << variant;
    EXPECT_EQ(s.running_slot(), -1) << variant;
  }
  // the same bytes with the right MAC: it verifies (so the refusals above are the MAC's doing)
  {
    std::vector<std::uint8_t> img = fl.raw();
    const std::uint32_t base = lay.slot_sector[0] * fl.sector_size();
    std::uint8_t hdr[link::kImageFileHeaderBytes];
    link::encode_image_file_header(im.h, hdr);
    std::memcpy(img.data() + base, hdr, sizeof hdr);
    std::memcpy(img.data() + base + app::kSlotTagOffset, im.tag, sizeof im.tag);
    ASSERT_TRUE(fl.load_image(img));
    link::ImageHeader back;
    app::BootSlots s = slots(fl);
    EXPECT_TRUE(s.verify(0, &back));
    // and under another board's key it does not
    const std::uint8_t other[32] = {2};
    app::BootSlots s2(fl, lay, other, sizeof other);
    EXPECT_FALSE(s2.verify(0, &back));
  }
}

TEST(BootSlots, NewImageBootsAsTrialAndRollsBackWithoutConfirm) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  EXPECT_EQ(lay.slot_sectors, 28u);
  const std::uint32_t builtin = app::kFirmwareVersion;
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kBuiltIn);
    EXPECT_EQ(s.running_version(), builtin);
    ASSERT_TRUE(upload(s, make_image(0x010203u, 10000, 1)));
  }
  {
    app::BootSlots s = slots(fl);  // reboot: the new image on trial
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kTrial);
    EXPECT_EQ(s.running_version(), 0x010203u);
    EXPECT_TRUE(s.trial());
    // An update while the new image is unconfirmed would overwrite the rollback target or itself.
    EXPECT_FALSE(s.stage_begin(make_image(0x030000u, 100, 2).h));
    // no confirm(): it hangs / resets before it runs healthy
  }
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kRolledBack);
    EXPECT_EQ(s.running_version(), builtin);
    EXPECT_EQ(s.counters().rollbacks, 1u);
  }
  {
    app::BootSlots s = slots(fl);  // and it stays rolled back
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kBuiltIn);
  }
}

TEST(BootSlots, ConfirmedImageStaysAndCorruptUpdateIsNeverBooted) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  const std::uint32_t builtin = app::kFirmwareVersion;
  {
    app::BootSlots s = slots(fl);
    s.boot(builtin);
    ASSERT_TRUE(upload(s, make_image(0x010203u, 20000, 3)));
  }
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kTrial);
    EXPECT_TRUE(s.confirm());
    EXPECT_FALSE(s.trial());
    // The next update goes to the other slot (the running one is not overwritten).
    const Image v2 = make_image(0x020000u, 30000, 4);
    ASSERT_TRUE(upload(s, v2));
    EXPECT_EQ(s.running_slot(), 0);
  }
  // One bit of the staged body flips in flash after the commit (the SHA-256 check at boot).
  {
    std::vector<std::uint8_t> img = fl.raw();
    img[lay.slot_sector[1] * fl.sector_size() + app::kSlotBodyOffset + 12345] ^= 0x10u;
    ASSERT_TRUE(fl.load_image(img));
  }
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kRejected);
    EXPECT_EQ(s.running_version(), 0x010203u);  // the old image keeps running
    EXPECT_EQ(s.counters().rejected, 1u);
  }
  {
    app::BootSlots s = slots(fl);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kActive);
    EXPECT_EQ(s.running_version(), 0x010203u);
  }
}

TEST(BootSlots, RefusesOversizeAndIncompleteUpdates) {
  hal_emu::EmuFlash fl = board_flash();
  app::BootSlots s = slots(fl);
  s.boot(app::kFirmwareVersion);
  Image big = make_image(0x010000u, 100, 5);
  big.h.image_bytes = s.slot_capacity() + 1u;
  EXPECT_FALSE(s.stage_begin(big.h));
  const Image im = make_image(0x010000u, 5000, 6);
  ASSERT_TRUE(s.stage_begin(im.h));
  ASSERT_TRUE(s.stage_write(0, im.body.data(), 768));
  EXPECT_FALSE(s.stage_write(1000, im.body.data() + 1000, 10));  // not the next offset
  EXPECT_FALSE(s.stage_commit(im.h, im.tag));                  // incomplete
  app::BootSlots after = slots(fl);
  EXPECT_EQ(after.boot(app::kFirmwareVersion), app::BootOutcome::kBuiltIn);
  // A board without room for slots (the first 16-sector layout still has 4 sectors per slot).
  EXPECT_EQ(app::flash_layout(16).slot_sectors, 4u);
  EXPECT_EQ(app::flash_layout(8).slot_sectors, 0u);
}

TEST(ParamUnits, WrittenParametersReadBackWithinOneUlp) {
  // The store holds SI doubles; a value written in reporting units is stored as v * si_per_unit and
  // reads back as si / si_per_unit: exact, or for a unit that is not a power of two (deg/h, ug, ...)
  // possibly the neighbouring double - no SI double converts back to every reporting value.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1000.0, 1000.0);
  int exact = 0, total = 0;
  for (int n = 0; n < 2000; ++n) {
    for (int i = 0; i < kNumImuParams; ++i) {
      const double v = u(rng) * (n % 3 == 0 ? 1e-3 : 1.0);
      const double k = imu_param_info(i).si_per_unit;
      const double back = (v * k) / k;
      ++total;
      if (back == v) ++exact;
      const double ulp = std::fabs(std::nextafter(v, 2.0 * v) - v);
      ASSERT_LE(std::fabs(back - v), ulp) << imu_param_info(i).name << " " << v;
    }
  }
  EXPECT_GT(exact, total * 85 / 100);  // measured: 91 %
}

// One vocabulary of mode names: nav.csv/log.txt/counters.json (app::mode_name) and the board link
// (rins status, telemetry) name every firmware mode the same way.
TEST(LinkService, ModeNamesAreTheLinkVocabulary) {
  using rins::app::Mode;
  for (Mode m : {Mode::kBoot, Mode::kCoarseAlign, Mode::kFineAlign, Mode::kSelfCal, Mode::kNavigation, Mode::kFault})
    EXPECT_STREQ(rins::app::mode_name(m), rins::link::link_mode_name(rins::app::link_mode_of(m)));
  EXPECT_STREQ(rins::app::mode_name(Mode::kNavigation), "navigating");
}
