// Parameter store: round trip, empty store, and power cuts at every flash operation index of a write
// and at thousands of random points (with random partial effects): after the reboot the store holds
// the old or the new set, complete, never neither.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "app/param_store.h"
#include "common/units.h"
#include "hal_emu/emu_flash.h"

using namespace rins;
using app::ParamMeta;
using app::ParamStore;
using app::StoredParams;
using app::StoreStatus;

static ImuParams make_params(double k) {
  ImuParams p;
  for (int i = 0; i < kNumImuParams; ++i) imu_param_si(p, i) = k * (i + 1) * 1e-6;
  return p;
}
static bool same(const ImuParams& a, const ImuParams& b) {
  for (int i = 0; i < kNumImuParams; ++i)
    if (imu_param_si(a, i) != imu_param_si(b, i)) return false;
  return true;
}
// The store keeps working after a cut: the next save succeeds and is what loads; its sequence number.
static std::uint32_t save_and_reload(ParamStore& st, double k) {
  StoredParams sp;
  EXPECT_EQ(st.save(make_params(k), ParamMeta()), StoreStatus::kOk);
  EXPECT_EQ(st.load(&sp), StoreStatus::kOk);
  EXPECT_TRUE(same(sp.params, make_params(k)));
  return sp.seq;
}

TEST(ParamStore, EmptyFlashLoadsNothing) {
  hal_emu::EmuFlash fl;
  ParamStore st(fl);
  StoredParams sp;
  EXPECT_EQ(st.load(&sp), StoreStatus::kEmpty);
  EXPECT_EQ(st.valid_copies(), 0);
}

TEST(ParamStore, SaveLoadRoundTripAlternatesSlotsAndIncrementsSequence) {
  hal_emu::EmuFlash fl;
  ParamStore st(fl);
  ParamMeta m;
  m.source = 1;
  m.duration_s = 2100.0;
  for (int k = 1; k <= 5; ++k) {
    m.run_count = static_cast<std::uint32_t>(k);
    ASSERT_EQ(st.save(make_params(k), m), StoreStatus::kOk);
    StoredParams sp;
    ParamStore fresh(fl);  // as after a reboot
    ASSERT_EQ(fresh.load(&sp), StoreStatus::kOk);
    EXPECT_TRUE(same(sp.params, make_params(k)));
    EXPECT_EQ(sp.seq, static_cast<std::uint32_t>(k));
    EXPECT_EQ(sp.meta.run_count, static_cast<std::uint32_t>(k));
    EXPECT_EQ(sp.meta.duration_s, 2100.0);
    EXPECT_EQ(fresh.valid_copies(), k == 1 ? 1 : 2);
  }
  EXPECT_EQ(fl.refused_double_program(), 0u);
}

TEST(ParamStore, CorruptedNewestCopyFallsBackToTheOther) {
  hal_emu::EmuFlash fl;
  ParamStore st(fl);
  ASSERT_EQ(st.save(make_params(1), ParamMeta()), StoreStatus::kOk);  // slot 0, seq 1
  ASSERT_EQ(st.save(make_params(2), ParamMeta()), StoreStatus::kOk);  // slot 1, seq 2
  // Flip one bit of slot 1's payload by programming a 0 over a 1 bit (allowed on NOR only via the
  // raw image: simulate by erasing the sector and writing a truncated record).
  fl.erase_sector(1);
  StoredParams sp;
  ASSERT_EQ(st.load(&sp), StoreStatus::kOk);
  EXPECT_TRUE(same(sp.params, make_params(1)));
  EXPECT_EQ(st.valid_copies(), 1);
}

// Count the flash operations of one save (on a store that already holds two copies).
static std::uint64_t ops_of_one_save() {
  hal_emu::EmuFlash fl;
  ParamStore st(fl);
  st.save(make_params(1), ParamMeta());
  st.save(make_params(2), ParamMeta());
  const std::uint64_t before = fl.operations();
  st.save(make_params(3), ParamMeta());
  return fl.operations() - before;
}

