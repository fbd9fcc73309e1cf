// rins-emu generate / inspect: exit statuses (0 ok, 2 bad input), messages with file/line/offset.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/recording.h"

namespace {
const std::string kBin = RINS_EMU_BIN;
const std::string kScn = std::string(RINS_SOURCE_DIR) + "/scenarios/";
const std::string kTmp = ::testing::TempDir() + "emu_cli_" + std::to_string(::getpid());

struct CmdResult {
  int status;
  std::string out;
};
CmdResult run(const std::string& args) {
  const std::string outf = kTmp + ".out";
  // Under ASan the child is leak-checked too: a leak turns its exit status into 1.
  const int rc = std::system((kBin + " " + args + " > " + outf + " 2>&1").c_str());
  std::ifstream f(outf);
  CmdResult r{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, std::string(std::istreambuf_iterator<char>(f), {})};
  std::remove(outf.c_str());
  return r;
}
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
