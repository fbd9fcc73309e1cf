#include "emu/harness.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "app/param_store.h"
#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/increment_log.h"
#include "emu/recording.h"
#include "emu/synthesis_pipeline.h"
#include "io/front_end.h"

namespace rins::emu {

hal_emu::EmuFlash make_board_flash() {
  const hal_emu::BoardConfig bc;
  return hal_emu::EmuFlash(bc.flash_sector_size, bc.flash_sectors, bc.flash_page);
}

namespace {

// The firmware's configuration for a scenario: front end from the board (or the recording's header),
// site, timeline, the rotation path as stage commands, the prior.
app::FirmwareConfig make_firmware_config(const Scenario& s, double fog_lsb, double piga_lsb, int bits,
                                         double fog_delay_s, double rate_hz) {
  app::FirmwareConfig c;
  const double frame_rate_hz = s.board.frame_rate_hz;
  c.front_end.piga_counter_bits = bits;
  c.front_end.fog_lsb_rad = fog_lsb;
  for (double& l : c.front_end.piga_lsb_mps) l = piga_lsb;
  c.front_end.fog_delay_samples = static_cast<int>(std::lround(fog_delay_s * frame_rate_hz));
  // Plausibility bounds from the sensor ranges: PIGA pulses per sample (capped to half the counter
  // range), FOG counts per sample, encoder step per sample (a reading may be one encoder period old).
  const double ts = 1.0 / frame_rate_hz;
  const double max_p = s.board.piga_range_g * units::kG0_mps2 * ts / piga_lsb;
  const double half = std::ldexp(1.0, bits - 1) - 1.0;
  c.front_end.max_pulses_per_sample = static_cast<std::int32_t>(std::min(max_p, half));
  const double max_fog = s.board.fog_range_dps * units::kDeg_rad * ts / fog_lsb;
  c.front_end.max_fog_counts_per_sample = static_cast<std::int32_t>(std::min(max_fog, 2147483647.0));
  const double step_rev = s.board.gimbal_rate_range_dps / 360.0 * (ts + 1.0 / s.board.encoder_rate_hz);
  c.front_end.max_encoder_step = static_cast<std::uint32_t>(std::min(step_rev * 4294967296.0, 4294967295.0));
  // Stuck FOG: the FOG's angle random walk (sigma counts per sample) moves the quantizer's carried
  // remainder out of one count within L samples with a probability of 1 - exp(-pi^2 sigma^2 L / 2);
  // L = 60 / sigma^2 leaves e^-296 (at least 100 ms). Below 0.01 counts per sample: no detection.
  const double arw_rad_rts = s.noise.gyro_arw_dpsh * units::kDpsh_radps;  // rad/sqrt(s)
  const double sigma_counts = arw_rad_rts * std::sqrt(ts) / fog_lsb;
  c.front_end.fog_stuck_samples =
      sigma_counts >= 0.01 ? static_cast<std::int32_t>(std::max(400.0, std::ceil(60.0 / (sigma_counts * sigma_counts)))) : 0;
  c.lat_rad = s.site.lat_deg * units::kDeg_rad;
  c.lon_rad = s.site.lon_deg * units::kDeg_rad;
  c.h_m = s.site.height_m;
  c.strapdown.h_ref_m = s.site.height_m;
  c.coarse_s = s.timeline.coarse_alignment_s;
  c.fine_s = s.timeline.fine_alignment_s;
  // [alignment]; the fine alignment's white noise is the sensors' ([noise]).
  c.coarse.method = s.alignment.coarse_method == "analytic" ? nav::CoarseMethod::kAnalytic : nav::CoarseMethod::kInertial;
  c.fine.zero_velocity_sigma_mps = s.alignment.zero_velocity_sigma_mps;
  c.fine.gyro_bias_sigma_radps = s.alignment.gyro_bias_sigma_dph * units::kDph_radps;
  c.fine.accel_bias_sigma_mps2 = s.alignment.accel_bias_sigma_ug * units::kUg_mps2;
  c.fine.gyro_arw_rad_per_sqrt_s = std::max(1e-12, s.noise.gyro_arw_dpsh * units::kDpsh_radps);
  c.fine.accel_vrw_mps_per_sqrt_s = std::max(1e-12, s.noise.accel_vrw_ugpsHz * units::kUgpsHz_mps2);
  c.prior = s.prior;
  c.use_store = true;
  const std::size_t n = std::min<std::size_t>(s.path.stages.size(), app::kMaxStages);
  c.path.n_stages = static_cast<int>(n);
  for (std::size_t i = 0; i < n; ++i) {
    c.path.stages[i].axis = s.path.stages[i].axis == GimbalAxis::kOuter ? hal::motion::AxisId::kOuter
                                                                         : hal::motion::AxisId::kInner;
    c.path.stages[i].angle_rad = s.path.stages[i].angle_rad;
    c.path.stages[i].t_start_s = s.path.initial_static_s + s.path.stage_period_s * static_cast<double>(i);
  }
  c.path.rate_radps = s.path.rate_dps * units::kDeg_rad;
  c.path.accel_radps2 = s.path.accel_dps2 * units::kDeg_rad;
  c.path.duration_s = s.path_duration_s();
  const double cyc = s.board.nav_rate_hz / (rate_hz > 0.0 ? rate_hz : 1.0);
  c.output_decimation = static_cast<std::uint32_t>(std::max(1.0, std::round(cyc)));
  return c;
}

// The firmware's motion commands turn the emulated gimbal (TruthModel in kCommands mode): the
// generator's truth, or the pipeline's (SynthesisPipeline::command_move).
class TruthSink final : public hal_emu::MotionSink {
 public:
  explicit TruthSink(TruthModel& t) : t_(&t) {}
  explicit TruthSink(SynthesisPipeline& p) : p_(&p) {}
  double command_move(hal::motion::AxisId axis, double angle_rad, double rate_radps, double t_start_s) override {
    const GimbalAxis ax = axis == hal::motion::AxisId::kOuter ? GimbalAxis::kOuter : GimbalAxis::kInner;
    try {
      return t_ != nullptr ? t_->command_move(ax, angle_rad, rate_radps, t_start_s)
                           : p_->command_move(ax, angle_rad, rate_radps, t_start_s);
    } catch (const std::exception&) {
      ++refused;
      return -1.0;
    }
  }
  int refused = 0;

