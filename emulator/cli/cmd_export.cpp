// rins-emu export: a recording (.rec, docs/recording-format.md) as CSV, one row per 4 kHz frame, or
// a link capture (`rins record FILE`, host/src/link_capture.h) as the telemetry CSV of
// `rins record --csv`. The file kind comes from its magic. Damage is reported after the good rows
// are written (exit 2, the first damaged offset named), like rins-emu inspect. --increments writes
// the increment log of --imu-csv instead (from a recording, or synthesized from --scenario).
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "commands.h"
#include "common/fpga_frame.h"
#include "common/recording.h"
#include "emu/frame_generator.h"
#include "emu/increment_log.h"
#include "emu/recording.h"
#include "emu/scenario.h"
#include "link_capture.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct ExportArgs {
  std::string file, out = "-";
  long decimate = 1;
  double from_s = -INFINITY, to_s = INFINITY;
  bool increments = false;
  double rate_hz = 0.0;       // --increments: rows per second (0: the frame rate)
  std::string scenario;       // --increments from synthesized frames
  std::uint64_t seed = 0;
  bool seed_given = false, noise_free = false;
};

// The CSV destination: stdout, or FILE written through FILE.tmp renamed into place at the end.
class CsvOut {
 public:
  explicit CsvOut(const std::string& path) : path_(path) {
    if (path_ == "-") {
      f_ = stdout;
      return;
    }
    f_ = std::fopen((path_ + ".tmp").c_str(), "wb");
    if (f_ == nullptr) throw cli::InputError("--out " + path_ + ": cannot write (" + std::strerror(errno) + ")");
  }
  ~CsvOut() {
    if (f_ != nullptr && f_ != stdout) {
      std::fclose(f_);
      std::remove((path_ + ".tmp").c_str());
    }
  }
  CsvOut(const CsvOut&) = delete;
  CsvOut& operator=(const CsvOut&) = delete;
  void put(const std::string& s) { std::fwrite(s.data(), 1, s.size(), f_); }
  std::FILE* file() { return f_; }
  // Flushes, checks for write errors and renames the file into place.
  void finish() {
    const bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
    if (f_ == stdout) {
      if (!ok) throw std::runtime_error("stdout: write failed");
      return;
    }
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    const std::string tmp = path_ + ".tmp";
    if (!ok || !closed) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path_ + ": write failed");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path_, ec);
    if (ec) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path_ + ": cannot write (" + ec.message() + ")");
    }
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
};

const char* check_name(FrameDecode d) {
  switch (d) {
    case FrameDecode::kOk: return "ok";
    case FrameDecode::kBadSync: return "bad_sync";
    case FrameDecode::kBadCheck: return "bad_check";
    case FrameDecode::kTorn: return "torn";
  }
  return "?";
}

std::unique_ptr<RecordingReader> open_recording(const std::string& file) {
  try {
    return std::make_unique<RecordingReader>(file);
  } catch (const RecordingError& e) {
    throw cli::InputError(file + ": offset " + std::to_string(e.offset()) + ": " + e.what());
  }
}

