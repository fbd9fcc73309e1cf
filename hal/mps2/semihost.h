// ARM semihosting (ARM "Semihosting for AArch32 and AArch64", v2) for the Cortex-M7 port: the
// debugger (here QEMU with -semihosting-config enable=on,target=native) performs file I/O on the host
// for the target. Used as the frame source (a recording file), as the result sink and to exit with a
// status that ctest can check. Every call is a `bkpt 0xab` with r0 = operation, r1 = parameter block.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace mps2 {
namespace semihost {

enum OpenMode : std::uint32_t { kReadBinary = 1u, kWriteBinary = 5u, kAppendBinary = 9u };

// Returns a handle >= 0, or -1 on failure.
int open(const char* path, OpenMode mode);
int close(int handle);
// Reads up to len bytes; returns the number of bytes read (0 at end of file), or -1 on error.
long read(int handle, void* buf, std::size_t len);
// Moves the file position to byte pos (from the start); returns true on success.
bool seek(int handle, std::uint32_t pos);
// Writes len bytes; returns true when all were written.
bool write(int handle, const void* buf, std::size_t len);
// Length of an open file in bytes, or -1.
long file_length(int handle);
// Writes a NUL-terminated string to the debugger console (QEMU: its stderr/stdout).
void write0(const char* s);
// Copies the command line given with -semihosting-config ...,arg=... into buf (NUL-terminated);
// returns false when the debugger has none or it does not fit.
bool get_cmdline(char* buf, std::size_t len);
// Ends the program: SYS_EXIT_EXTENDED with ADP_Stopped_ApplicationExit and the status (QEMU exits
// with that status). Does not return.
[[noreturn]] void exit(int status);

}  // namespace semihost
}  // namespace mps2
}  // namespace rins
