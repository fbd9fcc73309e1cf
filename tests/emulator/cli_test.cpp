// rins-emu generate / inspect / run: exit statuses (0 ok, 1 failed write, 2 bad input, 3 damaged input),
// messages with file/line/offset, no partial output files.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/crc32.h"
#include "common/recording.h"
#include "cli_run.h"

namespace {
const std::string kBin = RINS_EMU_BIN;
const std::string kScn = std::string(RINS_SOURCE_DIR) + "/scenarios/";
const std::string kTmp = ::testing::TempDir() + "emu_cli_" + std::to_string(::getpid());

using rins_test::CmdResult;
CmdResult run(const std::string& args) { return rins_test::run_emu(kBin, kTmp, args); }
std::vector<char> bytes(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(f), {});
}
}  // namespace

TEST(Cli, HelpWorks) {
  EXPECT_EQ(run("--help").status, 0);
  const CmdResult g = run("generate --help");
  EXPECT_EQ(g.status, 0);
  EXPECT_NE(g.out.find("--duration-s"), std::string::npos);
  EXPECT_NE(g.out.find("--seed"), std::string::npos);
  EXPECT_EQ(run("inspect --help").status, 0);
}

TEST(Cli, GenerateAndInspect) {
  const std::string rec = kTmp + "_a.rec";
  const CmdResult g = run("generate --scenario " + kScn + "short-static.toml --out " + rec + " --duration-s 2 --seed 3");
  ASSERT_EQ(g.status, 0) << g.out;
  EXPECT_NE(g.out.find("8000 frames"), std::string::npos) << g.out;
  const CmdResult i = run("inspect " + rec + " --check-frames");
  EXPECT_EQ(i.status, 0) << i.out;
  EXPECT_NE(i.out.find("frames               8000"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("duration             2.000000 s"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("seed                 3"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("frames failing check 0"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("damage               0 range(s)"), std::string::npos) << i.out;
  // Same seed: identical file; the scenario's own seed (7) gives another.
  const std::string rec2 = kTmp + "_b.rec", rec3 = kTmp + "_c.rec";
  ASSERT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + rec2 + " --duration-s 2 --seed 3").status, 0);
  ASSERT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + rec3 + " --duration-s 2").status, 0);
  EXPECT_TRUE(bytes(rec) == bytes(rec2));
  EXPECT_FALSE(bytes(rec) == bytes(rec3));
  // Damage: flip a byte in the third block; inspect reports its offset and exits 2.
  auto b = bytes(rec);
  const std::size_t off = rins::rec::kFileHeaderBytes + 2 * (rins::rec::kBlockHeaderBytes + 256 * 64);
  b[off + 100] ^= 0x20;
  {
    std::ofstream f(rec2, std::ios::binary);
    f.write(b.data(), static_cast<std::streamsize>(b.size()));
  }
  const CmdResult d = run("inspect " + rec2);
  EXPECT_EQ(d.status, 2) << d.out;
  EXPECT_NE(d.out.find("offset " + std::to_string(off)), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("frames               7744"), std::string::npos) << d.out;  // 8000 - 256
  // Foreign file.
  {
    std::ofstream f(rec3);
    f << "just some text, not a recording at all, long enough to fill a header..........................................................";
  }
  const CmdResult fgn = run("inspect " + rec3);
  EXPECT_EQ(fgn.status, 2);
  EXPECT_NE(fgn.out.find("offset 0: not a rins recording"), std::string::npos) << fgn.out;
  std::remove(rec.c_str());
  std::remove(rec2.c_str());
  std::remove(rec3.c_str());
}

