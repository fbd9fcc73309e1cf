// rins-emu run: the navigation firmware (firmware/app) on the emulated board (hal/emu), fed by the
// emulator in-process (FrameGenerator, the gimbal driven by the firmware's motion commands through the
// emulated motion controller) or by a recording (the motion controller then only checks the recorded
// encoders against the commands). Writes DIR/nav.csv (navigation output at --rate-hz), DIR/counters.json
// (every counter of the loop, reader, front end, scheduler, board) and DIR/log.txt (mode changes,
// faults). docs/firmware.md. With a rotation path the firmware runs its self-calibration
// (app::SelfCalibration, the 43-state filter inside the 200 Hz loop; --no-selfcal: the path without
// it) and, when the path completes, DIR/calibration.json and DIR/truth.json in the format of
// `rins-emu calibrate` (interfaces.md section 4); the firmware stores the set in its parameter store.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/firmware.h"
#include "app/self_calibration.h"
#include "calibrate_runner.h"
#include "commands.h"
#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/recording.h"
#include "emu/scenario.h"
#include "hal_emu/emu_board.h"
#include "nav/attitude.h"

namespace {

using namespace rins;
using namespace rins::emu;
namespace fs = std::filesystem;

struct RunArgs {
  std::string scenario, recording, out, flash_file, inject;
  double duration_s = 0.0, rate_hz = 1.0;
  std::uint64_t seed = 0;
  bool have_seed = false, quiet = false, no_selfcal = false;
  int fifo_depth = 64;
};

// --inject SPEC: board faults keyed by time, comma-separated KIND@T_S[+N] (N consecutive frames from
// the frame at T_S seconds, default 1): drop (the frame never reaches the FIFO), corrupt (check word
// wrong), torn (first EMIF read torn), repeat, fog-invalid (FOG status bit cleared), stale-encoder
// (encoders frozen, ages growing, the FPGA's stale flag). E.g. "drop@1000+3,stale-encoder@1500+800".
void apply_injection(const std::string& spec, double frame_rate_hz, hal_emu::FrameFaults* f) {
  std::size_t pos = 0;
  while (pos < spec.size()) {
    std::size_t end = spec.find(',', pos);
    if (end == std::string::npos) end = spec.size();
    const std::string item = spec.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) continue;
    const std::size_t at = item.find('@');
    const auto bad = [&](const std::string& why) {
      throw cli::InputError("--inject '" + item + "': " + why +
                            " (KIND@T_S[+N], KIND one of drop, corrupt, torn, repeat, fog-invalid, stale-encoder)");
    };
    if (at == std::string::npos) bad("no @");
    const std::string kind = item.substr(0, at);
    const std::string rest = item.substr(at + 1);
    const std::size_t plus = rest.find('+');
    double t = 0.0;
    long n = 1;
    try {
      std::size_t used = 0;
      const std::string ts = rest.substr(0, plus);
      t = std::stod(ts, &used);
      if (used != ts.size()) bad("bad time");
      if (plus != std::string::npos) {
        const std::string ns = rest.substr(plus + 1);
        n = std::stol(ns, &used);
        if (used != ns.size()) bad("bad count");
      }
    } catch (const std::logic_error&) {
      bad("bad number");
    }
    if (!(t >= 0.0) || !std::isfinite(t) || n < 1 || n > 4000000) bad("time must be >= 0 s, count 1..4e6");
    const std::uint64_t first = static_cast<std::uint64_t>(std::llround(t * frame_rate_hz));
    if (kind == "stale-encoder") {
      f->stale_encoder_from = first;
      f->stale_encoder_to = first + static_cast<std::uint64_t>(n);
      continue;
    }
    std::set<std::uint64_t>* set = kind == "drop"          ? &f->drop
                                   : kind == "corrupt"     ? &f->corrupt_check
                                   : kind == "torn"        ? &f->torn_once
                                   : kind == "repeat"      ? &f->repeat
                                   : kind == "fog-invalid" ? &f->fog_invalid
                                                           : nullptr;
    if (set == nullptr) bad("unknown kind '" + kind + "'");
    for (long k = 0; k < n; ++k) set->insert(first + static_cast<std::uint64_t>(k));
  }
}

