// Cortex-M7 replay image (rins-m7-replay.elf): app::Firmware on the replay board (hal/replay) over a
// recording read through semihosting (targets/replay); writes the per-cycle results, the
// self-calibration result and the per-mode/per-stage timing summary through semihosting. Run by
// tests/target (agreement with the host build) and tests/timing (instruction-count budget):
//   qemu-system-arm -machine mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none
//     -semihosting-config enable=on,target=native,arg=replay,arg=IN.rec,arg=OUT.bin[,arg=CONFIG.bin]
//     -icount shift=6,sleep=off -kernel rins-m7-replay.elf
// CONFIG.bin (a ReplayConfig) is needed for a rins-emu recording only.
// The board's cycle counter models the 480 MHz Cortex-M7 at CPI 1.5 from the SysTick time stamp
// under -icount shift=6 (one 40 ns tick = 0.625 instructions = 0.9375 cycles).
// Exit status: 0 ok, 2 bad arguments or files, 1 replay error (bad header, short file, write error).
#include <cstring>

#include "clock.h"
#include "console.h"
#include "replay.h"
#include "semihost.h"
#include "startup.h"

namespace {

namespace sh = rins::mps2::semihost;

struct Files {
  int in;
  int out;
  int cfg;
};
Files g_files = {-1, -1, -1};

// Random access through SYS_SEEK + SYS_READ; the position is cached so that sequential reads (the
// common case) need no seek.
std::uint64_t g_pos = ~0ull;
std::size_t read_in(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  Files* f = static_cast<Files*>(ctx);
  if (off > 0xFFFFFFFFull) return 0;
  if (off != g_pos && !sh::seek(f->in, static_cast<std::uint32_t>(off))) return 0;
  const long n = sh::read(f->in, buf, len);
  if (n < 0) {
    g_pos = ~0ull;
    return 0;
  }
  g_pos = off + static_cast<std::uint64_t>(n);
  return static_cast<std::size_t>(n);
}
std::size_t read_cfg(void* ctx, std::uint8_t* buf, std::size_t len) {
  Files* f = static_cast<Files*>(ctx);
  if (f->cfg < 0) return 0;
  const long n = sh::read(f->cfg, buf, len);
  return n < 0 ? 0u : static_cast<std::size_t>(n);
}
bool write_out(void* ctx, const void* buf, std::size_t len) {
  return sh::write(static_cast<Files*>(ctx)->out, buf, len);
}

char g_cmdline[512];

// Splits the command line in place; returns the number of words (at most max_words).
int split(char* s, char** words, int max_words) {
  int n = 0;
  for (int i = 0; s[i] != '\0' && i < 511 && n < max_words; ++i) {
    if (s[i] == ' ') {
      s[i] = '\0';
    } else if (i == 0 || s[i - 1] == '\0') {
      words[n++] = &s[i];
    }
  }
  return n;
}

}  // namespace

int main() {
  rins::mps2::uart_init();
  rins::mps2::Console con(true);
  char* argv[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
  const int argc = sh::get_cmdline(g_cmdline, sizeof g_cmdline) ? split(g_cmdline, argv, 5) : 0;
  if (argc != 3 && argc != 4) {
    con.str("usage: replay IN.rec OUT.bin [CONFIG.bin] (semihosting arguments)\n");
    con.flush();
    return 2;
  }
  g_files.in = sh::open(argv[1], sh::kReadBinary);
  g_files.out = sh::open(argv[2], sh::kWriteBinary);
  if (argc == 4) g_files.cfg = sh::open(argv[3], sh::kReadBinary);
  if (g_files.in < 0 || g_files.out < 0 || (argc == 4 && g_files.cfg < 0)) {
    con.str("replay: cannot open ").str(g_files.in < 0 ? argv[1] : g_files.out < 0 ? argv[2] : argv[3]).str("\n");
    con.flush();
    return 2;
  }
  rins::mps2::stamp_start();
  rins::replay::Io io = {&read_in, &read_cfg, &write_out, &rins::mps2::stamp, &g_files, 480000000u, 15u, 16u};
  rins::replay::SummaryRecord sum;
  const rins::replay::RunStatus st = rins::replay::run(io, &sum);
  sum.stack_peak_bytes = rins::mps2::stack_peak_bytes();
  const bool wrote = sh::write(g_files.out, &sum, sizeof sum);
  sh::close(g_files.in);
  sh::close(g_files.out);
  if (g_files.cfg >= 0) sh::close(g_files.cfg);

  con.str("replay: status ").u64(static_cast<unsigned>(st)).str(" cycles ").u64(sum.cycles)
      .str(" frames ").u64(sum.frames).str(" bad_frames ").u64(sum.bad_frames).str(" final_mode ")
      .u64(sum.final_mode).str(" stages_done ").u64(sum.stages_done).str(" selfcal_finished ")
      .u64(sum.selfcal_finished).str(" stack_peak ").u64(sum.stack_peak_bytes).str(" B\n");
  con.flush();
  static const char* const kModes[rins::replay::kNumModes] = {"boot", "coarse", "fine", "selfcal", "nav", "fault"};
  for (int m = 0; m < rins::replay::kNumModes; ++m) {
    if (sum.mode_cycles[m] == 0u) continue;
    const rins::replay::StageTiming& c = sum.stage[m][rins::replay::kStageCycle];
    con.str("timing ").str(kModes[m]).str(" cycles ").u64(sum.mode_cycles[m]).str(" worst_ticks ")
        .u64(c.worst_ticks).str(" at ").u64(c.worst_cycle).str(" total_ticks ").u64(c.total_ticks).str("\n");
    con.flush();
  }
  return (st == rins::replay::RunStatus::kOk && wrote) ? 0 : 1;
}