TEST(Cli, BadInputExitsWithStatus2AndPosition) {
  const CmdResult t = run("generate --scenario " + kScn + "bad-typo.toml --out " + kTmp + "_x.rec");
  EXPECT_EQ(t.status, 2);
  EXPECT_NE(t.out.find("bad-typo.toml:12:1: unknown parameter 'gyro.bais.x'"), std::string::npos) << t.out;
  EXPECT_EQ(run("generate --out " + kTmp + "_x.rec").status, 2);  // missing --scenario
  EXPECT_EQ(run("generate --scenario /nonexistent.toml --out " + kTmp + "_x.rec").status, 2);
  EXPECT_EQ(run("inspect /nonexistent.rec").status, 2);
  std::remove((kTmp + "_x.rec").c_str());
}

namespace {
bool exists(const std::string& p) { return std::ifstream(p).good(); }
}  // namespace

TEST(Cli, CheckFramesExitsWith2OnABadFrame) {
  const std::string rec = kTmp + "_cf.rec", bad = kTmp + "_cf_bad.rec";
  ASSERT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + rec + " --duration-s 1 --quiet").status, 0);
  // Invert one frame's check word and reseal its block (the block CRC covers the payload).
  auto b = bytes(rec);
  const std::size_t blk = rins::rec::kFileHeaderBytes, frame = blk + rins::rec::kBlockHeaderBytes + 5 * 64;
  for (int i = 60; i < 64; ++i) b[frame + static_cast<std::size_t>(i)] = static_cast<char>(~b[frame + static_cast<std::size_t>(i)]);
  const std::size_t payload = 256 * 64;
  std::uint32_t c = rins::crc32_update(0u, b.data() + blk, 20);
  c = rins::crc32_update(c, b.data() + blk + rins::rec::kBlockHeaderBytes, payload);
  for (int i = 0; i < 4; ++i) b[blk + 20 + static_cast<std::size_t>(i)] = static_cast<char>((c >> (8 * i)) & 0xFFu);
  {
    std::ofstream f(bad, std::ios::binary);
    f.write(b.data(), static_cast<std::streamsize>(b.size()));
  }
  EXPECT_EQ(run("inspect " + bad).status, 0);  // the blocks are intact
  const CmdResult i = run("inspect " + bad + " --check-frames");
  EXPECT_EQ(i.status, 2) << i.out;
  EXPECT_NE(i.out.find("frames failing check 1"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find(bad + ": 1 frame(s) fail the frame check"), std::string::npos) << i.out;
  std::remove(rec.c_str());
  std::remove(bad.c_str());
}

TEST(Cli, DegenerateDurationsAreRefused) {
  const std::string zero = kTmp + "_zero.toml";
  {
    std::ofstream f(zero);
    f << "schema = \"rins-scenario/1\"\n[site]\nlatitude_deg = 28.2\nlongitude_deg = 112.99\nheight_m = 50.0\n"
         "[timeline]\ncoarse_alignment_s = 0\nfine_alignment_s = 0\n[path]\ninitial_static_s = 0\nstages = []\n";
  }
  const CmdResult r = run("run --scenario " + zero + " --out " + kTmp + "_zd");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("zero-length scenario"), std::string::npos) << r.out;
  EXPECT_EQ(run("generate --scenario " + zero + " --out " + kTmp + "_z.rec").status, 2);
  EXPECT_FALSE(exists(kTmp + "_z.rec"));
  const CmdResult big = run("run --scenario " + kScn + "short-static.toml --out " + kTmp + "_zd --duration-s 1e300");
  EXPECT_EQ(big.status, 2) << big.out;
  EXPECT_NE(big.out.find("must be 0.005 .. 1e+07 s"), std::string::npos) << big.out;
  EXPECT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + kTmp + "_z.rec --duration-s 1e300").status, 2);
  EXPECT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + kTmp + "_z.rec --duration-s 1e-9").status, 2);
  std::remove(zero.c_str());
}