// The self-calibration configuration the firmware is built with: the filter's noise model from the
// sensor specs (the scenario's [noise], as rins-emu calibrate), the site as the rotation centre.
app::SelfCalConfig selfcal_config(const Scenario& s) {
  app::SelfCalConfig c;
  c.filter = calib::default_calib_config(s.noise.gyro_arw_dpsh * units::kDpsh_radps,
                                         s.noise.accel_vrw_ugpsHz * units::kUgpsHz_mps2,
                                         s.noise.gyro_bias_instability_dph * units::kDph_radps,
                                         s.noise.accel_bias_instability_ug * units::kUg_mps2);
  c.lat_rad = s.site.lat_deg * units::kDeg_rad;
  c.lon_rad = s.site.lon_deg * units::kDeg_rad;
  c.h_m = s.site.height_m;
  return c;
}

// calibration.json / truth.json of a completed self-calibration (the firmware's own results).
calrun::RunResult selfcal_result(const app::SelfCalibration& sc, const app::Firmware& fw) {
  calrun::RunResult r;
  const calib::CalibrationFilter& f = sc.filter();
  r.model = f.config().model == calib::CalibModel::kPaper ? "paper" : "traditional";
  r.estimate = f.estimate_total();
  for (int i = 0; i < kNumImuParams; ++i) r.sigma_si[i] = f.param_sigma(i);
  calrun::lever_sums(f, &r);
  r.alignment = calrun::detail::attitude_of(fw.aligned_attitude(), fw.fine_alignment().attitude_covariance());
  r.duration_s = sc.last_time_s();
  r.path_s = sc.last_time_s() - sc.start_time_s();
  r.diag = f.diagnostics();
  r.invalid_cycles = fw.counters().invalid_cycles;
  r.priming_cycles = fw.counters().priming_cycles;
  r.nav_rejected = fw.counters().nav_rejected;
  r.passes = 1;
  r.calibrated_start = sc.calibrated_start();
  r.reference_attitude = sc.reference_attitude();
  r.reference_attitude_from_pass = sc.reference_attitude() ? 1 : 0;
  return r;
}

// The firmware's motion commands turn the emulated gimbal (TruthModel in kCommands mode).
class TruthSink final : public hal_emu::MotionSink {
 public:
  explicit TruthSink(TruthModel& t) : t_(t) {}
  double command_move(hal::motion::AxisId axis, double angle_rad, double rate_radps, double t_start_s) override {
    try {
      return t_.command_move(axis == hal::motion::AxisId::kOuter ? GimbalAxis::kOuter : GimbalAxis::kInner,
                             angle_rad, rate_radps, t_start_s);
    } catch (const std::exception&) {
      ++refused;
      return -1.0;
    }
  }
  int refused = 0;

 private:
  TruthModel& t_;
};

app::FirmwareConfig firmware_config(const Scenario& s, double fog_lsb, double piga_lsb, int bits, double fog_delay_s,
                                    double frame_rate_hz, double rate_hz) {
  app::FirmwareConfig c;
  c.front_end.piga_counter_bits = bits;
  c.front_end.fog_lsb_rad = fog_lsb;
  for (double& l : c.front_end.piga_lsb_mps) l = piga_lsb;
  c.front_end.fog_delay_samples = static_cast<int>(std::lround(fog_delay_s * frame_rate_hz));
  // Plausibility bound: 30 g per sample, capped to half the counter range.
  const double max_p = 30.0 * units::kG0_mps2 / frame_rate_hz / piga_lsb;
  const double half = std::ldexp(1.0, bits - 1) - 1.0;
  c.front_end.max_pulses_per_sample = static_cast<std::int32_t>(std::min(max_p, half));
  c.lat_rad = s.site.lat_deg * units::kDeg_rad;
  c.lon_rad = s.site.lon_deg * units::kDeg_rad;
  c.h_m = s.site.height_m;
  c.strapdown.h_ref_m = s.site.height_m;
  c.coarse_s = s.timeline.coarse_alignment_s;
  c.fine_s = s.timeline.fine_alignment_s;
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
  const double cyc = 200.0 / (rate_hz > 0.0 ? rate_hz : 1.0);
  c.output_decimation = static_cast<std::uint32_t>(std::max(1.0, std::round(cyc)));
  return c;
}

