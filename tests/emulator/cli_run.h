// Runs `rins-emu ARGS` (RINS_EMU_BIN) through the shell, stdout and stderr captured together.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

namespace rins_test {

struct CmdResult {
  int status;       // exit status (-1: killed)
  std::string out;  // stdout + stderr
};

// tmp_base: a per-process path prefix for the capture file.
inline CmdResult run_emu(const std::string& bin, const std::string& tmp_base, const std::string& args) {
  const std::string outf = tmp_base + ".out";
  // Under ASan the child is leak-checked too: a leak turns its exit status into 1.
  const int rc = std::system((bin + " " + args + " > " + outf + " 2>&1").c_str());
  std::ifstream f(outf);
  CmdResult r{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, std::string(std::istreambuf_iterator<char>(f), {})};
  std::remove(outf.c_str());
  return r;
}

}  // namespace rins_test
