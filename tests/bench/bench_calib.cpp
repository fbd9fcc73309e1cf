// Benchmarks of the self-calibration (issue 5, "must show" 6):
//  - the covariance time update: block-structured (only the 9 nav rows of Phi differ from I, their
//    all-zero columns skipped, the symmetric nav block's upper half) vs a dense 43x43 Phi P Phi^T,
//    in the same run; Arg 0: the Phi of one 20-cycle epoch of the filter's F on a rotating base
//    (its lever-arm columns are zero), Arg 1: a fully dense random Phi;
//  - one epoch's measurement update: 3 sequential scalar Joseph updates (position rows, the
//    default) and 6 (with the velocity rows, the target replay's configuration);
//  - one navigation cycle of the filter's ISR part (F rows + Phi accumulation);
//  - the same split per epoch (20 cycles, one background pass each, manual time): Arg 0 times the
//    ISR part (us per cycle), Arg 1 the background passes (us per piece of the epoch's work);
//  - the whole default calibration in-process through the emulation harness (what rins-emu
//    calibrate runs): 2100 s of 4 kHz frames -> emulated board -> app::Firmware (EMIF reader, front
//    end, compensation, alignment, strapdown, the 43-state filter) (scenarios/paper-table2.toml), one core.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

#include <memory>
#include <random>
#include <string>

#include "calib/error_model.h"
#include "emu/harness.h"
#include "calib/filter.h"
#include "nav/attitude.h"

using namespace rins;
using namespace rins::calib;

