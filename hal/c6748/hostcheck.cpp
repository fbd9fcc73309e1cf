// Host syntax/interface check of the C6748 port (RINS_C6748_HOSTCHECK): the stand-ins for the CPU
// control registers, so that board_c6748.cpp compiles and links into a host object library that is
// never run. It proves the port implements every hal::Board peripheral and is valid C++14.
#include "c6748_cpu.h"

namespace rins {
namespace c6748 {
namespace hostcheck {
volatile std::uint32_t TSCL = 0, TSCH = 0, IER = 0, ICR = 0, ISTP = 0, CSR = 0;
}
}  // namespace c6748
}  // namespace rins
