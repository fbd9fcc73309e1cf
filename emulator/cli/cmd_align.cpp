// rins-emu align: the firmware's coarse + fine alignment only ([timeline] coarse + fine seconds) on the
// emulated board from a scenario (or a recording), or from an increment log (--imu-csv), through the
// emulation harness. Prints roll, pitch, heading with 1-sigma (the fine alignment's phi covariance)
// and, when the truth is known (synthesized frames), the errors; --json for the same as JSON.
#include <cmath>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "app/link_service.h"
#include "commands.h"
#include "common/units.h"
#include "emu/harness.h"
#include "nav/attitude.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct AlignArgs {
  std::string scenario, imu_csv, recording;
  std::uint64_t seed = 0;
  bool have_seed = false;
  bool json = false;
};

// Captures the fine alignment when it ends (the first cycle in another mode).
struct Capture : HarnessObserver {
  explicit Capture(const Harness& h) : h_(h) {}
  void on_step() override {
    const app::CycleProcessor& p = h_.processor();
    if (done || p.mode() == app::Mode::kFineAlign || !p.fine_alignment().started()) return;
    const nav::FineAlignment& f = p.fine_alignment();
    q = f.q_b_n();
    P = f.attitude_covariance();
    t_s = f.time_s();
    coarse_failures = p.counters().coarse_failures;
    if (const TruthModel* tm = h_.truth()) {
      truth = true;
      q_true = Quat(tm->C_b_n(t_s));
    }
    done = true;
  }
  const Harness& h_;
  bool done = false, truth = false;
  Quat q = Quat::Identity(), q_true = Quat::Identity();
  Mat3 P = Mat3::Zero();
  double t_s = 0.0;
  std::uint32_t coarse_failures = 0;
};

double wrap_pi(double a) { return std::remainder(a, 2.0 * units::kPi); }

void run(const AlignArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  HarnessOptions o;
  o.seed = a.have_seed ? a.seed : s.seed;
  o.imu_csv = a.imu_csv;
  o.recording = a.recording;
  o.passes = 1;
  o.selfcal = false;
  o.convergence = false;
  // One navigation cycle after the end of fine alignment.
  o.duration_s = s.timeline.coarse_alignment_s + s.timeline.fine_alignment_s + 2.0 / s.board.nav_rate_hz;
  Harness h(s, o);
  Capture cap(h);
  try {
    h.run(&cap);
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  }
  if (!cap.done)
    throw cli::InputError(s.source + ": the input ended before the end of fine alignment at " +
                          std::to_string(s.timeline.coarse_alignment_s + s.timeline.fine_alignment_s) + " s");
  const app::AttitudeSigma r = app::attitude_sigma(cap.q, cap.P);
  const double d = units::kDeg_rad, as = units::kArcsec_rad;
  nlohmann::json j;
  j["schema"] = "rins-align/1";
  j["scenario"] = s.source;
  j["input"] = !a.imu_csv.empty() ? "imu-csv" : (!a.recording.empty() ? "recording" : "frames");
  j["seed"] = o.seed;
  j["t_s"] = cap.t_s;
  j["coarse_alignment_s"] = s.timeline.coarse_alignment_s;
  j["fine_alignment_s"] = s.timeline.fine_alignment_s;
  j["coarse_failures"] = cap.coarse_failures;
  j["options"] = {{"coarse_method", s.alignment.coarse_method},
                  {"zero_velocity_sigma_mps", s.alignment.zero_velocity_sigma_mps},
                  {"gyro_bias_sigma_dph", s.alignment.gyro_bias_sigma_dph},
                  {"accel_bias_sigma_ug", s.alignment.accel_bias_sigma_ug},
                  {"gyro_arw_dpsh", s.noise.gyro_arw_dpsh},
                  {"accel_vrw_ugpsHz", s.noise.accel_vrw_ugpsHz}};
  const char* names[3] = {"roll", "pitch", "heading"};
  const double val[3] = {r.roll_rad, r.pitch_rad, r.heading_rad};
  const double sig[3] = {r.roll_sigma_rad, r.pitch_sigma_rad, r.heading_sigma_rad};
  double err[3] = {0, 0, 0};
  if (cap.truth) {
    const app::AttitudeSigma t = app::attitude_sigma(cap.q_true, Mat3::Zero());
    const double tv[3] = {t.roll_rad, t.pitch_rad, t.heading_rad};
    for (int k = 0; k < 3; ++k) err[k] = wrap_pi(val[k] - tv[k]);
    const Vec3 phi = nav::attitude_error_phi(cap.q, cap.q_true);
    j["phi_enu_arcsec"] = {phi.x() / as, phi.y() / as, phi.z() / as};
  }
  for (int k = 0; k < 3; ++k) {
    nlohmann::json e = {{"value_deg", val[k] / d}, {"sigma_deg", sig[k] / d}, {"sigma_arcsec", sig[k] / as}};
    if (cap.truth) {
      e["error_deg"] = err[k] / d;
      e["error_arcsec"] = err[k] / as;
    }
    j[names[k]] = e;
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("align: %s coarse %.1f s + fine %.1f s (%s), end at t = %.3f s\n", s.alignment.coarse_method.c_str(),
              s.timeline.coarse_alignment_s, s.timeline.fine_alignment_s, j["input"].get<std::string>().c_str(), cap.t_s);
  for (int k = 0; k < 3; ++k) {
    std::printf("  %-7s %12.6f deg  sigma %.6f deg (%.2f arcsec)", names[k], val[k] / d, sig[k] / d, sig[k] / as);
    if (cap.truth) std::printf("  error %+.6f deg (%+.2f arcsec)", err[k] / d, err[k] / as);
    std::printf("\n");
  }
}

void setup(CLI::App& sub) {
  static AlignArgs args;  // one per process, outlives the app
  AlignArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--imu-csv", a->imu_csv, "align on an IMU increment log (docs/interfaces.md section 5)");
  sub.add_option("--recording", a->recording, "replay this recording instead of synthesizing frames");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.add_flag("--json", a->json, "print the result as JSON (schema rins-align/1)");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("align", "Coarse + fine alignment only: roll, pitch, heading with sigmas", &setup);

}  // namespace
