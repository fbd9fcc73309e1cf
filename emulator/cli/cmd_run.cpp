// rins-emu run: the navigation firmware (app::Firmware) on the emulated board through the emulation
// harness (emu/harness.h), fed by the emulator in-process (the gimbal driven by the firmware's motion
// commands) or by a recording. Writes DIR/nav.csv (navigation output at --rate-hz), DIR/counters.json
// (every counter of the loop, reader, front end, scheduler, board) and DIR/log.txt (mode changes,
// faults); with a completed self-calibration DIR/calibration.json, truth.json and convergence.csv
// (docs/interfaces.md section 4). --passes N: N boots of the board, the flash kept between them.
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
#include "commands.h"
#include "common/units.h"
#include "emu/flash_file.h"
#include "emu/harness.h"
#include "emu/path_check.h"
#include "emu/recording.h"
#include "emu/results.h"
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
  std::string passes = "auto";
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

// An output file written as PATH.tmp and renamed over PATH by commit() once every write succeeded;
// removed when not committed (a failed run leaves no partial file that looks complete).
class OutFile {
 public:
  explicit OutFile(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
    f_ = std::fopen(tmp_.c_str(), "w");
    if (f_ == nullptr) throw std::runtime_error(path_ + ": cannot write");
  }
  ~OutFile() {
    if (f_ != nullptr) {
      std::fclose(f_);
      std::remove(tmp_.c_str());
    }
  }
  OutFile(const OutFile&) = delete;
  OutFile& operator=(const OutFile&) = delete;
  std::FILE* get() const { return f_; }
  void commit() {
    const bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    std::error_code ec;
    if (!ok || !closed) {
      std::remove(tmp_.c_str());
      throw std::runtime_error(path_ + ": write failed");
    }
    fs::rename(tmp_, path_, ec);
    if (ec) {
      std::remove(tmp_.c_str());
      throw std::runtime_error(path_ + ": cannot replace (" + ec.message() + ")");
    }
  }

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
};