namespace {

// Phi of one epoch (20 cycles of 5 ms) of the filter's F: inner axis turning at 9 deg/s on a static
// base at 28 deg N, a calibrated (non-zero) estimate set.
void epoch_phi(PhiA* A, PhiB* B) {
  const double L = 0.49, T = 0.005, rate = 9.0 * 3.141592653589793 / 180.0;
  ImuParams est;
  est.S_g(0, 0) = 2e-4;
  est.S_g(1, 0) = 1e-4;
  est.S_a(0, 1) = -1e-4;
  est.S_a(2, 2) = 3e-4;
  est.b_g_radps = Vec3(1e-7, -2e-7, 3e-7);
  est.b_a_mps2 = Vec3(1e-3, 2e-3, -1e-3);
  est.Kw_mps2_per_radps = Vec3(2.0, -1.0, 3.0);
  est.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  est.lever_inner_m = Vec3(0.01, 0.01, -0.02);
  est.accel_lag_s = 2e-4;
  CompensationMatrices m;
  make_compensation_matrices(est, &m);
  A->setIdentity();
  B->setZero();
  const Vec3 wie(0.0, 7.292115e-5 * std::cos(L), 7.292115e-5 * std::sin(L));
  for (int k = 0; k < 20; ++k) {
    const Mat3 C = nav::rot_z(rate * T * (k + 0.5)).transpose();
    ErrorModelPoint pt;
    pt.C_b_n = C;
    pt.lat_rad = L;
    pt.w_ib_b_radps = Vec3(0.0, 0.0, rate) + C.transpose() * wie;
    pt.wdot_ib_b_radps2 = Vec3(0.0, 0.0, 0.0);
    stationary_base_forces(C, L, 0.0, pt.w_ib_b_radps, pt.wdot_ib_b_radps2, m, &pt.f_b_mps2,
                           &pt.f1_b_mps2);
    NavRows F;
    nav_error_rows(pt, m, &F);
    const PhiA Fnn = F.block<kNumNavStates, kNumNavStates>(0, 0);
    const PhiB Fnc = F.block<kNumNavStates, kNumCalStates>(0, kCalBase);
    const PhiB Bn = *B + T * (Fnn * *B + Fnc);
    *A = *A + T * (Fnn * *A);
    *B = Bn;
  }
}

struct Fixture {
  CovMat P;
  PhiA A;
  PhiB B;
  explicit Fixture(bool dense_phi = true) {
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    CovMat M;
    for (int i = 0; i < kNumStates; ++i)
      for (int j = 0; j < kNumStates; ++j) M(i, j) = n(rng);
    P = M * M.transpose();
    for (int i = 0; i < kNumNavStates; ++i) {
      for (int j = 0; j < kNumNavStates; ++j) A(i, j) = (i == j) + 1e-3 * n(rng);
      for (int j = 0; j < kNumCalStates; ++j) B(i, j) = 1e-3 * n(rng);
    }
    if (!dense_phi) epoch_phi(&A, &B);
  }
};

// Per iteration: P restored, then kSteps steps (the restore, a 43x43 copy, is amortised over them;
// items_per_second = steps per second).
constexpr int kSteps = 8;

void BM_CovPropagateStructured(benchmark::State& st) {
  Fixture f(st.range(0) != 0);
  CovMat P = f.P;
  for (auto _ : st) {
    P = f.P;
    for (int i = 0; i < kSteps; ++i) CalibrationFilter::propagate_structured(f.A, f.B, &P);
    benchmark::DoNotOptimize(P.data());
  }
  st.SetItemsProcessed(st.iterations() * kSteps);
}
BENCHMARK(BM_CovPropagateStructured)->Arg(0)->Arg(1);

void BM_CovPropagateDense(benchmark::State& st) {
  Fixture f(st.range(0) != 0);
  CovMat P = f.P;
  for (auto _ : st) {
    P = f.P;
    for (int i = 0; i < kSteps; ++i) CalibrationFilter::propagate_dense(f.A, f.B, &P);
    benchmark::DoNotOptimize(P.data());
  }
  st.SetItemsProcessed(st.iterations() * kSteps);
}
BENCHMARK(BM_CovPropagateDense)->Arg(0)->Arg(1);

// Arg: the first measurement row (3: position rows only, 0: velocity and position rows).
void BM_EpochUpdate(benchmark::State& st) {
  const int first_row = static_cast<int>(st.range(0));
  Fixture f;
  MeasurementPoint mp;
  mp.C_b_n = nav::dcm_from_rotvec(Vec3(0.1, 0.2, 0.3));
  mp.lat_rad = 0.5;
  mp.w_ib_b_radps = Vec3(0.3, 0.0, 0.0);
  CompensationMatrices m;
  ImuParams p;
  p.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  make_compensation_matrices(p, &m);
  BaseSite site;
  site.lat_rad = 0.5;
  MeasVec z;
  MeasMat H;
  base_measurement(mp, site, m, &z, &H);
  for (auto _ : st) {
    CovMat P = f.P;
    StateVec x = StateVec::Zero();
    for (int i = first_row; i < 6; ++i) {
      int cols[kNumStates], n = 0;
      for (int c = 0; c < kNumStates; ++c)
        if (H(i, c) != 0.0) cols[n++] = c;
      const MatRC<1, kNumStates> h = H.row(i);
      CalibrationFilter::joseph_scalar_update(&P, &x, h, cols, n, 1e-5, 1e-10, 1e9, nullptr);
    }
    benchmark::DoNotOptimize(P.data());
  }
}
BENCHMARK(BM_EpochUpdate)->Arg(3)->Arg(0);

// A default filter on a static base turning about x, with the cycle's kinematics and measurement point.
struct FilterCycle {
  std::unique_ptr<CalibrationFilter> f = std::make_unique<CalibrationFilter>();
  ErrorModelPoint pt;
  MeasurementPoint mp;
  FilterCycle() {
    BaseSite site;
    site.lat_rad = 0.49;
    f->init(default_calib_config(2.9e-8, 1.96e-5, 1.5e-9, 5e-6), ImuParams(), site);
    pt.lat_rad = 0.49;
    pt.w_ib_b_radps = Vec3(0.35, 0.0, 0.0);
    pt.f_b_mps2 = pt.f1_b_mps2 = Vec3(0.0, 0.0, 9.79);
    mp.lat_rad = 0.49;
  }
};

void BM_FilterCycleIsr(benchmark::State& st) {
  FilterCycle c;
  auto& f = c.f;
  const ErrorModelPoint& pt = c.pt;
  const MeasurementPoint& mp = c.mp;
  for (auto _ : st) {
    benchmark::DoNotOptimize(f->on_cycle_isr(pt, mp, 0.005));
    f->background_slice();
  }
}
BENCHMARK(BM_FilterCycleIsr);

void BM_FilterIsrAndSlices(benchmark::State& st) {
  const bool slices = st.range(0) != 0;
  FilterCycle c;
  auto& f = c.f;
  using Clock = std::chrono::steady_clock;
  for (auto _ : st) {
    Clock::duration d{};
    for (int k = 0; k < 20; ++k) {
      const auto t0 = Clock::now();
      benchmark::DoNotOptimize(f->on_cycle_isr(c.pt, c.mp, 0.005));
      const auto t1 = Clock::now();
      f->background_slice();
      d += slices ? Clock::now() - t1 : t1 - t0;
    }
    st.SetIterationTime(std::chrono::duration<double>(d).count());
  }
  st.SetItemsProcessed(st.iterations() * (slices ? f->pieces_per_epoch() : 20));
  st.counters["pieces_per_epoch"] = f->pieces_per_epoch();
}
BENCHMARK(BM_FilterIsrAndSlices)->Arg(0)->Arg(1)->UseManualTime();

void BM_WholeDefaultCalibration(benchmark::State& st) {
  const std::string file = std::string(__FILE__);
  const std::string root = file.substr(0, file.rfind("/tests/bench/"));
  const rins::emu::Scenario s = rins::emu::load_scenario(root + "/scenarios/paper-table2.toml");
  rins::emu::HarnessOptions o;
  o.convergence = false;
  o.passes = 1;
  for (auto _ : st) {
    const auto r = rins::emu::run_calibration(s, o);
    benchmark::DoNotOptimize(r.estimate.b_g_radps.data());
  }
}
BENCHMARK(BM_WholeDefaultCalibration)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