void export_recording(const ExportArgs& a, CsvOut* out) {
  const std::unique_ptr<RecordingReader> r = open_recording(a.file);
  const rec::FileHeader& h = r->header();
  const double period_s = 1.0 / h.frame_rate_hz;
  const double deg_per_lsb = 360.0 / 4294967296.0;  // encoder LSB = 2^-32 revolution
  out->put("frame,t_s,seq,time_us,fog_x_counts,fog_y_counts,fog_z_counts,fog_x_status,fog_y_status,fog_z_status,"
           "flags,piga_x_counter_pulses,piga_y_counter_pulses,piga_z_counter_pulses,enc_outer_deg,enc_inner_deg,"
           "enc_outer_age_us,enc_inner_age_us,frame_check\n");
  std::uint8_t raw[kFrameBytes];
  FpgaFrame f;
  std::uint64_t rows = 0;
  while (r->next(raw)) {
    const std::uint64_t n = r->frame_index();
    const double t_s = h.first_frame_time_s + static_cast<double>(n) * period_s;  // end of the frame's interval
    if (n % static_cast<std::uint64_t>(a.decimate) != 0 || t_s < a.from_s) continue;
    if (t_s > a.to_s) break;
    const FrameDecode d = decode_frame(raw, &f);
    if (d != FrameDecode::kOk) parse_frame(raw, &f);  // the fields as latched, flagged in frame_check
    std::fprintf(out->file(),
                 "%" PRIu64 ",%.6f,%u,%" PRIu32 ",%" PRId32 ",%" PRId32 ",%" PRId32 ",%u,%u,%u,%u,%" PRIu32 ",%" PRIu32
                 ",%" PRIu32 ",%.10f,%.10f,%u,%u,%s\n",
                 n, t_s, f.seq, f.time_us, f.fog_counts[0], f.fog_counts[1], f.fog_counts[2], f.fog_status[0],
                 f.fog_status[1], f.fog_status[2], f.flags, f.piga_count[0], f.piga_count[1], f.piga_count[2],
                 f.enc_outer * deg_per_lsb, f.enc_inner * deg_per_lsb, f.enc_outer_age_us, f.enc_inner_age_us,
                 check_name(d));
    ++rows;
  }
  out->finish();
  std::fprintf(stderr, "export: %s: %" PRIu64 " of %" PRIu64 " frames written\n", a.file.c_str(), rows,
               r->frames_read());
  if (!r->damage().empty()) {
    const rec::Damage& d = r->damage().front();
    throw cli::InputError(a.file + ": offset " + std::to_string(d.begin_offset) + ": " + rec::damage_kind_text(d.kind) +
                          " (" + std::to_string(r->damage().size()) +
                          " damaged range(s); the frames of the good blocks were exported)");
  }
}

// The increment log (docs/interfaces.md section 5) of a frame source: N frames per row, N = frame
// rate / rate_hz; t_s = end of the row's interval on the scenario time axis.
template <class NextFrame>
void write_increments(const ExportArgs& a, double frame_rate_hz, double first_frame_time_s, FrameIncrements* fi,
                      NextFrame next, CsvOut* out) {
  const double rate = a.rate_hz > 0.0 ? a.rate_hz : frame_rate_hz;
  const double nd = frame_rate_hz / rate;
  if (!(rate >= 50.0 && rate <= frame_rate_hz) || std::fabs(nd - std::round(nd)) > 1e-9) {
    char m[160];
    std::snprintf(m, sizeof m, "--rate-hz %g: must be 50 .. %g Hz and divide the frame rate %g Hz", rate, frame_rate_hz,
                  frame_rate_hz);
    throw cli::InputError(m);
  }
  const long n_per_row = std::lround(nd);
  out->put("t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_mps,dv_y_mps,dv_z_mps\n");
  FpgaFrame f;
  std::uint64_t n = 0, aligned = 0, rows = 0;
  Vec3 sth = Vec3::Zero(), sdv = Vec3::Zero();
  const double period_s = 1.0 / frame_rate_hz;
  while (next(&f)) {
    Vec3 dth, dv;
    const bool ok = fi->push(f, &dth, &dv);
    ++n;
    if (!ok) continue;
    sth += dth;
    sdv += dv;
    if (++aligned % static_cast<std::uint64_t>(n_per_row) != 0) continue;
    // The aligned sample's interval is that of the PIGA frame: aligned + 1 frames after the first.
    const double t_s = first_frame_time_s + static_cast<double>(aligned) * period_s;
    if (t_s >= a.from_s && t_s <= a.to_s) {
      std::fprintf(out->file(), "%.9f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t_s, sth[0], sth[1], sth[2], sdv[0],
                   sdv[1], sdv[2]);
      ++rows;
    }
    sth.setZero();
    sdv.setZero();
    if (t_s > a.to_s) break;
  }
  out->finish();
  std::fprintf(stderr, "export: %" PRIu64 " increment rows at %g Hz from %" PRIu64 " frames\n", rows, rate, n);
}

