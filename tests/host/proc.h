// Runs the real binaries (build/bin/rins, rins-emu) for CLI and end-to-end tests.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

namespace rins::host::test {

struct ProcResult {
  int status = -1;
  std::string out;  // stdout + stderr
};

inline ProcResult run(const std::string& cmd) {
  ProcResult r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// `rins-emu hil` in the background on an ephemeral port; killed (SIGTERM) on destruction.
struct HilProcess {
  pid_t pid = -1;
  int port = 0;
  std::string log;
  HilProcess(const std::string& exe, const std::string& args, const std::string& log_path) : log(log_path) {
    pid = ::fork();
    if (pid == 0) {
      const std::string cmd = "exec " + exe + " hil --listen 127.0.0.1:0 " + args + " >" + log_path + " 2>&1";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    for (int i = 0; i < 300 && port == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::ifstream f(log_path);
      const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      const std::string tag = "listening on 127.0.0.1:";
      const auto at = text.find(tag);
      if (at != std::string::npos) port = std::atoi(text.c_str() + at + tag.size());
    }
  }
  ~HilProcess() {
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      int st;
      ::waitpid(pid, &st, 0);
    }
  }
  std::string link() const { return "tcp://127.0.0.1:" + std::to_string(port); }
};

}  // namespace rins::host::test
