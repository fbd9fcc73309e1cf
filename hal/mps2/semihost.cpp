#include "semihost.h"

namespace rins {
namespace mps2 {
namespace semihost {
namespace {

enum Op : std::uint32_t {
  kSysOpen = 0x01u,
  kSysClose = 0x02u,
  kSysWrite0 = 0x04u,
  kSysWrite = 0x05u,
  kSysRead = 0x06u,
  kSysSeek = 0x0Au,
  kSysFlen = 0x0Cu,
  kSysGetCmdline = 0x15u,
  kSysExit = 0x18u,
  kSysExitExtended = 0x20u,
};
constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026u;

std::uint32_t call(std::uint32_t op, const void* arg) {
  register std::uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

std::size_t length(const char* s) {
  std::size_t n = 0;
  while (s[n] != '\0' && n < 4096u) ++n;
  return n;
}

}  // namespace

int open(const char* path, OpenMode mode) {
  const std::uint32_t block[3] = {reinterpret_cast<std::uintptr_t>(path), mode,
                                  static_cast<std::uint32_t>(length(path))};
  return static_cast<int>(call(kSysOpen, block));
}

int close(int handle) {
  const std::uint32_t block[1] = {static_cast<std::uint32_t>(handle)};
  return static_cast<int>(call(kSysClose, block));
}

long read(int handle, void* buf, std::size_t len) {
  const std::uint32_t block[3] = {static_cast<std::uint32_t>(handle),
                                  reinterpret_cast<std::uintptr_t>(buf),
                                  static_cast<std::uint32_t>(len)};
  const std::uint32_t not_read = call(kSysRead, block);
  if (not_read > len) return -1;
  return static_cast<long>(len - not_read);
}

bool write(int handle, const void* buf, std::size_t len) {
  const std::uint32_t block[3] = {static_cast<std::uint32_t>(handle),
                                  reinterpret_cast<std::uintptr_t>(buf),
                                  static_cast<std::uint32_t>(len)};
  return call(kSysWrite, block) == 0u;
}

bool seek(int handle, std::uint32_t pos) {
  const std::uint32_t block[2] = {static_cast<std::uint32_t>(handle), pos};
  return call(kSysSeek, block) == 0u;
}

long file_length(int handle) {
  const std::uint32_t block[1] = {static_cast<std::uint32_t>(handle)};
  return static_cast<long>(static_cast<std::int32_t>(call(kSysFlen, block)));
}

void write0(const char* s) { call(kSysWrite0, s); }

bool get_cmdline(char* buf, std::size_t len) {
  std::uint32_t block[2] = {reinterpret_cast<std::uintptr_t>(buf), static_cast<std::uint32_t>(len)};
  return call(kSysGetCmdline, block) == 0u;
}

void exit(int status) {
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, static_cast<std::uint32_t>(status)};
  call(kSysExitExtended, block);
  // A debugger without the extended call: the plain exit reports only success/failure.
  call(kSysExit, reinterpret_cast<const void*>(
                     static_cast<std::uintptr_t>(status == 0 ? kAdpStoppedApplicationExit : 0x20023u)));
  for (;;) {
    __asm__ volatile("wfi");
  }
}

}  // namespace semihost
}  // namespace mps2
}  // namespace rins
