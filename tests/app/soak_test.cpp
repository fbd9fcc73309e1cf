// Soak: app::Firmware navigating on the emulated board (emu::Harness, short-static: 120 s of
// alignment, then navigation) for RINS_SOAK_HOURS of board time. No overrun, flat memory (peak RSS
// after the first minute and at the end), every counter consistent: cycles = 200 Hz x time, frames
// = 4 kHz x time, no invalid cycle, no reader fault, no frame missing, nothing dropped from the
// output ring, one record per second. Prints the figures.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "app/firmware.h"
#include "emu/harness.h"
#include "emu/scenario.h"
#include "hal_emu/emu_board.h"

using namespace rins;

namespace {

// Peak-RSS growth allowed between 60 s and the end. Under AddressSanitizer the allocator's
// metadata, shadow pages and quarantine add 0.8-1.4 MB over the hour with no leak (LeakSanitizer
// checks leaks there), so the flat-RSS bound of fixed buffers is the Release build's.
#if defined(__SANITIZE_ADDRESS__)
constexpr long kRssGrowthBoundKib = 4096;
#else
constexpr long kRssGrowthBoundKib = 1024;
#endif


long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

class Watch final : public emu::HarnessObserver {
 public:
  void on_record(const app::NavRecord& r) override {
    ++records;
    if (rss_start_kib == 0 && r.t_s >= 60.0) rss_start_kib = peak_rss_kib();
  }
  long records = 0;
  long rss_start_kib = 0;
};

}  // namespace

TEST(RINS_SOAK_SUITE, NavigationOnTheEmulatedBoardStaysConsistent) {
  const double hours = RINS_SOAK_HOURS;
  const double duration_s = hours * 3600.0;
  emu::Scenario s = emu::load_scenario(std::string(RINS_SOURCE_DIR) + "/scenarios/short-static.toml");
  emu::HarnessOptions o;
  o.seed = 5;
  o.duration_s = duration_s;
  o.selfcal = false;
  o.convergence = false;
  emu::Harness h(s, o);
  Watch w;
  const auto t0 = std::chrono::steady_clock::now();
  struct End final : emu::HarnessObserver {
    Watch& w;
    emu::Harness& h;
    app::LoopCounters loop;
    io::ReaderCounters reader;
    io::FrontEndCounters fe;
    std::uint64_t latched = 0;
    double board_s = 0.0;
    app::Mode mode = app::Mode::kBoot;
    End(Watch& ww, emu::Harness& hh) : w(ww), h(hh) {}
    void on_record(const app::NavRecord& r) override { w.on_record(r); }
    void on_boot_end(int) override {
      const app::Firmware& fw = *h.firmware();
      loop = fw.counters();
      reader = fw.reader().counters();
      fe = fw.front_end().counters();
      latched = h.board()->fpga().counters().latched;
      board_s = h.board()->clock().now_s();
      mode = fw.mode();
    }
  } end(w, h);
  h.run(&end);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const long rss_end_kib = peak_rss_kib();
  std::printf("soak %.0f h: board %.3f s, %u cycles, %u overruns, %u invalid cycles, %u output dropped, "
              "%llu frames latched, %u accepted, %ld records, peak RSS %ld KiB after 60 s, %ld KiB at the end, "
              "wall %.1f s\n",
              hours, end.board_s, end.loop.cycles, end.loop.overrun_late + end.loop.overrun_long,
              end.loop.invalid_cycles, end.loop.output_dropped, static_cast<unsigned long long>(end.latched),
              end.reader.frames_accepted, w.records, w.rss_start_kib, rss_end_kib, wall_s);
  EXPECT_NEAR(end.board_s, duration_s, 0.01);
  EXPECT_EQ(end.mode, app::Mode::kNavigation);
  // 200 Hz x time (the cycle of the last edge is still owed) and 4 kHz x time.
  EXPECT_NEAR(static_cast<double>(end.loop.cycles), 200.0 * duration_s, 1.0);
  EXPECT_NEAR(static_cast<double>(end.latched), 4000.0 * duration_s, 20.0);
  EXPECT_EQ(end.reader.frames_accepted, 20u * end.loop.cycles);  // every frame of every cycle
  EXPECT_EQ(end.loop.overrun_late + end.loop.overrun_long, 0u);
  EXPECT_EQ(end.loop.catchup_cycles, 0u);
  EXPECT_EQ(end.loop.invalid_cycles, 0u);
  EXPECT_EQ(end.loop.nav_rejected, 0u);
  EXPECT_EQ(end.loop.output_dropped, 0u);
  EXPECT_EQ(end.reader.fault_total(), 0u);
  EXPECT_EQ(end.reader.missing, 0u);
  EXPECT_EQ(end.reader.resyncs, 0u);
  EXPECT_EQ(end.fe.bridged_samples, 0u);
  EXPECT_EQ(end.fe.invalid_cycles, 1u);  // the priming cycle after boot
  EXPECT_NEAR(static_cast<double>(w.records), end.loop.cycles / 200.0, 1.0);  // 1 Hz records
  ASSERT_GT(w.rss_start_kib, 0);
  EXPECT_LE(rss_end_kib - w.rss_start_kib, kRssGrowthBoundKib) << "peak RSS grew";  // flat: fixed buffers only
}