void write_counters(const std::string& path, const app::Firmware& fw, hal_emu::EmuBoard& b, double wall_s,
                    const app::SelfCalibration* sc, std::size_t recording_damage, bool damaged) {
  OutFile out(path);
  std::FILE* f = out.get();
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
  std::fprintf(f, "  \"input\": {\"damaged\": %s, \"recording_damage_ranges\": %zu},\n", damaged ? "true" : "false",
               recording_damage);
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
  // Reader faults by kind: count, board time of the first and the last (reader cycles x 5 ms).
  std::fprintf(f, "  \"reader_faults\": {");
  for (int k = 0; k < io::kReaderFaultKinds; ++k) {
    const io::FaultStat& st = r.fault[k];
    std::fprintf(f, "%s\"%s\": {\"count\": %u, \"first_s\": %.3f, \"last_s\": %.3f}", k ? ", " : "",
                 io::reader_fault_name(k), st.count, st.first_cycle * 0.005, st.last_cycle * 0.005);
  }
  std::fprintf(f, ", \"stray\": %u},\n", r.stray);
  std::fprintf(f, "  \"front_end\": {\"cycles\": %u, \"invalid_cycles\": %u, \"bridged_cycles\": %u, "
                  "\"bridged_samples\": %u, \"fog_invalid_samples\": %u, \"encoder_stale_samples\": %u, "
                  "\"piga_overrange_samples\": %u, \"pulse_ambiguous\": %u, \"counter_upper_bits\": %u, "
                  "\"fog_implausible_samples\": %u, \"fog_stuck_samples\": %u, \"encoder_implausible_samples\": %u, "
                  "\"held_samples\": %u, \"extrapolated_samples\": %u, \"hold_exceeded_samples\": %u, "
                  "\"piga_pulses\": [%lld, %lld, %lld], \"fog_counts\": [%lld, %lld, %lld]},\n",
               e.cycles, e.invalid_cycles, e.bridged_cycles, e.bridged_samples, e.fog_invalid_samples,
               e.encoder_stale_samples, e.piga_overrange_samples, e.pulse_ambiguous, e.counter_upper_bits,
               e.fog_implausible_samples, e.fog_stuck_samples, e.encoder_implausible_samples, e.held_samples,
               e.extrapolated_samples, e.hold_exceeded_samples,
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
                    "\"recoveries\": %u, \"covariance_resets\": %u, \"refused_results\": %u, \"rejected_results\": %u, "
                    "\"finished\": %s},\n",
                 k.runs, k.cycles, k.skipped_cycles, sc->gimbal().fallbacks(), k.feedbacks, k.param_sets, k.slices,
                 d.late_slices, d.gated, d.recoveries, d.covariance_resets, k.refused_results, k.rejected_results,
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
  out.commit();
}

// nav.csv and log.txt while the harness runs; nav.csv and log.txt hold the last boot.
class RunFiles final : public HarnessObserver {
 public:
  RunFiles(Harness& h, const RunArgs& a, std::uint64_t seed) : h_(h), a_(a), seed_(seed) {}
  ~RunFiles() override { close(); }
  void on_boot(int boot) override {
    close();
    const std::string nav_path = (fs::path(a_.out) / "nav.csv").string();
    const std::string log_path = (fs::path(a_.out) / "log.txt").string();
    nav_file_ = std::make_unique<OutFile>(nav_path);
    log_file_ = std::make_unique<OutFile>(log_path);
    nav_ = nav_file_->get();
    log_ = log_file_->get();
    std::fprintf(nav_, "t_s,mode,flags,lat_deg,lon_deg,h_m,vE_mps,vN_mps,vU_mps,roll_deg,pitch_deg,heading_deg,"
                       "base_roll_deg,base_pitch_deg,base_heading_deg,enc_outer_deg,enc_inner_deg%s\n",
                 h_.truth() ? ",truth_roll_deg,truth_pitch_deg,truth_heading_deg" : "");
    std::fprintf(log_, "rins-emu run: scenario %s, %s, seed %llu, duration up to %.3f s, boot %d (--passes %s)\n",
                 a_.scenario.c_str(),
                 a_.recording.empty() ? "frames in-process (gimbal commanded by the firmware)"
                                      : ("recording " + a_.recording).c_str(),
                 static_cast<unsigned long long>(seed_), h_.boot_duration_s(), boot, a_.passes.c_str());
    app::Firmware& fw = *h_.firmware();
    std::fprintf(log_, "boot: stored parameters %s\n", fw.stored_params_loaded() ? "loaded" : "absent, prior in use");
    last_mode_ = fw.mode();
    last_fault_ = app::PathFault::kNone;
    std::fprintf(log_, "t=%.3f mode %s\n", 0.0, app::mode_name(last_mode_));
    wall0_ = std::chrono::steady_clock::now();
  }
  void on_step() override {
    app::Firmware& fw = *h_.firmware();
    if (fw.mode() != last_mode_) {
      last_mode_ = fw.mode();
      std::fprintf(log_, "t=%.3f mode %s\n", fw.time_s(), app::mode_name(last_mode_));
    }
    if (fw.path_fault() != last_fault_) {
      last_fault_ = fw.path_fault();
      std::fprintf(log_, "t=%.3f rotation path fault %d at stage %d\n", fw.time_s(), static_cast<int>(last_fault_),
                   fw.scheduler().current_stage());
    }
  }
  void on_record(const app::NavRecord& r) override {
    const double r2d = 1.0 / units::kDeg_rad;
    std::fprintf(nav_, "%.4f,%s,%u,%.10f,%.10f,%.4f,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.6f,%.6f", r.t_s,
                 app::mode_name(r.mode), r.flags, r.lat_rad * r2d, r.lon_rad * r2d, r.h_m, r.v_n_mps.x(),
                 r.v_n_mps.y(), r.v_n_mps.z(), r.roll_rad * r2d, r.pitch_rad * r2d, r.heading_rad * r2d,
                 r.base_roll_rad * r2d, r.base_pitch_rad * r2d, r.base_heading_rad * r2d, r.enc_outer_rad * r2d,
                 r.enc_inner_rad * r2d);
    if (const TruthModel* t = h_.truth()) {
      const nav::Euler e = nav::euler_from_dcm(t->C_b_n(r.t_s));
      std::fprintf(nav_, ",%.7f,%.7f,%.7f", e.roll_rad * r2d, e.pitch_rad * r2d, e.heading_rad * r2d);
    }
    std::fputc('\n', nav_);
  }
  void on_boot_end(int boot) override {
    (void)boot;
    app::Firmware& fw = *h_.firmware();
    hal_emu::EmuBoard& board = *h_.board();
    wall_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
    std::fprintf(log_, "t=%.3f end: board virtual time %.3f s, %u cycles, worst ISR %.1f us (emulated bus cost), "
                       "%u overruns, %u invalid cycles, wall %.2f s\n",
                 fw.time_s(), board.clock().now_s(), fw.counters().cycles, fw.counters().isr_cycles_max / 456.0,
                 fw.counters().overrun_late + fw.counters().overrun_long, fw.counters().invalid_cycles, wall_);
    damage_ = input_damage_summary(fw, h_.recording_damage_count());
    if (!damage_.empty()) std::fprintf(log_, "t=%.3f input damaged: %s\n", fw.time_s(), damage_.c_str());
    nav_ = log_ = nullptr;
    nav_file_->commit();
    log_file_->commit();
    nav_file_.reset();
    log_file_.reset();
    write_counters((fs::path(a_.out) / "counters.json").string(), fw, board, wall_, h_.selfcal(),
                   h_.recording_damage_count(), !damage_.empty());
    const app::SelfCalibration* sc = h_.selfcal();
    if (!a_.quiet && sc != nullptr && sc->counters().runs > 0)
      std::printf("%s: boot %d: self-calibration from %s parameters (%s), %s; parameter store %s\n", a_.out.c_str(), boot,
                  sc->calibrated_start() ? "calibrated" : "nominal",
                  sc->reference_attitude() ? "F/H at the reference attitude" : "F/H at the strapdown attitude",
                  sc->finished() ? (sc->counters().rejected_results > 0 ? "completed, rejected by the residual check"
                                                                        : "completed")
                                 : (sc->counters().refused_results > 0 ? "result refused" : "path not finished"),
                  fw.counters().param_saves > 0 ? "written" : "NOT written");
    if (!a_.quiet)
      std::printf("%s: boot %d: %u cycles, final mode %s, %u invalid cycles, %u overruns, %.1f s emulated in %.2f s\n",
                  a_.out.c_str(), boot, fw.counters().cycles, app::mode_name(fw.mode()), fw.counters().invalid_cycles,
                  fw.counters().overrun_late + fw.counters().overrun_long, board.clock().now_s(), wall_);
  }

  // Damage summary of the last boot ("" for clean input).
  const std::string& damage() const { return damage_; }

 private:
  void close() {  // an unfinished boot's files are removed
    nav_file_.reset();
    log_file_.reset();
    nav_ = log_ = nullptr;
  }
  Harness& h_;
  const RunArgs& a_;
  std::uint64_t seed_;
  std::unique_ptr<OutFile> nav_file_, log_file_;
  std::FILE* nav_ = nullptr;
  std::FILE* log_ = nullptr;
  std::string damage_;
  app::Mode last_mode_ = app::Mode::kBoot;
  app::PathFault last_fault_ = app::PathFault::kNone;
  std::chrono::steady_clock::time_point wall0_;
  double wall_ = 0.0;
};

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
  HarnessOptions o;
  o.seed = a.have_seed ? a.seed : s.seed;
  o.recording = a.recording;
  o.passes = cli::parse_passes(a.passes);
  o.duration_s = a.duration_s;
  o.selfcal = !a.no_selfcal;
  o.fifo_depth = a.fifo_depth;
  o.rate_hz = a.rate_hz;
  if (!a.inject.empty()) apply_injection(a.inject, s.board.frame_rate_hz, &o.faults);
  try {
    if (!a.flash_file.empty()) o.flash = load_flash_file(a.flash_file);
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  }
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw cli::InputError("--out " + a.out + ": cannot create directory (" + ec.message() + ")");
  // A run that fails or does not complete its self-calibration must not leave an earlier run's files here.
  for (const char* f : {"calibration.json", "truth.json", "convergence.csv", "nav.csv", "log.txt", "counters.json"})
    fs::remove(fs::path(a.out) / f, ec);
  std::unique_ptr<Harness> h;
  std::string damage;
  try {
    h = std::make_unique<Harness>(s, o);
    if (!a.recording.empty()) {
      // Checked before the run: a missing or damaged recording is bad input.
      RecordingReader probe(a.recording);
      const rec::FileHeader& hd = probe.header();
      if (hd.scenario_digest != 0 && hd.scenario_digest != scenario_digest(s))
        std::fprintf(stderr, "rins-emu run: warning: %s was recorded from a different scenario than %s\n",
                     a.recording.c_str(), a.scenario.c_str());
    }
    RunFiles files(*h, a, o.seed);
    h->run(&files);
    damage = files.damage();
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  } catch (const RecordingError& e) {
    throw cli::InputError(e.what());  // names the file and the offset
  }
  // With the default duration a run must complete its self-calibration (exit 1 otherwise, its files kept).
  const bool selfcal_due = o.selfcal && !s.path.stages.empty() && a.duration_s == 0.0;
  if (!a.flash_file.empty()) save_flash_file(a.flash_file, h->flash());
  if (!h->have_result() && selfcal_due) {
    if (!damage.empty()) std::fprintf(stderr, "rins-emu: warning: %s: damaged input: %s\n", a.out.c_str(), damage.c_str());
    h->require_result();
  }
  if (h->have_result()) {
    const RunResult& r = h->result();
    write_text((fs::path(a.out) / "calibration.json").string(), calibration_json(r).dump(2) + "\n");
    if (r.has_truth) write_text((fs::path(a.out) / "truth.json").string(), truth_json(r).dump(2) + "\n");
    write_text((fs::path(a.out) / "convergence.csv").string(), convergence_csv(r));
    if (!a.quiet)
      std::printf("%s: wrote calibration.json%s, convergence.csv (boot %d, %u epochs, %u gated)\n", a.out.c_str(),
                  r.has_truth ? ", truth.json" : "", r.passes, r.diag.epochs, r.diag.gated);
    if (nominal_start_untrusted(r)) std::fprintf(stderr, "rins-emu run: warning: %s\n", kNominalStartWarning);
    if (!r.poorly_observable.empty())
      std::fprintf(stderr, "rins-emu run: warning: %s\n", poorly_observable_warning(r.poorly_observable).c_str());
    if (r.residual.rejected) std::fprintf(stderr, "rins-emu run: warning: %s\n", residual_warning(r.residual).c_str());
  }
  if (!damage.empty()) throw cli::DamagedInput(a.out + ": the run completed on damaged input: " + damage);
}

