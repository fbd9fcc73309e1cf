#include "emu/path_check.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "app/self_calibration.h"
#include "calib/error_model.h"
#include "calib/states.h"
#include "common/units.h"
#include "emu/harness.h"
#include "emu/truth.h"
#include "nav/attitude.h"

namespace rins::emu {

namespace {

bool is_lever_param(int i) { return i >= 27 && i <= 32; }  // lever.outer / lever.inner (imu_params.h)

// Rows of the prior-normalised coordinates over the filter state: every checked parameter, then the
// lever sums (lever arms active).
struct Coordinates {
  std::vector<std::string> names;
  std::vector<Eigen::RowVectorXd> rows;
};

Coordinates normalised_coordinates(const calib::CalibrationFilter& f) {
  Coordinates c;
  const ImuParams& ps = f.config().prior_sigma;
  for (int i = 0; i < kNumImuParams; ++i) {
    const int s = calib::state_of_imu_param(i);
    const double p = std::fabs(imu_param_si(ps, i));
    if (is_lever_param(i) || !f.state_active(s) || !(p > 0.0)) continue;
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(calib::kNumStates);
    r(s) = 1.0 / p;
    c.names.push_back(imu_param_info(i).name);
    c.rows.push_back(r);
  }
  const char* ax[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const int a = calib::kLox + k, b = calib::kRix + k;
    if (!f.state_active(a) || !f.state_active(b)) continue;
    const double p = std::hypot(ps.lever_outer_m[k], ps.lever_inner_m[k]);
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(calib::kNumStates);
    r(a) = r(b) = 1.0 / p;
    c.names.push_back(std::string("lever.total.") + ax[k]);
    c.rows.push_back(r);
  }
  return c;
}

std::vector<WeakDirection> weakest_directions(const calib::CalibrationFilter& f, int n, int ncomp) {
  const Coordinates c = normalised_coordinates(f);
  const int m = static_cast<int>(c.rows.size());
  std::vector<WeakDirection> out;
  if (m == 0) return out;
  Eigen::MatrixXd M(m, calib::kNumStates);
  for (int i = 0; i < m; ++i) M.row(i) = c.rows[i];
  const Eigen::MatrixXd P = f.covariance();
  const Eigen::MatrixXd Pn = M * P * M.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Pn + Pn.transpose()));
  // Ascending eigenvalues: the weakest (largest posterior/prior) last.
  for (int k = m - 1; k >= 0 && static_cast<int>(out.size()) < n; --k) {
    WeakDirection d;
    d.sigma_ratio = std::sqrt(std::max(0.0, es.eigenvalues()(k)));
    const Eigen::VectorXd v = es.eigenvectors().col(k);
    std::vector<int> idx(m);
    for (int i = 0; i < m; ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return std::fabs(v(a)) > std::fabs(v(b)); });
    const int sign = v(idx[0]) < 0.0 ? -1 : 1;  // the largest component positive
    for (int j = 0; j < std::min(ncomp, m); ++j) d.components.emplace_back(c.names[idx[j]], sign * v(idx[j]));
    out.push_back(d);
  }
  return out;
}

}  // namespace

std::vector<ObservabilityEntry> observability_entries(const calib::CalibrationFilter& f) {
  std::vector<ObservabilityEntry> e;
  const ImuParams& ps = f.config().prior_sigma;
  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    ObservabilityEntry x;
    x.name = info.name;
    x.unit = info.unit;
    x.prior_sigma = std::fabs(imu_param_si(ps, i)) / info.si_per_unit;
    x.sigma = f.param_sigma(i) / info.si_per_unit;
    x.estimated = f.state_active(calib::state_of_imu_param(i)) && x.prior_sigma > 0.0;
    x.checked = x.estimated && !is_lever_param(i);
    e.push_back(x);
  }
  const calib::CovMat& P = f.covariance();
  const char* ax[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const int a = calib::kLox + k, b = calib::kRix + k;
    ObservabilityEntry x;
    x.name = std::string("lever.total.") + ax[k];
    x.unit = "mm";
    x.prior_sigma = std::hypot(ps.lever_outer_m[k], ps.lever_inner_m[k]) / units::kMm_m;
    const double v = P(a, a) + P(b, b) + 2.0 * P(a, b);
    x.estimated = f.state_active(a) && f.state_active(b) && x.prior_sigma > 0.0;
    x.sigma = x.estimated ? std::sqrt(std::max(0.0, v)) / units::kMm_m : x.prior_sigma;
    x.checked = x.estimated;
    e.push_back(x);
  }
  for (ObservabilityEntry& x : e) x.poorly_observable = x.checked && x.ratio() > kPoorObservabilityRatio;
  return e;
}

std::vector<std::string> poorly_observable_names(const std::vector<ObservabilityEntry>& e) {
  std::vector<std::string> n;
  for (const ObservabilityEntry& x : e)
    if (x.poorly_observable) n.push_back(x.name);
  return n;
}

