// rins-emu export: a recording (.rec, docs/recording-format.md) as CSV, one row per 4 kHz frame, or
// a link capture (`rins record FILE`, host/src/link_capture.h) as the telemetry CSV of
// `rins record --csv`. The file kind comes from its magic. Damage is reported after the good rows
// are written (exit 2, the first damaged offset named), like rins-emu inspect.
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
#include "emu/recording.h"
#include "link_capture.h"

namespace {

using namespace rins;
using namespace rins::emu;

struct ExportArgs {
  std::string file, out = "-";
  long decimate = 1;
  double from_s = -INFINITY, to_s = INFINITY;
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

void export_recording(const ExportArgs& a, CsvOut* out) {
  std::unique_ptr<RecordingReader> r;
  try {
    r = std::make_unique<RecordingReader>(a.file);
  } catch (const RecordingError& e) {
    throw cli::InputError(a.file + ": offset " + std::to_string(e.offset()) + ": " + e.what());
  }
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
  CsvOut out(a.out);
  if (is_rec) export_recording(a, &out);
  else export_capture(a, &out);
}

void setup(CLI::App& sub) {
  static ExportArgs args;  // one per process, outlives the app
  ExportArgs* a = &args;
  sub.add_option("file", a->file, "recording (.rec) or link capture (rins record FILE)")->required();
  sub.add_option("--out", a->out, "CSV file ('-' = stdout) [-]");
  sub.add_option("--decimate", a->decimate, "every N-th frame (recording: frame index divisible by N) or telemetry message [1]");
  sub.add_option("--from-s", a->from_s, "first time stamp to export, s (recording: scenario time; capture: board time)");
  sub.add_option("--to-s", a->to_s, "last time stamp to export, s");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("export", "Write a recording or a link capture as CSV", &setup);

}  // namespace