 private:
  TruthModel* t_ = nullptr;
  SynthesisPipeline* p_ = nullptr;
};

}  // namespace

app::SelfCalConfig make_selfcal_config(const Scenario& s, double data_arw, double data_vrw) {
  const FilterOptions& o = s.filter;
  app::SelfCalConfig c;
  const double arw = (o.gyro_arw_dpsh > 0.0 ? o.gyro_arw_dpsh : (data_arw >= 0.0 ? data_arw : s.noise.gyro_arw_dpsh)) *
                     units::kDpsh_radps;
  const double vrw =
      (o.accel_vrw_ugpsHz > 0.0 ? o.accel_vrw_ugpsHz : (data_vrw >= 0.0 ? data_vrw : s.noise.accel_vrw_ugpsHz)) *
      units::kUgpsHz_mps2;
  c.filter = calib::default_calib_config(arw, vrw, s.noise.gyro_bias_instability_dph * units::kDph_radps,
                                         s.noise.accel_bias_instability_ug * units::kUg_mps2);
  c.filter.model = o.model == "traditional"  ? calib::CalibModel::kTraditional
                   : o.model == "paper-size" ? calib::CalibModel::kPaperSize
                                             : calib::CalibModel::kPaper;
  c.filter.reference_attitude_tau_s = o.reference_attitude_tau_s;
  c.filter.feedback_sigma_ratio = o.feedback_sigma_ratio;
  c.filter.use_velocity_measurement = o.velocity_rows;
  // Velocity rows: the PIGA pulse quantisation, lsb / sqrt(12) per axis, floored at 1e-6 m/s.
  c.filter.vel_meas_sigma_mps = std::max(1e-6, s.board.piga_lsb_mps / std::sqrt(12.0));
  c.filter.lever_split_unobservable = o.lever_split_unobservable;
  c.filter.midpoint_linearisation = o.midpoint_linearisation;
  c.filter.cycles_per_step = o.cycles_per_step;
  c.filter.size_prior_sigma_m = o.size_prior_sigma_mm * units::kMm_m;
  c.relinearise_after_s = o.relinearise_fraction * s.path_duration_s();
  c.force_reference_attitude = o.reference_attitude == "always";
  c.lat_rad = s.site.lat_deg * units::kDeg_rad;
  c.lon_rad = s.site.lon_deg * units::kDeg_rad;
  c.h_m = s.site.height_m;
  return c;
}

// ---- board input: frames through the emulated board ---------------------------------------------
struct Harness::BoardBoot {
  std::unique_ptr<hal_emu::EmuBoard> board;
  std::unique_ptr<FrameGenerator> gen;        // synthesized frames in place, or
  std::unique_ptr<SynthesisPipeline> pipe;    // on the synthesis thread
  std::unique_ptr<RecordingReader> rec;
  std::unique_ptr<hal_emu::FrameSource> src;
  std::unique_ptr<TruthSink> sink;
  std::unique_ptr<app::SelfCalibration> plugin;
  std::unique_ptr<app::Firmware> fw;
  std::unique_ptr<app::LinkService> link;
  bool done = false;
};

// ---- increment-log input: the cycle processor without EMIF and front end -------------------------
struct Harness::LogBoot {
  std::ifstream in;
  std::string path;
  long lineno = 0, rows = 0;
  double dt = 0.0, t0 = 0.0, t_prev = 0.0;
  int n_per_cycle = 1;
  struct Row {
    double t;
    Vec3 a, b;
  };
  Row head[2];       // the two rows read for the rate, handed out first
  int head_used = 2;
  app::CycleProcessor proc;
  std::unique_ptr<app::SelfCalibration> plugin;
  hal_emu::EmuFlash flash = make_board_flash();
  std::unique_ptr<app::ParamStore> store;
  bool path_started = false, done = false;
  // The cycle to process and the one after it (read ahead: the end of the data ends the path).
  struct Cycle {
    Vec3 dth[app::IncrementCycle::kMaxSamples], dv[app::IncrementCycle::kMaxSamples];
    double t_last = 0.0;
  };
  Cycle cur, ahead;
  bool have_ahead = false;
  bool fill(Cycle* c) {
    for (int k = 0; k < n_per_cycle; ++k)
      if (!next(&c->t_last, &c->dth[k], &c->dv[k])) return false;  // a partial last cycle is dropped
    return true;
  }