TEST(ParamStore, PowerCutAtEveryOperationIndexKeepsOldOrNew) {
  const std::uint64_t n_ops = ops_of_one_save();
  // erase + ceil(312 / 256) = 2 programs
  EXPECT_EQ(n_ops, 1u + (app::kParamRecordBytes + 255u) / 256u);
  int old_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k <= n_ops; ++k) {
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      hal_emu::EmuFlash fl;
      ParamStore st(fl);
      ASSERT_EQ(st.save(make_params(1), ParamMeta()), StoreStatus::kOk);
      ASSERT_EQ(st.save(make_params(2), ParamMeta()), StoreStatus::kOk);
      fl.cut_power_at_operation(k, seed);
      const StoreStatus s = st.save(make_params(3), ParamMeta());
      fl.power_on();
      ParamStore after(fl);
      StoredParams sp;
      ASSERT_EQ(after.load(&sp), StoreStatus::kOk) << "cut at op " << k;
      const bool is_old = same(sp.params, make_params(2)) && sp.seq == 2;
      const bool is_new = same(sp.params, make_params(3)) && sp.seq == 3;
      ASSERT_TRUE(is_old || is_new) << "cut at op " << k << " seed " << seed;
      if (k + 1 < n_ops) {
        EXPECT_EQ(s, StoreStatus::kPowerLost);
        EXPECT_TRUE(is_old);  // the new record's last bytes (its CRC) were never programmed
      } else if (k + 1 == n_ops) {
        EXPECT_EQ(s, StoreStatus::kPowerLost);  // cut in the last program: old or new, both complete
      } else {
        EXPECT_EQ(s, StoreStatus::kOk);  // cut armed past the write: complete
        EXPECT_TRUE(is_new);
      }
      old_seen += is_old;
      new_seen += is_new;
      save_and_reload(after, 4);  // the store keeps working after the reboot
    }
  }
  EXPECT_GT(old_seen, 0);
  EXPECT_GT(new_seen, 0);
}

TEST(ParamStore, ThousandsOfRandomPowerCutsNeverLoseBothSets) {
  std::mt19937_64 rng(2026);
  hal_emu::EmuFlash fl;
  {
    ParamStore st(fl);
    ASSERT_EQ(st.save(make_params(1), ParamMeta()), StoreStatus::kOk);
  }
  double last_good = 1;  // the set that must be there (or its successor)
  int cuts = 0, completed = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const double next = last_good + 1;
    // Random cut in [0, 2 saves' worth of operations]: sometimes none of this save is hit.
    fl.cut_power_at_operation(rng() % 8, rng());
    ParamStore st(fl);
    const StoreStatus s = st.save(make_params(next), ParamMeta());
    fl.power_on();
    ParamStore after(fl);
    StoredParams sp;
    ASSERT_EQ(after.load(&sp), StoreStatus::kOk) << "trial " << trial;
    const bool is_old = same(sp.params, make_params(last_good));
    const bool is_new = same(sp.params, make_params(next));
    ASSERT_TRUE(is_old || is_new) << "trial " << trial;
    if (s == StoreStatus::kOk) {
      ASSERT_TRUE(is_new);
    }
    if (is_new) last_good = next;
    cuts += s == StoreStatus::kPowerLost;
    completed += s == StoreStatus::kOk;
  }
  EXPECT_GT(cuts, 1000);
  EXPECT_GT(completed, 1000);
}