TEST(Cli, FailedWritesExit1AndLeaveNoPartialFile) {
  // A file-size limit in the child (bash ulimit -f, KiB): writes fail with EFBIG.
  const std::string dir = kTmp + "_lim";
  const CmdResult r = run("run --scenario " + kScn + "short-static.toml --out " + dir + " --duration-s 130 --quiet");
  ASSERT_EQ(r.status, 0) << r.out;  // unlimited: nav.csv is ~20 KiB
  const std::string lim = "bash -c 'ulimit -f 8; " + kBin + " run --scenario " + kScn + "short-static.toml --out " + dir +
                          " --duration-s 130 --quiet' > " + kTmp + ".lim 2>&1";
  const int rc = std::system(lim.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1);
  std::ifstream f(kTmp + ".lim");
  const std::string out((std::istreambuf_iterator<char>(f)), {});
  EXPECT_NE(out.find(dir + "/nav.csv: write failed"), std::string::npos) << out;
  EXPECT_FALSE(exists(dir + "/nav.csv"));  // the earlier run's file is not left looking current
  EXPECT_FALSE(exists(dir + "/nav.csv.tmp"));
  EXPECT_FALSE(exists(dir + "/counters.json"));
  const std::string rec = kTmp + "_lim.rec";
  const int g = std::system(("bash -c 'ulimit -f 100; " + kBin + " generate --scenario " + kScn +
                             "short-static.toml --out " + rec + " --duration-s 2 --quiet' > /dev/null 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(g));
  EXPECT_EQ(WEXITSTATUS(g), 1);
  EXPECT_FALSE(exists(rec));
  EXPECT_FALSE(exists(rec + ".tmp"));
  std::remove((kTmp + ".lim").c_str());
  std::system(("rm -rf " + dir).c_str());
}

TEST(Cli, RunOnADamagedRecordingExits3WithOneWarningLine) {
  const std::string rec = kTmp + "_dmg.rec", dup = kTmp + "_dmg_dup.rec", dir = kTmp + "_dmg";
  ASSERT_EQ(run("generate --scenario " + kScn + "short-static.toml --out " + rec + " --duration-s 20 --quiet").status, 0);
  const CmdResult clean = run("run --scenario " + kScn + "short-static.toml --recording " + rec + " --out " + dir +
                              " --duration-s 20 --quiet");
  EXPECT_EQ(clean.status, 0) << clean.out;
  EXPECT_TRUE(clean.out.empty()) << clean.out;
  // Block 100 twice.
  auto b = bytes(rec);
  const std::size_t blk = rins::rec::kBlockHeaderBytes + 256 * 64, at = rins::rec::kFileHeaderBytes + 100 * blk;
  b.insert(b.begin() + static_cast<std::ptrdiff_t>(at + blk), b.begin() + static_cast<std::ptrdiff_t>(at),
           b.begin() + static_cast<std::ptrdiff_t>(at + blk));
  {
    std::ofstream f(dup, std::ios::binary);
    f.write(b.data(), static_cast<std::streamsize>(b.size()));
  }
  const CmdResult d = run("run --scenario " + kScn + "short-static.toml --recording " + dup + " --out " + dir +
                          " --duration-s 20 --quiet");
  EXPECT_EQ(d.status, 3) << d.out;
  EXPECT_EQ(std::count(d.out.begin(), d.out.end(), '\n'), 1) << d.out;
  EXPECT_NE(d.out.find("rins-emu: warning: " + dir + ": the run completed on damaged input: "), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("duplicate 256, lag 1"), std::string::npos) << d.out;
  std::ifstream cj(dir + "/counters.json");
  const std::string c((std::istreambuf_iterator<char>(cj)), {});
  EXPECT_NE(c.find("\"damaged\": true"), std::string::npos);
  EXPECT_NE(c.find("\"duplicate\": {\"count\": 256, \"first_s\": 6.4"), std::string::npos) << c;
  EXPECT_TRUE(exists(dir + "/nav.csv"));
  std::remove(rec.c_str());
  std::remove(dup.c_str());
  std::system(("rm -rf " + dir).c_str());
}
