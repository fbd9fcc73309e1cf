// TI TMS320C6748 registers used by the rins navigation-board port (hal/c6748). Addresses are the
// DSP's view from the C6748 Technical Reference Manual (TI SPRUH79, "Memory Map Summary" and the
// peripheral chapters) and the C6748 data manual (SPRS590, "DSP Interrupt Map"); the chapter is given
// per block. No value here has been verified on hardware by this project (no board, no TI compiler on
// the development machines): docs/target.md lists what to check on the first bring-up.
#pragma once

#include <cstdint>

namespace rins {
namespace c6748 {

inline volatile std::uint32_t& reg32(std::uint32_t addr) {
  return *reinterpret_cast<volatile std::uint32_t*>(static_cast<std::uintptr_t>(addr));
}
inline volatile std::uint16_t& reg16(std::uint32_t addr) {
  return *reinterpret_cast<volatile std::uint16_t*>(static_cast<std::uintptr_t>(addr));
}

// ---- Clocks (board configuration: PLL0 at 456 MHz CPU clock) -----------------------------------
constexpr std::uint32_t kCpuHz = 456000000u;         // PLL0_SYSCLK1 (DSP)
constexpr std::uint32_t kSysclk2Hz = kCpuHz / 2u;    // PLL0_SYSCLK2: UART1/2, SPI1, GPIO (fixed /2)
constexpr std::uint32_t kEmifaClkHz = 100000000u;    // PLL0_SYSCLK3 as set by the boot loader (board)
constexpr std::uint32_t kAuxClkHz = 24000000u;       // oscillator: Timer64P0/P1 clock source

// ---- SYSCFG0 (TRM ch. 11 "System Configuration Module") ------------------------------------------
constexpr std::uint32_t kSyscfg0 = 0x01C14000u;
constexpr std::uint32_t kKick0R = kSyscfg0 + 0x038u;   // write kKick0Unlock to unlock SYSCFG
constexpr std::uint32_t kKick1R = kSyscfg0 + 0x03Cu;
constexpr std::uint32_t kKick0Unlock = 0x83E70B13u;
constexpr std::uint32_t kKick1Unlock = 0x95A4F1E0u;
constexpr std::uint32_t kPinmux0 = kSyscfg0 + 0x120u;  // PINMUXn = kPinmux0 + 4 n, n = 0..19

// ---- PSC0 / PSC1 (TRM ch. 9 "Power and Sleep Controller") -----------------------------------------
constexpr std::uint32_t kPsc0 = 0x01C10000u;
constexpr std::uint32_t kPsc1 = 0x01E27000u;
constexpr std::uint32_t kPscPtcmd = 0x120u;     // power transition command (GO0 = bit0)
constexpr std::uint32_t kPscPtstat = 0x128u;    // power transition status (GOSTAT0 = bit0)
constexpr std::uint32_t kPscMdstat0 = 0x800u;   // MDSTATn = +4 n; STATE = bits 5:0
constexpr std::uint32_t kPscMdctl0 = 0xA00u;    // MDCTLn  = +4 n; NEXT  = bits 2:0
constexpr std::uint32_t kPscEnable = 0x3u;
// Local PSC module numbers.
constexpr int kLpscEmifa = 3;   // PSC0
constexpr int kLpscGpio = 3;    // PSC1
constexpr int kLpscSpi1 = 10;   // PSC1
constexpr int kLpscUart2 = 13;  // PSC1

// ---- EMIFA (TRM ch. 20 "External Memory Interface A") ----------------------------------------------
constexpr std::uint32_t kEmifaCtrl = 0x68000000u;
constexpr std::uint32_t kEmifaAwcc = kEmifaCtrl + 0x04u;    // async wait cycle configuration
constexpr std::uint32_t kEmifaCe2cfg = kEmifaCtrl + 0x10u;  // CS2 async configuration
constexpr std::uint32_t kEmifaCs2Data = 0x60000000u;        // CS2 async data window (32 MiB)
// CEnCFG fields: SS 31, EW 30, W_SETUP 29:26, W_STROBE 25:20, W_HOLD 19:17, R_SETUP 16:13,
// R_STROBE 12:7, R_HOLD 6:4, TA 3:2, ASIZE 1:0 (1 = 16-bit). Values are (cycles - 1) of EMIFA clock.
constexpr std::uint32_t emifa_async_cfg(std::uint32_t w_setup, std::uint32_t w_strobe,
                                        std::uint32_t w_hold, std::uint32_t r_setup,
                                        std::uint32_t r_strobe, std::uint32_t r_hold,
                                        std::uint32_t ta, std::uint32_t asize) {
  return ((w_setup & 0xFu) << 26) | ((w_strobe & 0x3Fu) << 20) | ((w_hold & 0x7u) << 17) |
         ((r_setup & 0xFu) << 13) | ((r_strobe & 0x3Fu) << 7) | ((r_hold & 0x7u) << 4) |
         ((ta & 0x3u) << 2) | (asize & 0x3u);
}

// ---- GPIO (TRM ch. 21 "General-Purpose Input/Output") ----------------------------------------------
constexpr std::uint32_t kGpio = 0x01E26000u;
constexpr std::uint32_t kGpioBinten = kGpio + 0x08u;  // bank interrupt enable: bit n = bank n
// Register block of bank pair p = bank / 2 (banks 0/1, 2/3, 4/5, 6/7, 8), 0x28 bytes apart; the odd
// bank of a pair uses bits 31:16.
constexpr std::uint32_t gpio_pair_base(int bank) {
  return kGpio + 0x10u + 0x28u * static_cast<std::uint32_t>(bank / 2);
}
constexpr std::uint32_t kGpioDir = 0x00u;         // 1 = input
constexpr std::uint32_t kGpioInData = 0x10u;
constexpr std::uint32_t kGpioSetRisTrig = 0x14u;  // enable rising-edge interrupt
constexpr std::uint32_t kGpioClrRisTrig = 0x18u;
constexpr std::uint32_t kGpioSetFalTrig = 0x1Cu;
constexpr std::uint32_t kGpioClrFalTrig = 0x20u;
constexpr std::uint32_t kGpioIntstat = 0x24u;     // write 1 to clear
constexpr std::uint32_t gpio_bit(int bank, int pin) {
  return 1u << (16 * (bank % 2) + pin);
}

// ---- DSP interrupt controller (C674x megamodule INTC; TRM ch. "DSP Subsystem", SPRUFK5) ---------------
constexpr std::uint32_t kIntc = 0x01800000u;
constexpr std::uint32_t kIntcEvtclr0 = kIntc + 0x040u;   // EVTCLRn = +4 n (events 32 n .. 32 n + 31)
constexpr std::uint32_t kIntcEvtmask0 = kIntc + 0x080u;
constexpr std::uint32_t kIntcIntmux1 = kIntc + 0x104u;   // CPU INT4..7 event selectors, 7 bits each
// DSP event numbers of the GPIO bank interrupts (SPRS590 "C6748 DSP Interrupt Map").
constexpr int kEvtGpioBank[9] = {65, 41, 49, 52, 54, 59, 62, 72, 75};
constexpr int kEvtUart2 = 69;
constexpr int kCycleCpuInt = 4;  // maskable CPU interrupt used for the 200 Hz edge (highest priority)

// ---- UART2 (TRM ch. 34 "UART"): motion controller link -------------------------------------------------
constexpr std::uint32_t kUart2 = 0x01D0D000u;
constexpr std::uint32_t kUartRbrThr = 0x00u;
constexpr std::uint32_t kUartIer = 0x04u;
constexpr std::uint32_t kUartFcr = 0x08u;    // FIFOEN 0, RXCLR 1, TXCLR 2, RXFIFTL 7:6
constexpr std::uint32_t kUartLcr = 0x0Cu;    // WLS 1:0 (3 = 8 bit), STB 2, PEN 3
constexpr std::uint32_t kUartLsr = 0x14u;    // DR 0, OE 1, PE 2, FE 3, BI 4, THRE 5, TEMT 6
constexpr std::uint32_t kUartDll = 0x20u;
constexpr std::uint32_t kUartDlh = 0x24u;
constexpr std::uint32_t kUartPwremu = 0x30u; // FREE 0, URRST 13, UTRST 14
constexpr std::uint32_t kUartMdr = 0x34u;    // OSM_SEL 0 (0 = 16x oversampling)

// ---- SPI1 (TRM ch. 30 "SPI"): boot/parameter NOR flash ---------------------------------------------------
constexpr std::uint32_t kSpi1 = 0x01F0E000u;
constexpr std::uint32_t kSpiGcr0 = 0x00u;    // RESET bit0
constexpr std::uint32_t kSpiGcr1 = 0x04u;    // MASTER 0, CLKMOD 1, SPIEN 24
constexpr std::uint32_t kSpiPc0 = 0x14u;     // pin functions: SCS0 0, ENA 8, CLK 9, SIMO 10, SOMI 11
constexpr std::uint32_t kSpiDat1 = 0x3Cu;    // CSHOLD 28, WDEL 26, DFSEL 25:24, CSNR 23:16, data 15:0
constexpr std::uint32_t kSpiBuf = 0x40u;     // RXEMPTY 31, RXOVR 30, TXFULL 29, data 15:0
constexpr std::uint32_t kSpiDef = 0x4Cu;     // CSDEF: chip-select idle levels
constexpr std::uint32_t kSpiFmt0 = 0x50u;    // PRESCALE 15:8, CHARLEN 4:0, PHASE 16, POLARITY 17

// ---- Timer64P1 in watchdog mode (TRM ch. 32 "Timer64P") --------------------------------------------------
constexpr std::uint32_t kTimer64P1 = 0x01C21000u;
constexpr std::uint32_t kTmrTim12 = 0x10u, kTmrTim34 = 0x14u, kTmrPrd12 = 0x18u, kTmrPrd34 = 0x1Cu;
constexpr std::uint32_t kTmrTcr = 0x20u;     // ENAMODE12 7:6 (2 = continuous)
constexpr std::uint32_t kTmrTgcr = 0x24u;    // TIM12RS 0, TIM34RS 1, TIMMODE 3:2 (2 = watchdog)
constexpr std::uint32_t kTmrWdtcr = 0x28u;   // WDEN 14, WDFLAG 15 (write 1 clears), WDKEY 31:16
constexpr std::uint32_t kWdKey1 = 0xA5C6u, kWdKey2 = 0xDA7Eu;

// ---- Memories (linker command file c6748.cmd) --------------------------------------------------------------
constexpr std::uint32_t kL2Ram = 0x11800000u;     // 256 KiB DSP L2 (global address)
constexpr std::uint32_t kSharedRam = 0x80000000u; // 128 KiB shared RAM
constexpr std::uint32_t kDdr = 0xC0000000u;       // mDDR/DDR2 (board: 128 MiB)

}  // namespace c6748
}  // namespace rins