void write_counters(const std::string& path, const app::Firmware& fw, hal_emu::EmuBoard& b, double wall_s,
                    const app::SelfCalibration* sc) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error(path + ": cannot write");
  const app::LoopCounters& l = fw.counters();
  const io::ReaderCounters& r = fw.reader().counters();
  const io::FrontEndCounters& e = fw.front_end().counters();
  const app::SchedulerCounters& s = fw.scheduler().counters();
  const hal::motion::ParserCounters& p = fw.scheduler().parser_counters();
  const hal_emu::BoardCounters& bc = b.counters();
  const hal_emu::FpgaCounters& fc = b.fpga().counters();
  const double cps = 456e6;
  std::fprintf(f, "{\n  \"schema\": \"rins-run-counters/1\",\n  \"final_mode\": \"%s\",\n  \"path_fault\": %d,\n",
               app::mode_name(fw.mode()), static_cast<int>(fw.path_fault()));
  std::fprintf(f, "  \"loop\": {\"isr_runs\": %u, \"cycles\": %u, \"catchup_cycles\": %u, \"overrun_late\": %u, "
                  "\"overrun_long\": %u, \"isr_worst_us\": %.3f, \"isr_mean_us\": %.3f, \"priming_cycles\": %u, "
                  "\"invalid_cycles\": %u, \"coarse_failures\": %u, \"nav_rejected\": %u, \"output_dropped\": %u, "
                  "\"param_saves\": %u, \"param_save_failures\": %u, \"mode_changes\": %u},\n",
               l.isr_runs, l.cycles, l.catchup_cycles, l.overrun_late, l.overrun_long, l.isr_cycles_max / cps * 1e6,
               l.isr_runs ? static_cast<double>(l.isr_cycles_sum) / l.isr_runs / cps * 1e6 : 0.0, l.priming_cycles,
               l.invalid_cycles, l.coarse_failures, l.nav_rejected, l.output_dropped, l.param_saves,
               l.param_save_failures, l.mode_changes);
  std::fprintf(f, "  \"reader\": {\"frames_accepted\": %u, \"torn_recovered\": %u, \"check_recovered\": %u, "
                  "\"torn_lost\": %u, \"bad_check\": %u, \"bad_sync\": %u, \"repeats\": %u, \"reordered\": %u, "
                  "\"late\": %u, \"missing\": %u, \"overflow_events\": %u, \"fpga_dropped\": %u, \"resyncs\": %u, "
                  "\"skipped_at_sync\": %u, \"fifo_level_max\": %u},\n",
               r.frames_accepted, r.torn_recovered, r.check_recovered, r.torn_lost, r.bad_check, r.bad_sync, r.repeats,
               r.reordered, r.late, r.missing, r.overflow_events, r.fpga_dropped, r.resyncs, r.skipped_at_sync,
               r.fifo_level_max);
  std::fprintf(f, "  \"front_end\": {\"cycles\": %u, \"invalid_cycles\": %u, \"bridged_cycles\": %u, "
                  "\"bridged_samples\": %u, \"fog_invalid_samples\": %u, \"encoder_stale_samples\": %u, "
                  "\"piga_overrange_samples\": %u, \"pulse_ambiguous\": %u, \"counter_upper_bits\": %u, "
                  "\"piga_pulses\": [%lld, %lld, %lld], \"fog_counts\": [%lld, %lld, %lld]},\n",
               e.cycles, e.invalid_cycles, e.bridged_cycles, e.bridged_samples, e.fog_invalid_samples,
               e.encoder_stale_samples, e.piga_overrange_samples, e.pulse_ambiguous, e.counter_upper_bits,
               static_cast<long long>(fw.front_end().piga_counted(0)), static_cast<long long>(fw.front_end().piga_counted(1)),
               static_cast<long long>(fw.front_end().piga_counted(2)), static_cast<long long>(fw.front_end().fog_total(0)),
               static_cast<long long>(fw.front_end().fog_total(1)), static_cast<long long>(fw.front_end().fog_total(2)));
  std::fprintf(f, "  \"scheduler\": {\"commands_sent\": %u, \"resends\": %u, \"acks\": %u, \"nacks\": %u, "
                  "\"stages_done\": %u, \"status_replies\": %u, \"stale_cycles\": %u, \"serial_errors\": %u, "
                  "\"parser_bad_checksum\": %u, \"parser_bad_syntax\": %u, \"parser_overlong\": %u, \"parser_stray_bytes\": %u},\n",
               s.commands_sent, s.resends, s.acks, s.nacks, s.stages_done, s.status_replies, s.stale_cycles,
               s.serial_errors, p.bad_checksum, p.bad_syntax, p.overlong, p.stray_bytes);
  if (sc != nullptr) {
    const app::SelfCalCounters& k = sc->counters();
    const calib::CalibDiagnostics& d = sc->filter().diagnostics();
    std::fprintf(f, "  \"selfcal\": {\"runs\": %u, \"cycles\": %u, \"skipped_cycles\": %u, \"encoder_fallbacks\": %u, "
                    "\"feedbacks\": %u, \"param_sets\": %u, \"slices\": %u, \"late_slices\": %u, \"gated\": %u, "
                    "\"recoveries\": %u, \"covariance_resets\": %u, \"refused_results\": %u, \"finished\": %s},\n",
                 k.runs, k.cycles, k.skipped_cycles, sc->gimbal().fallbacks(), k.feedbacks, k.param_sets, k.slices,
                 d.late_slices, d.gated, d.recoveries, d.covariance_resets, k.refused_results,
                 sc->finished() ? "true" : "false");
  }
  const hal_emu::MotionControllerCounters& mc = b.motion_controller().counters();
  std::fprintf(f, "  \"board\": {\"edges\": %llu, \"isr_runs\": %llu, \"edges_lost_pending\": %llu, "
                  "\"uart_rx_bytes\": %llu, \"uart_tx_bytes\": %llu, \"frames_latched\": %llu, \"fifo_overflow_drops\": %llu, "
                  "\"motion_commands\": %u, \"motion_faults\": %u, \"recording_mismatches\": %u, \"virtual_time_s\": %.6f, "
                  "\"wall_s\": %.3f}\n}\n",
               static_cast<unsigned long long>(bc.edges), static_cast<unsigned long long>(bc.isr_runs),
               static_cast<unsigned long long>(bc.edges_lost_pending), static_cast<unsigned long long>(bc.uart_rx_bytes),
               static_cast<unsigned long long>(bc.uart_tx_bytes), static_cast<unsigned long long>(fc.latched),
               static_cast<unsigned long long>(fc.overflow_drops), mc.commands, mc.faults, mc.recording_mismatches,
               b.clock().now_s(), wall_s);
  std::fclose(f);
}

