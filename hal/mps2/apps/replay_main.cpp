// Cortex-M7 replay image (rins-m7-replay.elf): runs the firmware's cycle processing
// (hal/mps2/replay) on a recording read through semihosting and writes the per-cycle results and the
// timing summary through semihosting. Run by tests/target (agreement with the host build) and
// tests/timing (instruction-count budget):
//   qemu-system-arm -machine mps2-an500 -nographic -monitor none -serial none
//     -semihosting-config enable=on,target=native,arg=replay,arg=IN.rec,arg=OUT.bin
//     -icount shift=6,sleep=off -kernel rins-m7-replay.elf
// Exit status: 0 ok, 2 bad arguments or files, 1 replay error (bad header, short file, write error).
#include <cstring>

#include "clock.h"
#include "console.h"
#include "replay/replay.h"
#include "semihost.h"
#include "startup.h"

namespace {

namespace sh = rins::mps2::semihost;

struct Files {
  int in;
  int out;
};
Files g_files = {-1, -1};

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
  char* argv[4] = {nullptr, nullptr, nullptr, nullptr};
  const int argc = sh::get_cmdline(g_cmdline, sizeof g_cmdline) ? split(g_cmdline, argv, 4) : 0;
  if (argc != 3) {
    con.str("usage: replay IN.rec OUT.bin (semihosting arguments)\n");
    con.flush();
    return 2;
  }
  g_files.in = sh::open(argv[1], sh::kReadBinary);
  g_files.out = sh::open(argv[2], sh::kWriteBinary);
  if (g_files.in < 0 || g_files.out < 0) {
    con.str("replay: cannot open ").str(g_files.in < 0 ? argv[1] : argv[2]).str("\n");
    con.flush();
    return 2;
  }
  rins::mps2::stamp_start();
  rins::replay::Io io = {&read_in, &write_out, &rins::mps2::stamp, &g_files};
  rins::replay::SummaryRecord sum;
  const rins::replay::RunStatus st = rins::replay::run(io, &sum);
  sum.stack_peak_bytes = rins::mps2::stack_peak_bytes();
  const bool wrote = sh::write(g_files.out, &sum, sizeof sum);
  sh::close(g_files.in);
  sh::close(g_files.out);

  con.str("replay: status ").u64(static_cast<unsigned>(st)).str(" cycles ").u64(sum.cycles)
      .str(" frames ").u64(sum.frames).str(" bad_frames ").u64(sum.bad_frames)
      .str(" stack_peak ").u64(sum.stack_peak_bytes).str(" B\n");
  static const char* const kNames[rins::replay::kNumStages] = {
      "ingest", "frontend", "comp", "mech", "filter_isr", "filter_slice", "cycle", "frame"};
  for (int i = 0; i < static_cast<int>(rins::replay::kNumStages); ++i) {
    con.str("timing ").str(kNames[i]).str(" worst_ticks ").u64(sum.stage[i].worst_ticks)
        .str(" at ").u64(sum.stage[i].worst_cycle).str(" total_ticks ").u64(sum.stage[i].total_ticks)
        .str("\n");
    con.flush();
  }
  return (st == rins::replay::RunStatus::kOk && wrote) ? 0 : 1;
}
