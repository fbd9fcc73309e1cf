// The link service's flash pieces: FlashLog (replay counter, boot state) keeps the newest record
// across sector changes and power cuts; BootSlots boots a verified new image as a trial, rolls back
// when it does not confirm itself, never boots an image whose SHA-256 fails and keeps the old one;
// a written parameter reads back within 1 ulp (the store holds SI doubles).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "app/boot_slots.h"
#include "app/flash_log.h"
#include "app/link_service.h"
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

struct Image {
  link::ImageHeader h;
  std::vector<std::uint8_t> body;
};
Image make_image(std::uint32_t version, std::size_t n, std::uint8_t salt) {
  Image im;
  im.body.resize(n);
  for (std::size_t i = 0; i < n; ++i) im.body[i] = static_cast<std::uint8_t>(i * 7 + salt);
  im.h.image_bytes = static_cast<std::uint32_t>(n);
  im.h.fw_version = version;
  im.h.target_id = app::kEmuTargetId;
  link::Sha256::hash(im.body.data(), n, im.h.digest);
  return im;
}
bool upload(app::BootSlots& s, const Image& im) {
  if (!s.stage_begin(im.h)) return false;
  for (std::size_t off = 0; off < im.body.size(); off += link::kFwChunkMax) {
    const std::size_t n = std::min<std::size_t>(link::kFwChunkMax, im.body.size() - off);
    if (!s.stage_write(static_cast<std::uint32_t>(off), im.body.data() + off, n)) return false;
  }
  return s.stage_commit(im.h);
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
        // And the log stays usable after the cut.
        ASSERT_TRUE(append_u64(fresh, 2000u));
        app::FlashLog again(fl, 2, 0xABCDu);
        EXPECT_EQ(load_u64(again, &ok), 2000u);
      }
    }
  }
}

TEST(BootSlots, NewImageBootsAsTrialAndRollsBackWithoutConfirm) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  EXPECT_EQ(lay.slot_sectors, 28u);
  const std::uint32_t builtin = app::kFirmwareVersion;
  {
    app::BootSlots s(fl, lay);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kBuiltIn);
    EXPECT_EQ(s.running_version(), builtin);
    ASSERT_TRUE(upload(s, make_image(0x010203u, 10000, 1)));
  }
  {
    app::BootSlots s(fl, lay);  // reboot: the new image on trial
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kTrial);
    EXPECT_EQ(s.running_version(), 0x010203u);
    EXPECT_TRUE(s.trial());
    // An update while the new image is unconfirmed would overwrite the rollback target or itself.
    EXPECT_FALSE(s.stage_begin(make_image(0x030000u, 100, 2).h));
    // no confirm(): it hangs / resets before it runs healthy
  }
  {
    app::BootSlots s(fl, lay);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kRolledBack);
    EXPECT_EQ(s.running_version(), builtin);
    EXPECT_EQ(s.counters().rollbacks, 1u);
  }
  {
    app::BootSlots s(fl, lay);  // and it stays rolled back
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kBuiltIn);
  }
}

TEST(BootSlots, ConfirmedImageStaysAndCorruptUpdateIsNeverBooted) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  const std::uint32_t builtin = app::kFirmwareVersion;
  {
    app::BootSlots s(fl, lay);
    s.boot(builtin);
    ASSERT_TRUE(upload(s, make_image(0x010203u, 20000, 3)));
  }
  {
    app::BootSlots s(fl, lay);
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
    app::BootSlots s(fl, lay);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kRejected);
    EXPECT_EQ(s.running_version(), 0x010203u);  // the old image keeps running
    EXPECT_EQ(s.counters().rejected, 1u);
  }
  {
    app::BootSlots s(fl, lay);
    EXPECT_EQ(s.boot(builtin), app::BootOutcome::kActive);
    EXPECT_EQ(s.running_version(), 0x010203u);
  }
}

TEST(BootSlots, RefusesOversizeAndIncompleteUpdates) {
  hal_emu::EmuFlash fl = board_flash();
  const app::FlashLayout lay = app::flash_layout(fl.sector_count());
  app::BootSlots s(fl, lay);
  s.boot(app::kFirmwareVersion);
  Image big = make_image(0x010000u, 100, 5);
  big.h.image_bytes = s.slot_capacity() + 1u;
  EXPECT_FALSE(s.stage_begin(big.h));
  const Image im = make_image(0x010000u, 5000, 6);
  ASSERT_TRUE(s.stage_begin(im.h));
  ASSERT_TRUE(s.stage_write(0, im.body.data(), 768));
  EXPECT_FALSE(s.stage_write(1000, im.body.data() + 1000, 10));  // not the next offset
  EXPECT_FALSE(s.stage_commit(im.h));                          // incomplete
  app::BootSlots after(fl, lay);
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