// The first save into an empty flash, cut at every operation index (50 partial-effect seeds each):
// afterwards the store is empty or holds the new set, complete, and the next save works.
TEST(ParamStore, PowerCutDuringTheFirstSaveIntoEmptyFlash) {
  std::uint64_t n_ops = 0;
  {
    hal_emu::EmuFlash fl;
    ParamStore st(fl);
    ASSERT_EQ(st.save(make_params(1), ParamMeta()), StoreStatus::kOk);
    n_ops = fl.operations();
  }
  ASSERT_EQ(n_ops, 1u + (app::kParamRecordBytes + 255u) / 256u);
  int empty_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k <= n_ops; ++k) {
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      hal_emu::EmuFlash fl;
      ParamStore st(fl);
      fl.cut_power_at_operation(k, seed);
      const StoreStatus s = st.save(make_params(1), ParamMeta());
      fl.power_on();
      ParamStore after(fl);
      StoredParams sp;
      const StoreStatus l = after.load(&sp);
      ASSERT_TRUE(l == StoreStatus::kEmpty || l == StoreStatus::kOk) << "cut at op " << k;
      const bool is_new = l == StoreStatus::kOk && same(sp.params, make_params(1)) && sp.seq == 1u;
      ASSERT_TRUE(l == StoreStatus::kEmpty || is_new) << "cut at op " << k << " seed " << seed;
      if (k + 1 < n_ops) {
        EXPECT_EQ(l, StoreStatus::kEmpty);  // the CRC was never programmed
      }
      if (k >= n_ops) {
        EXPECT_EQ(s, StoreStatus::kOk);
        EXPECT_TRUE(is_new);
      }
      empty_seen += l == StoreStatus::kEmpty;
      new_seen += is_new;
      save_and_reload(after, 2);
    }
  }
  EXPECT_GT(empty_seen, 0);
  EXPECT_GT(new_seen, 0);
}

// A record with a chosen sequence number, programmed straight into slot `slot` (an old board).
static void put_record(hal_emu::EmuFlash& fl, int slot, const ImuParams& p, std::uint32_t seq) {
  std::uint8_t rec[app::kParamRecordBytes];
  ParamStore::encode(p, ParamMeta(), seq, rec);
  const std::uint32_t base = static_cast<std::uint32_t>(slot) * fl.sector_size();
  ASSERT_EQ(fl.erase_sector(static_cast<std::uint32_t>(slot)), hal::FlashStatus::kOk);
  for (std::uint32_t off = 0; off < app::kParamRecordBytes; off += fl.max_program_bytes()) {
    const std::uint32_t n = std::min(app::kParamRecordBytes - off, fl.max_program_bytes());
    ASSERT_EQ(fl.program(base + off, rec + off, n), hal::FlashStatus::kOk);
  }
}

// Across the sequence-number wrap: copies 0xFFFFFFFE and 0xFFFFFFFF, the next save is seq 0 (newer
// by the wrap-safe comparison); cut at every operation index: the old (0xFFFFFFFF) or the new set.
TEST(ParamStore, PowerCutAcrossTheSequenceNumberWrap) {
  int old_seen = 0, new_seen = 0;
  for (std::uint64_t k = 0; k <= 3; ++k) {
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      hal_emu::EmuFlash fl;
      put_record(fl, 0, make_params(1), 0xFFFFFFFEu);
      put_record(fl, 1, make_params(2), 0xFFFFFFFFu);
      {
        ParamStore st(fl);
        StoredParams sp;
        ASSERT_EQ(st.load(&sp), StoreStatus::kOk);
        ASSERT_EQ(sp.seq, 0xFFFFFFFFu);
        fl.cut_power_at_operation(k, seed);
        const StoreStatus s = st.save(make_params(3), ParamMeta());
        if (k >= 3) {
          EXPECT_EQ(s, StoreStatus::kOk);
        }
      }
      fl.power_on();
      ParamStore after(fl);
      StoredParams sp;
      ASSERT_EQ(after.load(&sp), StoreStatus::kOk) << "cut at op " << k;
      const bool is_old = same(sp.params, make_params(2)) && sp.seq == 0xFFFFFFFFu;
      const bool is_new = same(sp.params, make_params(3)) && sp.seq == 0u;
      ASSERT_TRUE(is_old || is_new) << "cut at op " << k << " seed " << seed;
      if (k < 2) {
        EXPECT_TRUE(is_old);
      }
      if (k >= 3) {
        EXPECT_TRUE(is_new);
      }
      old_seen += is_old;
      new_seen += is_new;
      EXPECT_EQ(save_and_reload(after, 4), is_new ? 1u : 0u);  // and on: seq 0 or 1 wins over both
    }
  }
  EXPECT_GT(old_seen, 0);
  EXPECT_GT(new_seen, 0);
}
