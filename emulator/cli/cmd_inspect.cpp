// rins-emu inspect: header fields, frame count, duration and damage report of a recording.
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "common/fpga_frame.h"
#include "common/units.h"
#include "emu/recording.h"

namespace {

using namespace rins::emu;

struct InspectArgs {
  std::string file;
  bool check_frames = false;
};

void run(const InspectArgs& a) {
  std::unique_ptr<RecordingReader> r;
  try {
    r = std::make_unique<RecordingReader>(a.file);
  } catch (const RecordingError& e) {
    throw cli::InputError(e.what());
  }
  const rins::rec::FileHeader& h = r->header();
  std::printf("file                 %s (%" PRIu64 " bytes)\n", a.file.c_str(), r->file_bytes());
  std::printf("version              %u\n", h.version);
  std::printf("incompat_flags       0x%08x\n", h.incompat_flags);
  std::printf("compat_flags         0x%08x%s%s\n", h.compat_flags,
              (h.compat_flags & rins::rec::kCompatSynthetic) ? " synthetic" : "",
              (h.compat_flags & rins::rec::kCompatBoard) ? " board" : "");
  std::printf("frame_rate_hz        %u\n", h.frame_rate_hz);
  std::printf("nav_rate_hz          %u\n", h.nav_rate_hz);
  std::printf("frames_per_block     %u\n", h.max_frames_per_block);
  std::printf("fog_lsb              %.12g rad (%.6g arcsec)\n", h.fog_lsb_rad, h.fog_lsb_rad / rins::units::kArcsec_rad);
  std::printf("fog_delay            %.6g ms\n", h.fog_delay_s * 1e3);
  std::printf("piga_lsb             %.12g m/s\n", h.piga_lsb_mps);
  std::printf("piga_counter_bits    %u\n", h.piga_counter_bits);
  std::printf("encoder_bits         %u\n", h.encoder_bits);
  std::printf("encoder_latency      %.6g us\n", h.encoder_latency_s * 1e6);
  std::printf("outer_axis           base %s\n", h.outer_axis == 0 ? "x (East)" : "y (North)");
  std::printf("site                 lat %.9f deg, lon %.9f deg, h %.3f m\n", h.latitude_rad / rins::units::kDeg_rad,
              h.longitude_rad / rins::units::kDeg_rad, h.height_m);
  std::printf("scenario_digest      %08x\n", h.scenario_digest);
  std::printf("seed                 %" PRIu64 "\n", h.seed);
  std::printf("first_frame_time     %.9g s\n", h.first_frame_time_s);
  std::uint8_t f[rins::kFrameBytes];
  std::uint64_t bad_frames = 0, last_index = 0;
  bool any = false;
  rins::FpgaFrame ff;
  while (r->next(f)) {
    any = true;
    last_index = r->frame_index();
    if (a.check_frames && rins::decode_frame(f, &ff) != rins::FrameDecode::kOk) ++bad_frames;
  }
  const double period = h.frame_rate_hz ? 1.0 / h.frame_rate_hz : 0.0;
  std::printf("frames               %" PRIu64 "\n", r->frames_read());
  std::printf("duration             %.6f s\n", static_cast<double>(r->frames_read()) * period);
  if (any)
    std::printf("time span            %.6f .. %.6f s\n", h.first_frame_time_s,
                h.first_frame_time_s + static_cast<double>(last_index) * period);
  if (a.check_frames) std::printf("frames failing check %" PRIu64 "\n", bad_frames);
  std::printf("damage               %zu range(s)\n", r->damage().size());
  for (const auto& d : r->damage())
    std::printf("  %-10s bytes %" PRIu64 " .. %" PRIu64 " (%" PRIu64 " bytes), frames lost %" PRIu64 "\n",
                rins::rec::damage_kind_text(d.kind), d.begin_offset, d.end_offset, d.end_offset - d.begin_offset,
                d.frames_lost);
  std::fflush(stdout);
  if (bad_frames > 0u)
    throw cli::InputError(a.file + ": " + std::to_string(bad_frames) + " frame(s) fail the frame check (sync, seq tail or check word)" +
                          (r->damage().empty() ? std::string() : "; " + std::to_string(r->damage().size()) + " damaged range(s)"));
  if (!r->damage().empty()) {
    const auto& d = r->damage().front();
    throw cli::InputError(a.file + ": offset " + std::to_string(d.begin_offset) + ": " +
                          rins::rec::damage_kind_text(d.kind) + " (" + std::to_string(r->damage().size()) +
                          " damaged range(s); good blocks were read)");
  }
}

void setup(CLI::App& sub) {
  static InspectArgs args;
  InspectArgs* a = &args;
  sub.add_option("file", a->file, "recording file")->required();
  sub.add_flag("--check-frames", a->check_frames, "also validate every frame's sync, seq tail and check word");
  sub.callback([a] { run(*a); });
}

rins::emu::cli::RegisterCommand reg("inspect",
                                    "Show a recording's header, frame count, duration and damage (exit 2 if damaged or a frame is bad)",
                                    &setup);

}  // namespace
