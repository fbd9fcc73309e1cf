// Navigation-core timing: one 200 Hz mechanization cycle (20 x 4 kHz subsamples, coning, sculling,
// second-order rotation, earth model, position), the increment compensation alone, and the
// fine-alignment step (a cycle without and with the Kalman step, and the amortised average).
#include <benchmark/benchmark.h>

#include <cmath>

#include "common/units.h"
#include "nav/alignment.h"
#include "nav/attitude.h"
#include "nav/earth.h"
#include "nav/strapdown.h"

using namespace rins;
using namespace rins::nav;

namespace {
constexpr double kLat = 40.0 * units::kDeg_rad, kTs = 2.5e-4;
constexpr int kN = 20;

void make_increments(Vec3* th, Vec3* dv) {
  for (int k = 0; k < kN; ++k) {
    const double t = k * kTs;
    th[k] = Vec3(0.349 * kTs + 1e-7 * std::sin(60.0 * t), 3e-8 * std::cos(60.0 * t), 1e-8);
    dv[k] = Vec3(1e-6, 2e-6 * std::sin(60.0 * t), 9.8 * kTs);
  }
}
}  // namespace

static void BM_StrapdownCycle20(benchmark::State& st) {
  Vec3 th[kN], dv[kN];
  make_increments(th, dv);
  Strapdown sd;
  NavState s;
  s.lat_rad = kLat;
  sd.init(s, 0.0);
  for (auto _ : st) {
    benchmark::DoNotOptimize(sd.update(th, dv, kN, kTs));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_StrapdownCycle20);

static void BM_CompensateIncrements20(benchmark::State& st) {
  Vec3 th[kN], dv[kN];
  make_increments(th, dv);
  CompensatedIncrements ci;
  for (auto _ : st) {
    compensate_increments(th, dv, kN, nullptr, nullptr, CompensationOptions(), &ci);
    benchmark::DoNotOptimize(ci);
  }
}
BENCHMARK(BM_CompensateIncrements20);

static void BM_EarthState(benchmark::State& st) {
  const Vec3 v(1e-3, -2e-3, 0.0);
  double lat = kLat;
  for (auto _ : st) {
    benchmark::DoNotOptimize(earth_state(lat, 50.0, v));
    lat += 1e-12;
  }
}
BENCHMARK(BM_EarthState);

// Fine alignment: arg 0 = a cycle without the Kalman step, arg 1 = the cycle with it (worst case:
// predict 12x12 + 3 scalar updates + feedback), measured by forcing decimation = 1.
static void BM_FineAlignmentStep(benchmark::State& st) {
  FineConfig fc;
  fc.decimation = st.range(0) == 1 ? 1 : 200;
  FineAlignment fa;
  fa.set_config(fc);
  const EarthState es = earth_state(kLat, 50.0, Vec3::Zero());
  const Vec3 th = es.omega_ie_n_radps * 0.005, dv = -es.g_n_mps2 * 0.005;
  fa.start(Quat::Identity(), kLat, 50.0, 0.0);
  int n = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(fa.step(th, dv, 0.005));
    if (fc.decimation == 200 && ++n == 199) {  // never let the Kalman step into the arg-0 timing
      st.PauseTiming();
      fa.start(Quat::Identity(), kLat, 50.0, 0.0);
      n = 0;
      st.ResumeTiming();
    }
  }
  st.SetLabel(st.range(0) == 1 ? "with Kalman step (worst case)" : "mechanization only");
}
BENCHMARK(BM_FineAlignmentStep)->Arg(0)->Arg(1);