std::string poorly_observable_warning(const std::vector<std::string>& names) {
  if (names.empty()) return "";
  std::string s = "poorly observable on this path (final sigma above half the prior sigma): ";
  for (std::size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s + "; the path does not determine these estimates";
}

PathCheckResult path_check(const Scenario& s, const PathCheckOptions& o) {
  if (o.at != "truth" && o.at != "prior") throw std::invalid_argument("at: '" + o.at + "' is not truth or prior");
  const app::SelfCalConfig sc = make_selfcal_config(s);
  calib::BaseSite site;
  site.lat_rad = sc.lat_rad;
  site.lon_rad = sc.lon_rad;
  site.h_m = sc.h_m;
  auto f = std::make_unique<calib::CalibrationFilter>();  // ~50 kB
  f->init(sc.filter, o.at == "truth" ? s.truth : s.prior, site);
  const TruthModel tm(s, MotionSource::kScenarioPath);
  const double T = 1.0 / s.board.nav_rate_hz;
  const double t0 = s.path_start_s();
  const long n = std::lround(s.path_duration_s() / T);
  const Mat3 Ctn = tm.C_t_n();
  // The gimbal motion per cycle as app::GimbalTracker derives it from consecutive encoder readings
  // (here the exact gimbal attitude C_b_t = C_t_n^T C_b_n): mean relative rate, its change; the filter's
  // inputs from it as app::SelfCalibration builds them (no attitude error: the strapdown, reference
  // and true attitudes coincide).
  Mat3 G_prev = Ctn.transpose() * tm.C_b_n(t0);
  Vec3 w_prev = Vec3::Zero();
  bool have_w = false;
  const calib::MeasVec z0 = calib::MeasVec::Zero();
  double relin_at_s = -1.0;
  for (long k = 1; k <= n; ++k) {
    const double t1 = t0 + static_cast<double>(k) * T;
    if (o.one_boot && relin_at_s < 0.0 && sc.relinearise_after_s > 0.0 && t1 - t0 >= sc.relinearise_after_s) {
      f->request_relinearisation();  // as app::SelfCalibration in a boot from nominal parameters
      relin_at_s = t1 - t0;
    }
    const Mat3 G = Ctn.transpose() * tm.C_b_n(t1);
    const Vec3 d = nav::rotvec_from_dcm(G_prev.transpose() * G);
    const Mat3 G_mid = G_prev * nav::dcm_from_rotvec(0.5 * d);
    const Vec3 w_tb = d / T;
    const Vec3 wdot_tb = have_w ? Vec3((w_tb - w_prev) / T) : Vec3::Zero();
    G_prev = G;
    w_prev = w_tb;
    have_w = true;
    app::CycleKinematics kin;
    kin.w_tb_radps = w_tb;
    kin.wdot_tb_radps2 = wdot_tb;
    kin.C_rate_mid = kin.C_mid = Ctn * G_mid;
    kin.C_end = Ctn * G;
    kin.v_n_mps = tm.state(t1).imu_velocity_n_mps;
    kin.lat_rad = site.lat_rad;
    kin.lon_rad = site.lon_rad;
    kin.h_m = site.h_m;
    kin.T_s = T;
    calib::ErrorModelPoint pt;
    calib::MeasurementPoint mp;
    app::filter_points(kin, f->matrices(), &pt, &mp);
    calib::MeasMat H;
    calib::measurement_matrix(mp, f->matrices(), &H);
    f->on_cycle_isr_z(pt, z0, H, T);
    while (f->background_slice()) {
    }
  }
  PathCheckResult r;
  r.scenario = s.source;
  r.model = s.filter.model;
  r.at = o.at;
  r.path_s = static_cast<double>(n) * T;
  r.relinearised_at_path_s = relin_at_s;
  r.epochs = f->diagnostics().epochs;
  r.entries = observability_entries(*f);
  r.poorly_observable = poorly_observable_names(r.entries);
  r.weakest = weakest_directions(*f, o.directions, o.components);
  return r;
}

nlohmann::json path_check_json(const PathCheckResult& r) {
  nlohmann::json j;
  j["schema"] = "rins-path-check/1";
  j["scenario"] = r.scenario;
  j["model"] = r.model;
  j["linearised_at"] = r.at;
  j["relinearised_at_path_s"] =
      r.relinearised_at_path_s >= 0.0 ? nlohmann::json(r.relinearised_at_path_s) : nlohmann::json();
  j["path_s"] = r.path_s;
  j["epochs"] = r.epochs;
  j["poor_ratio"] = kPoorObservabilityRatio;
  nlohmann::json p = nlohmann::json::object(), d = nlohmann::json::object();
  for (const ObservabilityEntry& e : r.entries) {
    nlohmann::json x = {{"prior_sigma", e.prior_sigma}, {"sigma", e.sigma},     {"ratio", e.ratio()},
                        {"unit", e.unit},               {"estimated", e.estimated}, {"checked", e.checked},
                        {"poorly_observable", e.poorly_observable}};
    (e.name.rfind("lever.total.", 0) == 0 ? d : p)[e.name] = x;
  }
  j["parameters"] = p;
  j["derived"] = d;
  nlohmann::json w = nlohmann::json::array();
  for (const WeakDirection& x : r.weakest) {
    nlohmann::json c = nlohmann::json::array();
    for (const auto& pc : x.components) c.push_back({{"name", pc.first}, {"weight", pc.second}});
    w.push_back({{"sigma_ratio", x.sigma_ratio}, {"components", c}});
  }
  j["weakest_directions"] = w;
  j["poorly_observable"] = r.poorly_observable;
  j["warnings"] = nlohmann::json::array();
  if (!r.poorly_observable.empty()) j["warnings"].push_back(poorly_observable_warning(r.poorly_observable));
  return j;
}

}  // namespace rins::emu
