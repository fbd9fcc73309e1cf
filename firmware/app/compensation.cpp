#include "app/compensation.h"

#include <cmath>

namespace rins {
namespace app {

bool Compensation::set(const ImuParams& p) {
  bool zero = true;
  for (int i = 0; i < kNumImuParams; ++i) {
    const double v = imu_param_si(p, i);
    if (!std::isfinite(v)) return false;
    if (v != 0.0) zero = false;
  }
  // The invertibility check is calib's (|det(I + S)| > 1e-6 and a finite inverse).
  calib::CompensationMatrices m;
  calib::make_compensation_matrices(p, &m);
  if (!m.valid) return false;
  sc_.set_matrices(m);
  identity_ = zero;
  return true;
}

}  // namespace app
}  // namespace rins