  [[noreturn]] void bad(const std::string& what) const {
    throw HarnessInputError(path + ":" + std::to_string(lineno) + ": " + what);
  }
  // Next data row (t, dtheta, dv); false at the end of the file.
  bool row(double* t, Vec3* a, Vec3* b) {
    std::string line;
    while (std::getline(in, line)) {
      ++lineno;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      if (std::isalpha(static_cast<unsigned char>(line[0])) || line[0] == '#') {
        if (rows == 0) continue;
        bad("header line after data");
      }
      double v[7];
      int nf = 0;
      const char* p = line.c_str();
      const char* const line_end = p + line.size();
      while (nf < 8) {
        while (*p == ' ' || *p == '\t') ++p;
        if (*p == '+' && p + 1 < line_end && p[1] != '-') ++p;  // from_chars takes no '+'
        double x = 0.0;
        const std::from_chars_result r = std::from_chars(p, line_end, x);
        if (r.ec == std::errc::result_out_of_range) bad("number out of the range of a double");
        if (r.ec != std::errc() || r.ptr == p) break;  // not a number
        if (nf < 7) v[nf] = x;
        ++nf;
        p = r.ptr;
        while (*p == ' ' || *p == '\t') ++p;
        if (*p == ',') ++p;
        else break;
      }
      while (*p == ' ' || *p == '\t') ++p;
      if (nf != 7 || *p != '\0')
        bad("expected 7 numeric columns t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps");
      for (double x : v)
        if (!std::isfinite(x)) bad("non-finite value");
      *t = v[0];
      *a = Vec3(v[1], v[2], v[3]);
      *b = Vec3(v[4], v[5], v[6]);
      if (a->cwiseAbs().maxCoeff() > 1.0 || b->cwiseAbs().maxCoeff() > 100.0)
        bad("increment out of range (|dtheta| > 1 rad or |dv| > 100 m/s per row)");
      ++rows;
      return true;
    }
    return false;
  }
  // Next row of the log in order, the rate checked against the previous one.
  bool next(double* t, Vec3* a, Vec3* b) {
    if (head_used < 2) {
      *t = head[head_used].t;
      *a = head[head_used].a;
      *b = head[head_used].b;
      ++head_used;
      t_prev = *t;
      return true;
    }
    if (!row(t, a, b)) return false;
    const double d = *t - t_prev;
    if (std::fabs(d - dt) > 0.01 * dt)
      bad("time step " + std::to_string(d) + " s differs from the rate's " + std::to_string(dt) +
          " s (rate must be constant, no gaps)");
    t_prev = *t;
    return true;
  }
};

Harness::Harness(const Scenario& s, const HarnessOptions& o) : s_(s), opt_(o) {
  if (o.passes < 0 || o.passes > 5) throw HarnessInputError("passes: must be 1..5 or auto");
  if (!(o.duration_s >= 0.0) || !std::isfinite(o.duration_s)) throw HarnessInputError("duration: must be >= 0 s");
  if (!o.recording.empty() && !o.imu_csv.empty()) throw HarnessInputError("a recording and an increment log: choose one");
  if (o.imu_csv.empty() && (std::fabs(s.board.frame_rate_hz / s.board.nav_rate_hz - io::kSamplesPerCycle) > 1e-9 ||
                            s.board.frame_rate_hz != 4000.0))
    throw HarnessInputError(s.source + ": [board] the firmware runs 4000 Hz frames and 200 Hz cycles");
  if (o.endless && !o.imu_csv.empty()) throw HarnessInputError("an increment log has an end: no endless boot");
  flash_ = o.flash;
  if (!flash_.empty() && flash_.size() != make_board_flash().raw().size())
    throw HarnessInputError("flash image: size " + std::to_string(flash_.size()) + " is not the board's " +
                            std::to_string(make_board_flash().raw().size()) + " bytes");
  fw_cfg_ = make_firmware_config(s, s.board.fog_lsb_rad, s.board.piga_lsb_mps, s.board.piga_counter_bits,
                                 s.board.fog_delay_s, o.rate_hz);
  sc_cfg_ = make_selfcal_config(s);
  gyro_noise_.value = s.filter.gyro_arw_dpsh > 0.0 ? s.filter.gyro_arw_dpsh : s.noise.gyro_arw_dpsh;
  accel_noise_.value = s.filter.accel_vrw_ugpsHz > 0.0 ? s.filter.accel_vrw_ugpsHz : s.noise.accel_vrw_ugpsHz;
  duration_s_ = o.duration_s > 0.0 ? o.duration_s : default_boot_duration_s(s, o.selfcal);
  if (o.imu_csv.empty() && s.path.has_body_stages())
    throw HarnessInputError(s.source + ": [path] stages about body axes (x, y, z: a three-axis turntable) drive no "
                            "gimbal the firmware commands: export them as an increment log (rins-emu export "
                            "--increments --scenario ...) and calibrate it with --imu-csv");
  if (!o.imu_csv.empty()) probe_log();
  if (!o.recording.empty()) {  // the header's rates; by default a recording runs to its end
    try {
      const RecordingReader probe(o.recording);
      const rec::FileHeader& h = probe.header();
      if (h.frame_rate_hz != 4000u || h.nav_rate_hz != 200u)
        throw HarnessInputError(o.recording + ": offset 0: header frame_rate_hz " + std::to_string(h.frame_rate_hz) +
                                ", nav_rate_hz " + std::to_string(h.nav_rate_hz) +
                                ": the firmware runs 4000 Hz frames and 200 Hz cycles");
      if (o.duration_s <= 0.0) duration_s_ = static_cast<double>(probe.frames_in_file()) / h.frame_rate_hz;
    } catch (const RecordingError& e) {
      throw HarnessInputError(o.recording + ": " + e.what() + " (offset " + std::to_string(e.offset()) + ")");
    }
    if (!(duration_s_ > 0.0)) throw HarnessInputError(o.recording + ": no frames");
  }
  if (o.duration_s == 0.0 && o.recording.empty() && !(s.total_duration_s() > 0.0))
    throw HarnessInputError(s.source + ": zero-length scenario (no alignment, no path): nothing to run");
  if (!(duration_s_ >= kMinRunDurationS) || duration_s_ > kMaxRunDurationS) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "duration %g s: must be %g .. %g s", duration_s_, kMinRunDurationS, kMaxRunDurationS);
    throw HarnessInputError(msg);
  }
}