void export_recording_increments(const ExportArgs& a, CsvOut* out) {
  const std::unique_ptr<RecordingReader> r = open_recording(a.file);
  const rec::FileHeader& h = r->header();
  FrameIncrements fi(h.fog_lsb_rad, h.piga_lsb_mps, h.piga_counter_bits,
                     static_cast<int>(std::lround(h.fog_delay_s * h.frame_rate_hz)));
  std::uint8_t raw[kFrameBytes];
  write_increments(a, h.frame_rate_hz, h.first_frame_time_s, &fi,
                   [&](FpgaFrame* f) {
                     if (!r->next(raw)) return false;
                     if (decode_frame(raw, f) != FrameDecode::kOk)
                       throw cli::InputError(a.file + ": frame " + std::to_string(r->frame_index()) +
                                             ": damaged: an increment log has no gaps (export the frames to see them)");
                     return true;
                   },
                   out);
  if (!r->damage().empty())
    throw cli::InputError(a.file + ": offset " + std::to_string(r->damage().front().begin_offset) + ": " +
                          rec::damage_kind_text(r->damage().front().kind) + " (the increments before it were exported)");
}

void export_scenario_increments(const ExportArgs& a, CsvOut* out) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (a.noise_free) s.noise = Noise{0.0, 0.0, 0.0, 0.0};
  const std::uint64_t seed = a.seed_given ? a.seed : s.seed;
  GeneratorOptions go;
  go.fill_truth_state = false;
  FrameGenerator g(s, seed, go);  // the scenario's timeline (coarse + fine + path)
  FrameIncrements fi(s.board.fog_lsb_rad, s.board.piga_lsb_mps, s.board.piga_counter_bits,
                     static_cast<int>(std::lround(s.board.fog_delay_s * s.board.frame_rate_hz)));
  std::uint8_t raw[kFrameBytes];
  write_increments(a, s.board.frame_rate_hz, 1.0 / s.board.frame_rate_hz, &fi,
                   [&](FpgaFrame* f) {
                     if (!g.next(raw)) return false;
                     *f = g.last_frame();
                     return true;
                   },
                   out);
}

void export_capture(const ExportArgs& a, CsvOut* out) {
  out->put(host::telemetry_csv_header());
  std::uint64_t index = 0, rows = 0;
  host::CaptureStats st;
  try {
    st = host::read_capture(a.file, [&](std::uint64_t, const link::Telemetry& t) {
      const bool take = index++ % static_cast<std::uint64_t>(a.decimate) == 0 && t.t_s >= a.from_s && t.t_s <= a.to_s;
      if (!take) return;
      out->put(host::telemetry_csv_row(t));
      ++rows;
    });
  } catch (const host::CaptureError& e) {
    throw cli::InputError(std::string(e.what()) + " (offset " + std::to_string(e.offset()) + ")");
  }
  out->finish();
  std::fprintf(stderr,
               "export: %s: %" PRIu64 " of %" PRIu64 " telemetry messages written (%" PRIu64 " frames, %" PRIu64
               " other messages)\n",
               a.file.c_str(), rows, st.telemetry, st.records, st.other_frames);
  if (st.bad_frames + st.bad_telemetry > 0)
    throw cli::InputError(a.file + ": offset " + std::to_string(st.first_bad_offset) + ": " +
                          std::to_string(st.bad_frames) + " record(s) not a good link frame, " +
                          std::to_string(st.bad_telemetry) + " telemetry payload(s) not decodable" +
                          (st.truncated ? ", file cut inside the record at offset " + std::to_string(st.truncated_offset)
                                        : std::string()) +
                          " (the good telemetry was exported)");
  if (st.truncated)
    throw cli::InputError(a.file + ": offset " + std::to_string(st.truncated_offset) +
                          ": truncated (the file ends inside a record; the telemetry before it was exported)");
}

