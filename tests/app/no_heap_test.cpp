// No heap in the firmware loop: 2000 ISR cycles (latch reader, front end, compensation, strapdown,
// output records) on a heap-free fake board with a counting global operator new: zero allocations.
// (The firmware libraries are built with EIGEN_NO_MALLOC, so an Eigen allocation would assert too;
// the app_no_heap_symbols test checks that the libraries do not reference malloc/new at all.)
#include <gtest/gtest.h>

// The replacement operators below pair malloc/free on purpose.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "app/firmware.h"
#include "fake_board.h"
#include "nav/earth.h"

namespace {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load()) ++g_allocs;
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  if (g_counting.load()) ++g_allocs;
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace rins;

TEST(NoHeap, TheInterruptLoopNeverAllocates) {
  // The counter works (a control allocation is seen).
  g_counting = true;
  int* probe = new int(3);
  g_counting = false;
  delete probe;
  ASSERT_EQ(g_allocs.load(), 1);
  g_allocs = 0;

  static test::FakeBoard board;  // static: the firmware object is large (output ring)
  app::FirmwareConfig cfg;
  cfg.front_end.fog_lsb_rad = 4.84813681109536e-9;
  for (double& l : cfg.front_end.piga_lsb_mps) l = 1e-5;
  cfg.front_end.piga_counter_bits = 24;
  cfg.front_end.max_pulses_per_sample = 5000;
  cfg.lat_rad = 0.5;
  cfg.start_in_navigation = true;
  cfg.initial_state.lat_rad = 0.5;
  cfg.output_decimation = 10;
  static app::Firmware fw(board.hal(), cfg, nullptr);
  ASSERT_TRUE(fw.boot());
  g_counting = true;
  for (int k = 0; k < 2000; ++k) {
    board.latch_cycle();
    board.fire();
    fw.background();
    app::NavRecord r;
    while (fw.pop_output(&r)) {
    }
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(fw.counters().cycles, 2000u);
  EXPECT_EQ(fw.reader().counters().missing, 0u);
  EXPECT_EQ(fw.strapdown().cycles(), 1999u);  // the first cycle primes the FOG delay line
  // A level IMU at rest measuring 9.79 m/s^2 for 10 s: vU integrates (9.79 - g(L)) exactly, the
  // horizontal channels stay at quantization level.
  const double g = nav::normal_gravity_mps2(0.5, 0.0);
  const double T = fw.strapdown().time_s() - fw.nav_start_time_s();
  const Vec3 v = fw.strapdown().state().v_n_mps;
  EXPECT_NEAR(v.z(), (9.79 - g) * T, 1e-4);
  EXPECT_LT(std::hypot(v.x(), v.y()), 1e-4);
}