// An increment log before its first boot: the rate (50 .. 4000 Hz), the end of the data against the
// scenario's [timeline] and [path] (when given), and the white noise of its static part (the
// alignment interval) unless [filter] sets it.
void Harness::probe_log() {
  LogBoot L;
  L.path = opt_.imu_csv;
  L.in.open(opt_.imu_csv);
  if (!L.in) throw HarnessInputError(opt_.imu_csv + ": cannot open");
  double t = 0.0;
  Vec3 a, b;
  if (!L.row(&L.head[0].t, &L.head[0].a, &L.head[0].b) || !L.row(&L.head[1].t, &L.head[1].a, &L.head[1].b))
    throw HarnessInputError(opt_.imu_csv + ": fewer than two data rows");
  L.dt = L.head[1].t - L.head[0].t;
  const double rate = L.dt > 0.0 ? 1.0 / L.dt : 0.0;
  if (!(rate >= kMinLogRateHz * 0.99 && rate <= kMaxLogRateHz * 1.01)) {
    char m[200];
    std::snprintf(m, sizeof m, "sample interval %g s (%g Hz) between the first two rows: the rate must be %g .. %g Hz",
                  L.dt, rate, kMinLogRateHz, kMaxLogRateHz);
    L.bad(m);
  }
  const double t0 = L.head[0].t - L.dt;
  const double static_end = s_.path_start_s();  // coarse + fine alignment: the base is still
  const bool want_g = !(s_.filter.gyro_arw_dpsh > 0.0), want_a = !(s_.filter.accel_vrw_ugpsHz > 0.0);
  std::vector<double> g[3], f[3];
  double t_last = L.head[1].t;
  L.head_used = 0;
  while (L.next(&t, &a, &b)) {
    t_last = t;
    if (t - t0 > static_end + 1e-9) break;
    for (int i = 0; i < 3; ++i) {
      g[i].push_back(a[i]);
      f[i].push_back(b[i]);
    }
  }
  // The end of the data: the last row of the file (read from its tail).
  {
    std::ifstream in(opt_.imu_csv, std::ios::binary);
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    const std::streamoff back = std::min<std::streamoff>(size, 4096);
    in.seekg(size - back);
    std::string tail(static_cast<std::size_t>(back), '\0');
    in.read(&tail[0], back);
    std::size_t e = tail.find_last_not_of(" \t\r\n");
    if (e != std::string::npos) {
      const std::size_t bgn = tail.find_last_of('\n', e);
      const std::string line = tail.substr(bgn == std::string::npos ? 0 : bgn + 1, e + 1 - (bgn == std::string::npos ? 0 : bgn + 1));
      char* end = nullptr;
      const double tl = std::strtod(line.c_str(), &end);
      if (end != line.c_str() && std::isfinite(tl) && tl > t_last) t_last = tl;
    }
  }
  log_end_s_ = t_last - t0;
  char m[400];
  if (log_end_s_ <= static_end) {
    std::snprintf(m, sizeof m,
                  "%s: the log ends at t = %.3f s, before the end of fine alignment at %.3f s ([timeline] "
                  "coarse_alignment_s + fine_alignment_s: shorten them, or give a longer log)",
                  opt_.imu_csv.c_str(), log_end_s_, static_end);
    throw HarnessInputError(m);
  }
  if (s_.path.given && opt_.duration_s <= 0.0) {
    const double need = s_.total_duration_s();
    if (log_end_s_ < need - 0.5 * L.dt) {
      std::snprintf(m, sizeof m,
                    "%s: the log ends at t = %.3f s but [path] needs %.3f s (alignment %.3f s + initial_static_s + "
                    "%zu stages x stage_period_s): shorten [path] or drop it to calibrate to the log's end",
                    opt_.imu_csv.c_str(), log_end_s_, need, static_end, s_.path.stages.size());
      throw HarnessInputError(m);
    }
    log_stop_s_ = need;  // the rotation path closes at the end of [path]
  }
  if (opt_.duration_s > 0.0) log_stop_s_ = opt_.duration_s;
  // White noise of the static stretch.
  const std::size_t n = g[0].size();
  const double static_s = static_cast<double>(n) * L.dt;
  if (allan_cluster_sizes(L.dt, n).size() < 3) return;  // too short to fit: the scenario's levels
  double data_arw = -1.0, data_vrw = -1.0;
  const auto fit = [&](std::vector<double>* v, NoiseLevel* out, double unit, double q_unit, double floor) {
    double ss = 0.0;
    for (int i = 0; i < 3; ++i) {
      const WhiteNoiseFit w = fit_white_noise(v[i], L.dt);
      out->axes[i] = w.white / unit;
      out->quantisation[i] = w.quantisation / q_unit;
      out->tau_min_s = w.tau_min_s;
      out->tau_max_s = w.tau_max_s;
      ss += out->axes[i] * out->axes[i];
    }
    out->source = "data";
    out->floor = floor;
    out->static_s = static_s;
    out->value = std::max(floor, std::sqrt(ss / 3.0));
    return out->value;
  };
  if (want_g) data_arw = fit(g, &gyro_noise_, units::kDpsh_radps, units::kArcsec_rad, kLogArwFloor_dpsh);
  if (want_a) data_vrw = fit(f, &accel_noise_, units::kUgpsHz_mps2, 1.0, kLogVrwFloor_ugpsHz);
  sc_cfg_ = make_selfcal_config(s_, data_arw, data_vrw);
}

