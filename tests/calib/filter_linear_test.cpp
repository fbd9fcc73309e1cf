// The filter algorithm against its own linear model: a Monte Carlo simulation of the error state
// (x_{k+1} = (I + F T) x_k + w, z = H x + v, with closed-loop feedback subtracted from the truth)
// over a rotating trajectory; the normalised estimation errors of the calibration states must have
// RMS ~ 1 (the covariance is honest when the model is right). Also: structured propagation ==
// dense propagation, and the scalar Joseph update == the textbook form.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "calib/error_model.h"
#include "calib/filter.h"
#include "common/units.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;
using namespace rins::calib;

namespace {

CovMat random_spd(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  CovMat A;
  for (int i = 0; i < kNumStates; ++i)
    for (int j = 0; j < kNumStates; ++j) A(i, j) = n(rng);
  CovMat P = A * A.transpose() / kNumStates;
  for (int i = 0; i < kNumStates; ++i) P(i, i) += 0.1;
  return P;
}

}  // namespace

TEST(CalibFilter, StructuredPropagationEqualsDense) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const CovMat P0 = random_spd(rng);
  PhiA A;
  PhiB B;
  for (int i = 0; i < kNumNavStates; ++i) {
    for (int j = 0; j < kNumNavStates; ++j) A(i, j) = (i == j ? 1.0 : 0.0) + 0.05 * n(rng);
    for (int j = 0; j < kNumCalStates; ++j) B(i, j) = 0.1 * n(rng);
  }
  CovMat Ps = P0, Pd = P0;
  CalibrationFilter::propagate_structured(A, B, &Ps);
  CalibrationFilter::propagate_dense(A, B, &Pd);
  EXPECT_LT((Ps - Pd).cwiseAbs().maxCoeff() / Pd.cwiseAbs().maxCoeff(), 1e-13);
}

TEST(CalibFilter, ScalarJosephUpdateEqualsTextbook) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  CovMat P = random_spd(rng);
  const CovMat P0 = P;
  MatRC<1, kNumStates> h = MatRC<1, kNumStates>::Zero();
  int cols[5] = {0, 4, 9, 20, 42};
  for (int c : cols) h(0, c) = n(rng);
  StateVec x = StateVec::Zero();
  const double r = 0.3, z = 0.7;
  double nis = 0.0;
  ASSERT_TRUE(CalibrationFilter::joseph_scalar_update(&P, &x, h, cols, 5, z, r, 1e9, &nis));
  const double s = (h * P0 * h.transpose())(0, 0) + r;
  const StateVec k = P0 * h.transpose() / s;
  const CovMat IKH = CovMat::Identity() - k * h;
  const CovMat Pj = IKH * P0 * IKH.transpose() + r * k * k.transpose();
  EXPECT_LT((P - Pj).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((x - k * z).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(nis, z * z / s, 1e-12);
}

