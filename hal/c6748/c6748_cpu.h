// C674x CPU control registers and instructions the port needs, via the TI compiler's interfaces
// (<c6x.h>: TSCL/TSCH, IER, ICR, ISTP, CSR as `cregister` variables; _disable_interrupts /
// _restore_interrupts intrinsics; asm(" IDLE")).
//
// RINS_C6748_HOSTCHECK: the host compiler compiles hal/c6748 for a syntax/interface check only
// (tests: target_c6748_hostcheck). Then these become plain variables and no-ops; that object is never
// linked into anything that runs.
#pragma once

#include <cstdint>

#if defined(__TI_COMPILER_VERSION__)
#include <c6x.h>
#define RINS_C6X_INTERRUPT interrupt
namespace rins {
namespace c6748 {
inline std::uint32_t tscl() { return TSCL; }
inline std::uint32_t tsch() { return TSCH; }
inline void tsc_start() { TSCL = 0u; }  // any write starts the free-running counter
inline void ier_set(std::uint32_t bits) { IER |= bits; }
inline void ier_clear(std::uint32_t bits) { IER &= ~bits; }
inline void icr_write(std::uint32_t bits) { ICR = bits; }
inline void istp_write(std::uint32_t addr) { ISTP = addr; }
inline void gie_enable() { CSR |= 1u; }
inline std::uint32_t irq_disable() { return _disable_interrupts(); }
inline void irq_restore(std::uint32_t state) { _restore_interrupts(state); }
inline void idle() { asm(" IDLE"); }
}  // namespace c6748
}  // namespace rins
#elif defined(RINS_C6748_HOSTCHECK)
#define RINS_C6X_INTERRUPT
namespace rins {
namespace c6748 {
namespace hostcheck {
extern volatile std::uint32_t TSCL, TSCH, IER, ICR, ISTP, CSR;
}
inline std::uint32_t tscl() { return hostcheck::TSCL; }
inline std::uint32_t tsch() { return hostcheck::TSCH; }
inline void tsc_start() { hostcheck::TSCL = 0u; }
inline void ier_set(std::uint32_t bits) { hostcheck::IER = hostcheck::IER | bits; }
inline void ier_clear(std::uint32_t bits) { hostcheck::IER = hostcheck::IER & ~bits; }
inline void icr_write(std::uint32_t bits) { hostcheck::ICR = bits; }
inline void istp_write(std::uint32_t addr) { hostcheck::ISTP = addr; }
inline void gie_enable() { hostcheck::CSR = hostcheck::CSR | 1u; }
inline std::uint32_t irq_disable() { return 0u; }
inline void irq_restore(std::uint32_t) {}
inline void idle() {}
}  // namespace c6748
}  // namespace rins
#else
#error "hal/c6748 needs TI's cl6x (or RINS_C6748_HOSTCHECK for the host syntax check)"
#endif