void run(const ExportArgs& a) {
  if (a.decimate < 1 || a.decimate > 1000000) throw cli::InputError("--decimate: must be 1..1000000");
  if (std::isnan(a.from_s) || std::isnan(a.to_s) || a.from_s > a.to_s)
    throw cli::InputError("--from-s/--to-s: need from <= to (s)");
  if (!a.increments && (!a.scenario.empty() || a.rate_hz != 0.0 || a.noise_free || a.seed_given))
    throw cli::InputError("--scenario, --rate-hz, --noise-free and --seed go with --increments");
  if (a.increments && a.decimate != 1) throw cli::InputError("--increments: use --rate-hz, not --decimate");
  if (!a.scenario.empty()) {
    if (!a.file.empty()) throw cli::InputError("a FILE and --scenario: choose one");
    CsvOut out(a.out);
    export_scenario_increments(a, &out);
    return;
  }
  if (a.file.empty()) throw cli::InputError("FILE (a recording or link capture) or --increments --scenario S is required");
  if (a.noise_free) throw cli::InputError("--noise-free: only with --scenario (a recording's noise is in its frames)");
  char magic[8] = {};
  {
    std::ifstream f(a.file, std::ios::binary);
    if (!f) throw cli::InputError(a.file + ": cannot open");
    f.read(magic, sizeof magic);
    if (f.gcount() != static_cast<std::streamsize>(sizeof magic))
      throw cli::InputError(a.file + ": offset 0: not a rins recording or link capture (shorter than 8 bytes)");
  }
  const bool is_rec = std::memcmp(magic, rec::kMagic, sizeof magic) == 0;
  const bool is_cap = std::memcmp(magic, host::kCaptureMagic, sizeof magic) == 0;
  if (!is_rec && !is_cap)
    throw cli::InputError(a.file +
                          ": offset 0: not a rins recording (RINSREC) or link capture (RINSLNK1): unknown magic");
  if (a.increments && !is_rec) throw cli::InputError(a.file + ": --increments needs a recording (RINSREC)");
  CsvOut out(a.out);
  if (a.increments) export_recording_increments(a, &out);
  else if (is_rec) export_recording(a, &out);
  else export_capture(a, &out);
}

void setup(CLI::App& sub) {
  static ExportArgs args;  // one per process, outlives the app
  ExportArgs* a = &args;
  sub.add_option("file", a->file, "recording (.rec) or link capture (rins record FILE)");
  sub.add_option("--out", a->out, "CSV file ('-' = stdout) [-]");
  sub.add_option("--decimate", a->decimate, "every N-th frame (recording: frame index divisible by N) or telemetry message [1]");
  sub.add_option("--from-s", a->from_s, "first time stamp to export, s (recording: scenario time; capture: board time)");
  sub.add_option("--to-s", a->to_s, "last time stamp to export, s");
  sub.add_flag("--increments", a->increments,
               "write the increment log of --imu-csv (t_s, dtheta_rad, dv_mps; FOG delay aligned) instead of frames");
  sub.add_option("--rate-hz", a->rate_hz, "--increments: rows per second, 50 .. frame rate, dividing it [frame rate]");
  sub.add_option("--scenario", a->scenario, "--increments from frames synthesized for this scenario (its timeline)");
  sub.add_option("--seed", a->seed, "--scenario: noise seed [the scenario's]")->each([a](const std::string&) { a->seed_given = true; });
  sub.add_flag("--noise-free", a->noise_free, "--scenario: every [noise] value 0 (the quantisation of [board] stays)");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("export", "Write a recording or a link capture as CSV", &setup);

}  // namespace