void setup(CLI::App& sub) {
  static RunArgs args;  // one per process, outlives the app
  RunArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--recording", a->recording, "replay this recording instead of synthesizing frames");
  sub.add_option("--out", a->out, "output directory: nav.csv, counters.json, log.txt (+ calibration.json, truth.json)")
      ->required();
  sub.add_option("--duration-s", a->duration_s,
                 "emulated duration per boot, s [a recording's length; else the scenario total, + 1 s with "
                 "self-calibration, as rins-emu generate writes]");
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")->each([a](const std::string&) {
    a->have_seed = true;
  });
  sub.add_option("--rate-hz", a->rate_hz, "navigation output rate in nav.csv, Hz (0 < r <= 200) [1]");
  sub.add_option("--fifo-depth", a->fifo_depth, "FPGA latch FIFO depth, frames (20..64) [64]");
  sub.add_option("--flash", a->flash_file, "flash image file: loaded at boot if it exists, written at the end");
  sub.add_option("--passes", a->passes, cli::kPassesHelp);
  sub.add_flag("--quiet", a->quiet, "no summary line");
  sub.add_flag("--no-selfcal", a->no_selfcal, "run the rotation path without the self-calibration filter");
  sub.add_option("--inject", a->inject,
                 "board faults: comma-separated KIND@T_S[+N], KIND = drop|corrupt|torn|repeat|fog-invalid|"
                 "stale-encoder (N frames from the one at T_S seconds)");
  sub.callback([a] { run(*a); });
}

rins::emu::cli::RegisterCommand reg("run", "Run the navigation firmware on the emulated board", &setup);

}  // namespace