double default_boot_duration_s(const Scenario& s, bool selfcal) {
  return s.total_duration_s() + (!s.path.stages.empty() && selfcal ? 1.0 : 0.0);
}

Harness::~Harness() = default;

// One line naming every count that shows damaged input (recording damage, reader faults, missing
// frames, front-end plausibility), or "" for clean input.
std::string input_damage_summary(const app::Firmware& fw, std::size_t recording_damage) {
  const io::ReaderCounters& r = fw.reader().counters();
  const io::FrontEndCounters& e = fw.front_end().counters();
  std::string out;
  const auto add = [&out](const char* name, unsigned long long n) {
    if (n == 0u) return;
    out += (out.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(n);
  };
  add("damaged recording ranges", recording_damage);
  for (int k = 0; k < io::kReaderFaultKinds; ++k) add(io::reader_fault_name(k), r.fault[k].count);
  add("missing frames", r.missing);
  add("fog_invalid_samples", e.fog_invalid_samples);
  add("fog_implausible_samples", e.fog_implausible_samples);
  add("fog_stuck_samples", e.fog_stuck_samples);
  add("encoder_implausible_samples", e.encoder_implausible_samples);
  add("piga_overrange_samples", e.piga_overrange_samples);
  add("pulse_ambiguous", e.pulse_ambiguous);
  add("counter_upper_bits", e.counter_upper_bits);
  if (out.empty()) return out;
  return out + "; " + std::to_string(fw.counters().invalid_cycles) + " of " + std::to_string(fw.counters().cycles) +
         " cycles invalid";
}

std::size_t Harness::recording_damage_count() const {
  return bb_ && bb_->rec ? bb_->rec->damage().size() : 0u;
}

app::Firmware* Harness::firmware() { return bb_ ? bb_->fw.get() : nullptr; }
hal_emu::EmuBoard* Harness::board() { return bb_ ? bb_->board.get() : nullptr; }
app::LinkService* Harness::link() { return bb_ ? bb_->link.get() : nullptr; }
const app::CycleProcessor& Harness::processor() const { return bb_ ? bb_->fw->processor() : lb_->proc; }
const app::SelfCalibration* Harness::selfcal() const {
  return bb_ ? bb_->plugin.get() : (lb_ ? lb_->plugin.get() : nullptr);
}
const TruthModel* Harness::truth() const {
  if (!bb_) return nullptr;
  if (bb_->gen) return &bb_->gen->truth();
  return bb_->pipe ? &bb_->pipe->truth() : nullptr;
}

void Harness::boot() {
  if (bb_ || lb_) end_boot();
  ++boots_;
  fl_g_.setZero();
  fl_a_.setZero();
  fl_n_ = 0;
  next_conv_t_ = -1.0;
  conv_.clear();
  const bool selfcal = opt_.selfcal && (!s_.path.stages.empty() || !opt_.imu_csv.empty());
  if (!opt_.imu_csv.empty()) {
    lb_ = std::make_unique<LogBoot>();
    LogBoot& L = *lb_;
    L.path = opt_.imu_csv;
    L.in.open(opt_.imu_csv);
    if (!L.in) throw HarnessInputError(opt_.imu_csv + ": cannot open");
    if (!flash_.empty()) L.flash.load_image(flash_);
    L.store = std::make_unique<app::ParamStore>(L.flash);
    // The rate from the first two rows.
    if (!L.row(&L.head[0].t, &L.head[0].a, &L.head[0].b) || !L.row(&L.head[1].t, &L.head[1].a, &L.head[1].b))
      throw HarnessInputError(opt_.imu_csv + ": fewer than two data rows");
    L.head_used = 0;
    L.dt = L.head[1].t - L.head[0].t;
    if (!(L.dt > 1e-6) || L.dt > 0.1)
      L.bad("sample interval " + std::to_string(L.dt) + " s not in (1e-6, 0.1]");
    const double rate = 1.0 / L.dt;
    L.n_per_cycle = rate >= 200.0 ? static_cast<int>(std::lround(rate / 200.0)) : 1;
    L.n_per_cycle = std::min(L.n_per_cycle, app::IncrementCycle::kMaxSamples);
    L.t0 = L.head[0].t - L.dt;  // start of the first interval = cycle time 0
    app::SelfCalConfig sc = sc_cfg_;
    // The epoch keeps its length in time: cycles_per_step counts 5 ms cycles.
    const double Tc = L.n_per_cycle * L.dt;
    sc.filter.cycles_per_step = std::max(1, static_cast<int>(std::lround(sc_cfg_.filter.cycles_per_step * 0.005 / Tc)));
    sc.encoders = false;
    // The path of a log runs to its stop (the end of [path] or --duration) or to the end of the data.
    sc.relinearise_after_s =
        s_.filter.relinearise_fraction * ((log_stop_s_ > 0.0 ? log_stop_s_ : log_end_s_) - s_.path_start_s());
    app::ProcessorConfig pc = app::processor_config(fw_cfg_);
    pc.rotation_path = true;  // the data after fine alignment are the path; their end closes it
    pc.output_decimation = static_cast<std::uint32_t>(std::max(1.0, std::round(1.0 / (opt_.rate_hz * Tc))));
    if (selfcal) {
      L.plugin = std::make_unique<app::SelfCalibration>();
      L.plugin->configure(sc);
    }
    L.proc.configure(pc, L.plugin.get());
    ImuParams p = fw_cfg_.prior;
    app::StoredParams sp;
    const bool loaded = L.store->load(&sp) == app::StoreStatus::kOk;
    if (loaded) p = sp.params;
    boot_from_store_ = loaded;
    L.proc.start(p, loaded, loaded ? sp.meta.run_count : 0u);
    L.have_ahead = L.fill(&L.ahead);
    return;
  }
  bb_ = std::make_unique<BoardBoot>();
  BoardBoot& B = *bb_;
  hal_emu::BoardConfig bc;
  bc.fifo_depth = opt_.fifo_depth;
  bc.motion.accel_radps2 = s_.path.accel_dps2 * units::kDeg_rad;
  B.board = std::make_unique<hal_emu::EmuBoard>(bc);
  B.board->fpga().faults() = opt_.faults;
  app::FirmwareConfig cfg = fw_cfg_;
  if (!opt_.recording.empty()) {
    try {
      B.rec = std::make_unique<RecordingReader>(opt_.recording);
    } catch (const RecordingError& e) {
      throw HarnessInputError(e.what());  // names the file and the offset
    }
    const rec::FileHeader& h = B.rec->header();  // rates checked by the constructor
    cfg = make_firmware_config(s_, h.fog_lsb_rad, h.piga_lsb_mps, h.piga_counter_bits, h.fog_delay_s, opt_.rate_hz);
    io::FrontEnd probe;
    if (!probe.configure(cfg.front_end))
      throw HarnessInputError(opt_.recording + ": offset 0: header fields fog_delay_s " + std::to_string(h.fog_delay_s) +
                              " s / piga_counter_bits " + std::to_string(h.piga_counter_bits) +
                              ": outside the firmware front end's range (delay <= 32 samples)");
    B.src = std::make_unique<hal_emu::FrameSourceRef<RecordingReader>>(*B.rec);
  } else {
    GeneratorOptions go;
    go.motion = MotionSource::kCommands;
    go.duration_s = opt_.endless ? 1e9 : duration_s_ + 0.1;  // endless: ~30 years of board time
    go.fill_truth_state = false;
    if (opt_.synthesis_thread) {
      B.pipe = std::make_unique<SynthesisPipeline>(s_, opt_.seed, go);
      B.sink = std::make_unique<TruthSink>(*B.pipe);
    } else {
      B.gen = std::make_unique<FrameGenerator>(s_, opt_.seed, go);
      B.sink = std::make_unique<TruthSink>(B.gen->truth());
      B.src = std::make_unique<hal_emu::FrameSourceRef<FrameGenerator>>(*B.gen, true);  // intact frames
    }
    B.board->set_motion_sink(B.sink.get());
  }
  B.board->set_frame_source(B.pipe ? B.pipe.get() : B.src.get());
  if (!flash_.empty() && !B.board->flash().load_image(flash_))
    throw HarnessInputError("flash image: not the board's size");
  if (selfcal) {
    B.plugin = std::make_unique<app::SelfCalibration>();
    B.plugin->configure(sc_cfg_);
  }
  cfg.path_after_alignment = opt_.path_after_alignment;
  B.fw = std::make_unique<app::Firmware>(B.board->hal(), cfg, B.plugin.get());
  if (opt_.link) {
    B.link = std::make_unique<app::LinkService>(*B.fw, opt_.link_cfg);
    B.fw->attach_link(B.link.get());
  }
  if (!opt_.endless) B.board->stop_at(static_cast<std::uint64_t>(std::llround(duration_s_ * 1e9)));
  B.board->start();
  if (!B.fw->boot()) throw std::runtime_error("firmware boot failed: front-end configuration or FPGA probe");
  boot_from_store_ = B.fw->stored_params_loaded();
}

void Harness::sample(double t) {
  const TruthModel* tm = truth();
  if (tm != nullptr && t > s_.total_duration_s() - kBiasTruthWindow_s && t <= s_.total_duration_s()) {
    fl_g_ += bb_->gen ? bb_->gen->fog().flicker().value() : bb_->pipe->fog_flicker();
    fl_a_ += bb_->gen ? bb_->gen->piga().flicker().value() : bb_->pipe->piga_flicker();
    ++fl_n_;
  }
  const app::SelfCalibration* sc = selfcal();
  if (opt_.convergence && sc != nullptr && sc->active()) {
    if (next_conv_t_ < 0.0) next_conv_t_ = std::floor(sc->start_time_s()) + 1.0;
    if (t >= next_conv_t_ - 1e-9) {
      std::vector<double> row;
      row.reserve(1 + 2 * kNumImuParams + 6 + 2);
      row.push_back(next_conv_t_);
      const ImuParams est = sc->filter().estimate_total();
      for (int i = 0; i < kNumImuParams; ++i) {
        const double k = imu_param_info(i).si_per_unit;
        row.push_back(imu_param_si(est, i) / k);
        row.push_back(sc->filter().param_sigma(i) / k);
      }
      Vec3 lever_m, lever_sigma_m;
      sc->lever_sum(&lever_m, &lever_sigma_m);
      for (int i = 0; i < 3; ++i) {
        row.push_back(lever_m[i] / units::kMm_m);
        row.push_back(lever_sigma_m[i] / units::kMm_m);
      }
      row.push_back(static_cast<double>(boots_));
      row.push_back(next_conv_t_ - sc->start_time_s());
      conv_.push_back(std::move(row));
      next_conv_t_ += 1.0;
    }
  }
}

bool Harness::step() {
  if (bb_) {
    BoardBoot& B = *bb_;
    if (B.done) return false;
    if (!B.fw->step()) {
      B.done = true;
      return false;
    }
    sample(B.fw->time_s());
    return true;
  }
  if (!lb_) return false;
  LogBoot& L = *lb_;
  if (L.done) return false;
  if (!L.have_ahead) {  // end of the log
    L.done = true;
    return false;
  }
  std::swap(L.cur, L.ahead);
  L.have_ahead = L.fill(&L.ahead);
  app::IncrementCycle ic;
  ic.dtheta_rad = L.cur.dth;
  ic.dv_mps = L.cur.dv;
  ic.n = L.n_per_cycle;
  ic.dt_s = L.dt;
  ic.t_s = L.cur.t_last - L.t0;
  ic.flags = io::kCycleEncoderStale;  // an increment log carries no gimbal angles
  const bool last = !L.have_ahead || (log_stop_s_ > 0.0 && ic.t_s >= log_stop_s_ - 1e-9);
  app::PathStatus ps;
  ps.finished = L.path_started && last;  // the data (or --duration) end the rotation path
  L.proc.process(ic, ps);
  if (L.plugin) L.plugin->background_slice(fw_cfg_.background_budget_us);
  if (L.proc.take_path_start(nullptr)) L.path_started = true;
  ImuParams p;
  app::ParamMeta m;
  if (L.proc.take_save(&p, &m)) L.store->save(p, m);
  if (last) L.done = true;
  sample(ic.t_s);
  return !L.done;
}

void Harness::finish_boot_result() {
  const app::SelfCalibration* sc = selfcal();
  if (sc == nullptr) return;
  if (boots_ == 1) {
    first_calibrated_start_ = sc->counters().runs > 0 && sc->calibrated_start();
    first_start_set_ = !first_calibrated_start_ ? "nominal" : (boot_from_store_ ? "stored" : "prior");
  }
  if (reference_from_ == 0 && sc->counters().runs > 0 && sc->reference_attitude()) reference_from_ = boots_;
  if (!sc->finished()) return;
  ++completed_;
  RunResult r = selfcal_result(*sc, processor());
  if (const TruthModel* tm = truth()) {
    const double n = fl_n_ > 0 ? static_cast<double>(fl_n_) : 1.0;
    fill_truth(s_, *tm, sc->start_time_s(), fl_g_ / n, fl_a_ / n, &r);
  }
  r.passes = boots_;
  r.passes_requested = opt_.passes;
  r.calibrated_start = first_calibrated_start_;
  r.start_set = first_start_set_;
  r.reference_attitude_from_pass = reference_from_;
  r.input = !opt_.imu_csv.empty() ? "imu-csv" : (!opt_.recording.empty() ? "recording" : "frames");
  r.seed = opt_.seed;
  r.filter = s_.filter;
  r.gyro_noise = gyro_noise_;
  r.accel_noise = accel_noise_;
  r.scenario = s_.source;
  r.coarse_alignment_s = s_.timeline.coarse_alignment_s;
  r.fine_alignment_s = s_.timeline.fine_alignment_s;
  conv_done_.insert(conv_done_.end(), conv_.begin(), conv_.end());
  conv_.clear();
  r.convergence = conv_done_;
  result_ = std::move(r);
  have_result_ = true;
}

void Harness::end_boot() {
  if (!bb_ && !lb_) return;
  last_time_s_ = processor().time_s();
  finish_boot_result();
  if (bb_) {
    const std::string d = input_damage_summary(*bb_->fw, recording_damage_count());
    if (!d.empty()) damage_ = d;
    flash_ = bb_->board->flash().raw();
    bb_.reset();
  } else {
    flash_ = lb_->flash.raw();
    lb_.reset();
  }
}

int Harness::boots_planned() const {
  if (opt_.passes > 0) return opt_.passes;
  // auto: one more boot after a completed first self-calibration that began from nominal parameters
  return boots_ >= 1 && completed_ >= 1 && !first_calibrated_start_ ? 2 : 1;
}

void Harness::run(HarnessObserver* obs) {
  for (int k = 0; k < boots_planned(); ++k) {
    boot();
    if (obs) obs->on_boot(boots_);
    while (step()) {
      if (obs) {
        obs->on_step();
        app::NavRecord r;
        if (bb_) {
          while (bb_->fw->pop_output(&r)) obs->on_record(r);
        } else {
          while (lb_->proc.pop_output(&r)) obs->on_record(r);
        }
      }
    }
    if (obs) obs->on_boot_end(boots_);
    end_boot();
  }
}

void Harness::require_result() const {
  if (have_result_ && completed_ >= boots_planned()) return;
  const double need = s_.path_start_s();
  const double got = last_time_s_;
  if (!opt_.imu_csv.empty() && got <= need)
    throw HarnessInputError(opt_.imu_csv + ": input too short: data end at t = " + std::to_string(got) +
                            " s, before the end of fine alignment at " + std::to_string(need) +
                            " s ([timeline] coarse_alignment_s + fine_alignment_s: shorten them, or give a longer log)");
  if (!opt_.recording.empty() && got < s_.total_duration_s() + 0.5)
    throw std::runtime_error(opt_.recording + ": the recording ends at t = " + std::to_string(got) +
                             " s, before the rotation path closes at " + std::to_string(s_.total_duration_s()) +
                             " s: record at least " + std::to_string(default_boot_duration_s(s_, true)) +
                             " s (rins-emu generate's default length)");
  throw std::runtime_error("the self-calibration did not complete (" + std::to_string(completed_) + " of " +
                           std::to_string(boots_planned()) + " boots)");
}

RunResult run_calibration(const Scenario& s, const HarnessOptions& o) {
  Harness h(s, o);
  h.run();
  h.require_result();
  return h.result();
}

}  // namespace rins::emu
