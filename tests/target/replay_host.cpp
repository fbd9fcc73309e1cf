// rins-replay-host: the host build of the target replay (targets/replay/replay.cpp: app::Firmware on
// the hal/replay board, the same sources the Cortex-M7 image runs) with stdio as the frame source and
// result sink and no CPU time stamp (the board's clock moves by the data's 200 Hz edges only). Its
// output file is compared with the QEMU run's by tests/target/compare_results.py.
// Usage: rins-replay-host IN.rec OUT.bin [CONFIG.bin]   exit 0 ok, 2 bad arguments/files, 1 replay error
#include <cstdint>
#include <cstdio>

#include "replay.h"

namespace {
struct Files {
  std::FILE* in;
  std::FILE* out;
  std::FILE* cfg;
};
std::size_t read_in(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  std::FILE* f = static_cast<Files*>(ctx)->in;
  if (off > 0x7FFFFFFFull || std::fseek(f, static_cast<long>(off), SEEK_SET) != 0) return 0;
  return std::fread(buf, 1, len, f);
}
std::size_t read_cfg(void* ctx, std::uint8_t* buf, std::size_t len) {
  std::FILE* f = static_cast<Files*>(ctx)->cfg;
  return f == nullptr ? 0u : std::fread(buf, 1, len, f);
}
bool write_out(void* ctx, const void* buf, std::size_t len) {
  return std::fwrite(buf, 1, len, static_cast<Files*>(ctx)->out) == len;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4) {
    std::fprintf(stderr, "usage: rins-replay-host IN.rec OUT.bin [CONFIG.bin]\n");
    return 2;
  }
  Files f{std::fopen(argv[1], "rb"), std::fopen(argv[2], "wb"), argc == 4 ? std::fopen(argv[3], "rb") : nullptr};
  if (f.in == nullptr || f.out == nullptr || (argc == 4 && f.cfg == nullptr)) {
    std::fprintf(stderr, "rins-replay-host: cannot open %s\n",
                 f.in == nullptr ? argv[1] : f.out == nullptr ? argv[2] : argv[3]);
    return 2;
  }
  rins::replay::Io io = {&read_in, &read_cfg, &write_out, nullptr, &f, 480000000u, 1u, 1u};
  rins::replay::SummaryRecord sum;
  const rins::replay::RunStatus st = rins::replay::run(io, &sum);
  const bool wrote = std::fwrite(&sum, sizeof sum, 1, f.out) == 1;
  std::fclose(f.in);
  if (f.cfg != nullptr) std::fclose(f.cfg);
  const bool closed = std::fclose(f.out) == 0;
  std::printf("replay-host: status %d cycles %u frames %u bad_frames %u final_mode %u stages_done %u "
              "selfcal_finished %u\n",
              static_cast<int>(st), sum.cycles, sum.frames, sum.bad_frames, sum.final_mode, sum.stages_done,
              sum.selfcal_finished);
  return (st == rins::replay::RunStatus::kOk && wrote && closed) ? 0 : 1;
}