void run(const RunArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (!(a.duration_s >= 0.0) || !std::isfinite(a.duration_s)) throw cli::InputError("--duration-s: must be >= 0 seconds");
  if (!(a.rate_hz > 0.0) || a.rate_hz > 200.0) throw cli::InputError("--rate-hz: must be in (0, 200]");
  if (a.fifo_depth < 20 || a.fifo_depth > 64) throw cli::InputError("--fifo-depth: must be 20..64 frames");
  if (std::fabs(s.board.frame_rate_hz / s.board.nav_rate_hz - io::kSamplesPerCycle) > 1e-9 || s.board.frame_rate_hz != 4000.0)
    throw cli::InputError(a.scenario + ": [board] the firmware runs 4000 Hz frames and 200 Hz cycles");
  const std::uint64_t seed = a.have_seed ? a.seed : s.seed;
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw cli::InputError("--out " + a.out + ": cannot create directory (" + ec.message() + ")");

  hal_emu::BoardConfig bc;
  bc.fifo_depth = a.fifo_depth;
  bc.motion.accel_radps2 = s.path.accel_dps2 * units::kDeg_rad;
  hal_emu::EmuBoard board(bc);
  if (!a.inject.empty()) apply_injection(a.inject, s.board.frame_rate_hz, &board.fpga().faults());
  std::unique_ptr<FrameGenerator> gen;
  std::unique_ptr<RecordingReader> rec;
  std::unique_ptr<hal_emu::FrameSource> src;
  std::unique_ptr<TruthSink> sink;
  double fog_lsb = s.board.fog_lsb_rad, piga_lsb = s.board.piga_lsb_mps, fog_delay = s.board.fog_delay_s;
  int bits = s.board.piga_counter_bits;
  const bool selfcal = !a.no_selfcal && !s.path.stages.empty();
  // The firmware closes the self-calibration in the cycle after the path's last period: by default
  // run 1 s beyond the scenario's timeline.
  double duration = a.duration_s > 0.0 ? a.duration_s : s.total_duration_s() + (selfcal ? 1.0 : 0.0);
  if (!a.recording.empty()) {
    try {
      rec = std::make_unique<RecordingReader>(a.recording);
    } catch (const RecordingError& e) {
      throw cli::InputError(a.recording + ": " + e.what() + " (offset " + std::to_string(e.offset()) + ")");
    }
    const rec::FileHeader& h = rec->header();
    if (h.scenario_digest != 0 && h.scenario_digest != scenario_digest(s))
      std::fprintf(stderr, "rins-emu run: warning: %s was recorded from a different scenario than %s\n",
                   a.recording.c_str(), a.scenario.c_str());
    fog_lsb = h.fog_lsb_rad;
    piga_lsb = h.piga_lsb_mps;
    fog_delay = h.fog_delay_s;
    bits = h.piga_counter_bits;
    src = std::make_unique<hal_emu::FrameSourceRef<RecordingReader>>(*rec);
  } else {
    GeneratorOptions go;
    go.motion = MotionSource::kCommands;
    go.duration_s = duration + 0.1;
    go.fill_truth_state = false;
    gen = std::make_unique<FrameGenerator>(s, seed, go);
    sink = std::make_unique<TruthSink>(gen->truth());
    board.set_motion_sink(sink.get());
    src = std::make_unique<hal_emu::FrameSourceRef<FrameGenerator>>(*gen);
  }
  board.set_frame_source(src.get());
  if (!a.flash_file.empty() && fs::exists(a.flash_file)) {
    std::ifstream in(a.flash_file, std::ios::binary);
    std::vector<std::uint8_t> img((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!board.flash().load_image(img))
      throw cli::InputError("--flash " + a.flash_file + ": size " + std::to_string(img.size()) + " is not the board's " +
                            std::to_string(board.flash().raw().size()) + " bytes");
  }
  const app::FirmwareConfig cfg = firmware_config(s, fog_lsb, piga_lsb, bits, fog_delay, s.board.frame_rate_hz, a.rate_hz);
  // A run that does not complete its self-calibration must not leave an earlier run's results here.
  for (const char* f : {"calibration.json", "truth.json"}) fs::remove(fs::path(a.out) / f, ec);
  std::unique_ptr<app::SelfCalibration> plugin;
  if (selfcal) {
    plugin = std::make_unique<app::SelfCalibration>();
    plugin->configure(selfcal_config(s));
  }
  auto fw = std::make_unique<app::Firmware>(board.hal(), cfg, plugin.get());
  board.stop_at(static_cast<std::uint64_t>(std::llround(duration * 1e9)));
  board.start();

  const std::string nav_path = (fs::path(a.out) / "nav.csv").string();
  const std::string log_path = (fs::path(a.out) / "log.txt").string();
  std::FILE* nav = std::fopen(nav_path.c_str(), "w");
  std::FILE* log = std::fopen(log_path.c_str(), "w");
  if (nav == nullptr || log == nullptr) throw std::runtime_error(a.out + ": cannot write nav.csv/log.txt");
  std::fprintf(nav, "t_s,mode,flags,lat_deg,lon_deg,h_m,vE_mps,vN_mps,vU_mps,roll_deg,pitch_deg,heading_deg,"
                    "base_roll_deg,base_pitch_deg,base_heading_deg,enc_outer_deg,enc_inner_deg%s\n",
               gen ? ",truth_roll_deg,truth_pitch_deg,truth_heading_deg" : "");
  std::fprintf(log, "rins-emu run: scenario %s, %s, seed %llu, duration up to %.3f s\n", a.scenario.c_str(),
               rec ? ("recording " + a.recording).c_str() : "frames in-process (gimbal commanded by the firmware)",
               static_cast<unsigned long long>(seed), duration);
  const auto wall0 = std::chrono::steady_clock::now();
  if (!fw->boot()) {
    std::fprintf(log, "boot failed: front-end configuration or FPGA probe\n");
    std::fclose(nav);
    std::fclose(log);
    throw std::runtime_error("firmware boot failed (see " + log_path + ")");
  }
  std::fprintf(log, "boot: stored parameters %s\n", fw->stored_params_loaded() ? "loaded" : "absent, prior in use");
  app::Mode last_mode = fw->mode();
  std::fprintf(log, "t=%.3f mode %s\n", 0.0, app::mode_name(last_mode));
  app::PathFault last_fault = app::PathFault::kNone;
  const double r2d = 1.0 / units::kDeg_rad;
  // Truth of the biases (as rins-emu calibrate): the scenario constant plus the mean of the emulated
  // bias instability over the last kBiasTruthWindow_s of the path.
  Vec3 fl_g = Vec3::Zero(), fl_a = Vec3::Zero();
  std::uint64_t fl_n = 0;
  const double t_truth0 = s.total_duration_s() - calrun::detail::kBiasTruthWindow_s;
  while (fw->step()) {
    if (gen && fw->time_s() > t_truth0 && fw->time_s() <= s.total_duration_s()) {
      fl_g += gen->fog().flicker().value();
      fl_a += gen->piga().flicker().value();
      ++fl_n;
    }
    if (fw->mode() != last_mode) {
      last_mode = fw->mode();
      std::fprintf(log, "t=%.3f mode %s\n", fw->time_s(), app::mode_name(last_mode));
    }
    if (fw->path_fault() != last_fault) {
      last_fault = fw->path_fault();
      std::fprintf(log, "t=%.3f rotation path fault %d at stage %d\n", fw->time_s(), static_cast<int>(last_fault),
                   fw->scheduler().current_stage());
    }
    app::NavRecord r;
    while (fw->pop_output(&r)) {
      std::fprintf(nav, "%.4f,%s,%u,%.10f,%.10f,%.4f,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.6f,%.6f", r.t_s,
                   app::mode_name(r.mode), r.flags, r.lat_rad * r2d, r.lon_rad * r2d, r.h_m, r.v_n_mps.x(),
                   r.v_n_mps.y(), r.v_n_mps.z(), r.roll_rad * r2d, r.pitch_rad * r2d, r.heading_rad * r2d,
                   r.base_roll_rad * r2d, r.base_pitch_rad * r2d, r.base_heading_rad * r2d, r.enc_outer_rad * r2d,
                   r.enc_inner_rad * r2d);
      if (gen) {
        const nav::Euler e = nav::euler_from_dcm(gen->truth().C_b_n(r.t_s));
        std::fprintf(nav, ",%.7f,%.7f,%.7f", e.roll_rad * r2d, e.pitch_rad * r2d, e.heading_rad * r2d);
      }
      std::fputc('\n', nav);
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::fprintf(log, "t=%.3f end: board virtual time %.3f s, %u cycles, worst ISR %.1f us (emulated bus cost), "
                    "%u overruns, %u invalid cycles, wall %.2f s\n",
               fw->time_s(), board.clock().now_s(), fw->counters().cycles, fw->counters().isr_cycles_max / 456.0,
               fw->counters().overrun_late + fw->counters().overrun_long, fw->counters().invalid_cycles, wall);
  if (sink && sink->refused > 0) std::fprintf(log, "truth model refused %d motion commands\n", sink->refused);
  std::fclose(nav);
  std::fclose(log);
  write_counters((fs::path(a.out) / "counters.json").string(), *fw, board, wall, plugin.get());
  if (plugin && plugin->finished()) {
    calrun::RunResult r = selfcal_result(*plugin, *fw);
    if (gen) {
      const double n = fl_n > 0 ? static_cast<double>(fl_n) : 1.0;
      calrun::detail::fill_truth(s, &r, gen->truth(), plugin->start_time_s(), fl_g / n, fl_a / n);
    }
    calrun::write_text((fs::path(a.out) / "calibration.json").string(), calrun::calibration_json(r, false).dump(2) + "\n");
    if (r.has_truth)
      calrun::write_text((fs::path(a.out) / "truth.json").string(), calrun::calibration_json(r, true).dump(2) + "\n");
    if (!a.quiet)
      std::printf("%s: self-calibration from %s parameters (%s), %u epochs, %u gated; wrote calibration.json%s; "
                  "parameter store %s\n",
                  a.out.c_str(), r.calibrated_start ? "calibrated" : "nominal",
                  r.reference_attitude ? "F/H at the reference attitude" : "F/H at the strapdown attitude",
                  r.diag.epochs, r.diag.gated, r.has_truth ? ", truth.json" : "",
                  fw->counters().param_saves > 0 ? "written" : "NOT written");
  } else if (plugin && !a.quiet) {
    std::printf("%s: self-calibration not completed (%s): no calibration.json, stored parameters unchanged\n",
                a.out.c_str(), plugin->counters().refused_results > 0 ? "result refused" : "path not finished");
  }
  if (!a.flash_file.empty()) {
    std::ofstream o(a.flash_file, std::ios::binary);
    o.write(reinterpret_cast<const char*>(board.flash().raw().data()), static_cast<std::streamsize>(board.flash().raw().size()));
  }
  if (!a.quiet)
    std::printf("%s: %u cycles, final mode %s, %u invalid cycles, %u overruns, %.1f s emulated in %.2f s\n",
                a.out.c_str(), fw->counters().cycles, app::mode_name(fw->mode()), fw->counters().invalid_cycles,
                fw->counters().overrun_late + fw->counters().overrun_long, board.clock().now_s(), wall);
}

void setup(CLI::App& sub) {
  static RunArgs args;  // one per process, outlives the app
  RunArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--recording", a->recording, "replay this recording instead of synthesizing frames");
  sub.add_option("--out", a->out, "output directory: nav.csv, counters.json, log.txt (+ calibration.json, truth.json)")
      ->required();
  sub.add_option("--duration-s", a->duration_s, "emulated duration, s [scenario total, + 1 s with self-calibration]");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")->each([a](const std::string&) {
    a->have_seed = true;
  });
  sub.add_option("--rate-hz", a->rate_hz, "navigation output rate in nav.csv, Hz (0 < r <= 200) [1]");
  sub.add_option("--fifo-depth", a->fifo_depth, "FPGA latch FIFO depth, frames (20..64) [64]");
  sub.add_option("--flash", a->flash_file, "flash image file: loaded at boot if it exists, written at the end");
  sub.add_flag("--quiet", a->quiet, "no summary line");
  sub.add_flag("--no-selfcal", a->no_selfcal, "run the rotation path without the self-calibration filter");
  sub.add_option("--inject", a->inject,
                 "board faults: comma-separated KIND@T_S[+N], KIND = drop|corrupt|torn|repeat|fog-invalid|"
                 "stale-encoder (N frames from the one at T_S seconds)");
  sub.callback([a] { run(*a); });
}

rins::emu::cli::RegisterCommand reg("run", "Run the navigation firmware on the emulated board", &setup);

}  // namespace
