#include "board_c6748.h"

#include "c6748_cpu.h"
#include "c6748_regs.h"

namespace rins {
namespace c6748 {
namespace {

constexpr std::uint32_t kPollLimit = 1000000u;  // bound of every busy-wait

// Power a module on (PSC: MDCTL.NEXT = enable, GO, wait for the transition and the state).
bool psc_enable(std::uint32_t psc, int lpsc) {
  const std::uint32_t mdctl = psc + kPscMdctl0 + 4u * static_cast<std::uint32_t>(lpsc);
  const std::uint32_t mdstat = psc + kPscMdstat0 + 4u * static_cast<std::uint32_t>(lpsc);
  if ((reg32(mdstat) & 0x3Fu) == kPscEnable) return true;
  reg32(mdctl) = (reg32(mdctl) & ~0x1Fu) | kPscEnable;
  reg32(psc + kPscPtcmd) = 1u;  // GO0: power domain 0 (always-on)
  std::uint32_t n = 0;
  while ((reg32(psc + kPscPtstat) & 1u) != 0u && n < kPollLimit) ++n;
  while ((reg32(mdstat) & 0x3Fu) != kPscEnable && n < 2u * kPollLimit) ++n;
  return (reg32(mdstat) & 0x3Fu) == kPscEnable;
}

GpioCycleInterrupt* g_cycle_irq = nullptr;

}  // namespace
}  // namespace c6748
}  // namespace rins

// CPU INT4 service routine (vectors.asm branches here). The TI `interrupt` keyword saves the full
// context and returns with B IRP.
extern "C" RINS_C6X_INTERRUPT void rins_c6748_int4() {
  if (rins::c6748::g_cycle_irq != nullptr) rins::c6748::g_cycle_irq->service();
}
#if defined(__TI_COMPILER_VERSION__)
extern "C" far std::uint32_t rins_vectors;  // vectors.asm, 1 KiB aligned
#endif

namespace rins {
namespace c6748 {

// ---- EMIFA CS2: FPGA --------------------------------------------------------------------------------
void EmifaFpga::init() {
  psc_enable(kPsc0, kLpscEmifa);
  // FPGA async interface at EMIFA clock 100 MHz (10 ns): setup 20 ns, strobe 50/70 ns, hold 20 ns,
  // turnaround 20 ns, 16-bit; one read = 110 ns, a 32-word frame = 3.5 us (docs/target.md).
  reg32(kEmifaCe2cfg) = emifa_async_cfg(1u, 4u, 1u, 1u, 6u, 1u, 1u, 1u);
}

std::uint16_t EmifaFpga::read16(std::uint16_t word_addr) {
  return reg16(kEmifaCs2Data + 2u * static_cast<std::uint32_t>(word_addr));
}

void EmifaFpga::write16(std::uint16_t word_addr, std::uint16_t value) {
  reg16(kEmifaCs2Data + 2u * static_cast<std::uint32_t>(word_addr)) = value;
}

// ---- GPIO bank interrupt: the 200 Hz edge -------------------------------------------------------
bool GpioCycleInterrupt::attach(hal::IrqHandler handler, void* context) {
  if (cfg_.cycle_gpio_bank < 0 || cfg_.cycle_gpio_bank > 8 || cfg_.cycle_gpio_pin < 0 ||
      cfg_.cycle_gpio_pin > 15 || handler == nullptr) {
    return false;
  }
  if (!psc_enable(kPsc1, kLpscGpio)) return false;
  disable();
  handler_ = handler;
  context_ = context;
  g_cycle_irq = this;
  const std::uint32_t base = gpio_pair_base(cfg_.cycle_gpio_bank);
  const std::uint32_t bit = gpio_bit(cfg_.cycle_gpio_bank, cfg_.cycle_gpio_pin);
  reg32(base + kGpioDir) = reg32(base + kGpioDir) | bit;  // input
  reg32(base + kGpioClrFalTrig) = bit;
  reg32(base + kGpioSetRisTrig) = bit;                    // rising edge
  reg32(base + kGpioIntstat) = bit;                       // drop a stale edge
  reg32(kGpioBinten) = reg32(kGpioBinten) | (1u << cfg_.cycle_gpio_bank);
  // Route DSP event GPIO_BnINT to CPU INT4 (INTMUX1 bits 6:0).
  const std::uint32_t evt = static_cast<std::uint32_t>(kEvtGpioBank[cfg_.cycle_gpio_bank]);
  reg32(kIntcIntmux1) = (reg32(kIntcIntmux1) & ~0x7Fu) | evt;
  reg32(kIntcEvtclr0 + 4u * (evt / 32u)) = 1u << (evt % 32u);
#if defined(__TI_COMPILER_VERSION__)
  istp_write(reinterpret_cast<std::uint32_t>(&rins_vectors));
#endif
  icr_write(1u << kCycleCpuInt);
  ier_set(1u << 1);  // NMIE must be set for maskable interrupts to be taken
  gie_enable();
  return true;
}

void GpioCycleInterrupt::enable() { ier_set(1u << kCycleCpuInt); }
void GpioCycleInterrupt::disable() { ier_clear(1u << kCycleCpuInt); }

void GpioCycleInterrupt::service() {
  const std::uint32_t base = gpio_pair_base(cfg_.cycle_gpio_bank);
  reg32(base + kGpioIntstat) = gpio_bit(cfg_.cycle_gpio_bank, cfg_.cycle_gpio_pin);  // W1C
  if (handler_ != nullptr) handler_(context_);
}

// ---- Time-stamp counter -----------------------------------------------------------------------------
void TscClock::init() { tsc_start(); }
std::uint32_t TscClock::cycles() { return tscl(); }
std::uint32_t TscClock::cycles_per_second() { return kCpuHz; }
std::uint64_t TscClock::uptime_us() {
  const std::uint32_t lo = tscl();  // reading TSCL latches TSCH
  const std::uint32_t hi = tsch();
  const std::uint64_t t = (static_cast<std::uint64_t>(hi) << 32) | lo;
  return t / (kCpuHz / 1000000u);
}

// ---- UART2: motion controller -----------------------------------------------------------------------
void Uart2Stream::init(std::uint32_t baud) {
  psc_enable(kPsc1, kLpscUart2);
  reg32(kUart2 + kUartPwremu) = 0u;  // TX/RX in reset while configuring
  const std::uint32_t div = (kSysclk2Hz + 8u * baud) / (16u * baud);  // 16x oversampling, rounded
  reg32(kUart2 + kUartMdr) = 0u;
  reg32(kUart2 + kUartDll) = div & 0xFFu;
  reg32(kUart2 + kUartDlh) = (div >> 8) & 0xFFu;
  reg32(kUart2 + kUartLcr) = 0x3u;   // 8 data bits, 1 stop, no parity
  reg32(kUart2 + kUartIer) = 0u;     // polled
  reg32(kUart2 + kUartFcr) = 0x7u;   // FIFO enable, clear RX and TX
  reg32(kUart2 + kUartFcr) = 0x1u;
  reg32(kUart2 + kUartPwremu) = (1u << 14) | (1u << 13) | 1u;  // UTRST, URRST, FREE
}

std::size_t Uart2Stream::write(const std::uint8_t* data, std::size_t len) {
  // THRE set = TX FIFO empty: up to 16 bytes can be queued without waiting.
  if ((reg32(kUart2 + kUartLsr) & (1u << 5)) == 0u) return 0;
  const std::size_t n = len < 16u ? len : 16u;
  for (std::size_t i = 0; i < n; ++i) reg32(kUart2 + kUartRbrThr) = data[i];
  return n;
}

std::size_t Uart2Stream::read(std::uint8_t* out, std::size_t max_len) {
  std::size_t n = 0;
  while (n < max_len && n < 64u) {
    const std::uint32_t lsr = reg32(kUart2 + kUartLsr);
    if ((lsr & 0x1Eu) != 0u) ++rx_errors_;  // OE, PE, FE, BI
    if ((lsr & 1u) == 0u) break;            // DR
    out[n++] = static_cast<std::uint8_t>(reg32(kUart2 + kUartRbrThr) & 0xFFu);
  }
  return n;
}

std::uint32_t Uart2Stream::take_rx_errors() {
  const std::uint32_t e = rx_errors_;
  rx_errors_ = 0;
  return e;
}

// ---- SPI1 NOR flash -----------------------------------------------------------------------------------
namespace {
constexpr std::uint8_t kCmdWren = 0x06u, kCmdRdsr = 0x05u, kCmdRead = 0x03u, kCmdPp = 0x02u,
                       kCmdSe4k = 0x20u;
}

void SpiNorFlash::init() {
  psc_enable(kPsc1, kLpscSpi1);
  reg32(kSpi1 + kSpiGcr0) = 0u;
  reg32(kSpi1 + kSpiGcr0) = 1u;                        // out of reset
  reg32(kSpi1 + kSpiGcr1) = 0x3u;                      // master, internal clock
  reg32(kSpi1 + kSpiPc0) = (1u << 0) | (1u << 9) | (1u << 10) | (1u << 11);  // SCS0, CLK, SIMO, SOMI
  reg32(kSpi1 + kSpiDef) = 0x1u;                       // CS0 idles high
  // 228 MHz / (7 + 1) = 28.5 MHz, 8-bit characters, mode 0 (TI PHASE = 1, POLARITY = 0).
  reg32(kSpi1 + kSpiFmt0) = (7u << 8) | (1u << 16) | 8u;
  reg32(kSpi1 + kSpiGcr1) = reg32(kSpi1 + kSpiGcr1) | (1u << 24);  // SPIEN
}

std::uint8_t SpiNorFlash::xfer(std::uint8_t b, bool hold_cs) {
  // CSNR = 0xFE: CS0 low during the character; CSHOLD keeps it low until the last one.
  reg32(kSpi1 + kSpiDat1) = (hold_cs ? (1u << 28) : 0u) | (0xFEu << 16) | b;
  std::uint32_t buf = 0x80000000u;
  for (std::uint32_t n = 0; n < kPollLimit && (buf & 0x80000000u) != 0u; ++n) {
    buf = reg32(kSpi1 + kSpiBuf);
  }
  return static_cast<std::uint8_t>(buf & 0xFFu);
}

void SpiNorFlash::command(std::uint8_t cmd, std::uint32_t addr, bool with_addr, bool hold_cs) {
  xfer(cmd, with_addr || hold_cs);
  if (with_addr) {
    xfer(static_cast<std::uint8_t>(addr >> 16), true);
    xfer(static_cast<std::uint8_t>(addr >> 8), true);
    xfer(static_cast<std::uint8_t>(addr), hold_cs);
  }
}

bool SpiNorFlash::wait_ready(std::uint32_t max_polls) {
  for (std::uint32_t i = 0; i < max_polls; ++i) {
    command(kCmdRdsr, 0u, false, true);
    if ((xfer(0u, false) & 1u) == 0u) return true;  // WIP clear
  }
  return false;
}

hal::FlashStatus SpiNorFlash::erase_sector(std::uint32_t sector) {
  if (sector >= cfg_.flash_sectors) return hal::FlashStatus::kRange;
  if (!wait_ready(1000u)) return hal::FlashStatus::kBusy;
  command(kCmdWren, 0u, false, false);
  command(kCmdSe4k, cfg_.flash_base + sector * 4096u, true, false);
  return wait_ready(400000u) ? hal::FlashStatus::kOk : hal::FlashStatus::kBusy;  // tSE <= 400 ms
}

hal::FlashStatus SpiNorFlash::program(std::uint32_t address, const std::uint8_t* data,
                                      std::uint32_t len) {
  const std::uint32_t size = cfg_.flash_sectors * 4096u;
  if (len == 0u || len > 256u || address >= size || len > size - address ||
      (address % 256u) + len > 256u) {
    return hal::FlashStatus::kRange;  // one page at most, no page crossing
  }
  // The HAL contract: programming over a programmed byte is refused (NOR could clear more bits).
  std::uint8_t cur[256];
  const hal::FlashStatus rs = read(address, cur, len);
  if (rs != hal::FlashStatus::kOk) return rs;
  for (std::uint32_t i = 0; i < len; ++i) {
    if (cur[i] != 0xFFu) return hal::FlashStatus::kNotErased;
  }
  command(kCmdWren, 0u, false, false);
  command(kCmdPp, cfg_.flash_base + address, true, true);
  for (std::uint32_t i = 0; i < len; ++i) xfer(data[i], i + 1u < len);
  return wait_ready(10000u) ? hal::FlashStatus::kOk : hal::FlashStatus::kBusy;  // tPP <= 3 ms
}

hal::FlashStatus SpiNorFlash::read(std::uint32_t address, std::uint8_t* out, std::uint32_t len) {
  const std::uint32_t size = cfg_.flash_sectors * 4096u;
  if (address >= size || len > size - address) return hal::FlashStatus::kRange;
  if (len == 0u) return hal::FlashStatus::kOk;
  if (!wait_ready(1000u)) return hal::FlashStatus::kBusy;
  command(kCmdRead, cfg_.flash_base + address, true, true);
  for (std::uint32_t i = 0; i < len; ++i) out[i] = xfer(0u, i + 1u < len);
  return hal::FlashStatus::kOk;
}

// ---- Timer64P1 watchdog -------------------------------------------------------------------------------
void Timer64Watchdog::latch_reset_cause() {
  const std::uint32_t w = reg32(kTimer64P1 + kTmrWdtcr);
  last_reset_was_watchdog_ = (w & (1u << 15)) != 0u;
  if (last_reset_was_watchdog_) reg32(kTimer64P1 + kTmrWdtcr) = (1u << 15);  // W1C
}

void Timer64Watchdog::start(std::uint32_t timeout_ms) {
  const std::uint64_t prd = static_cast<std::uint64_t>(kAuxClkHz / 1000u) * timeout_ms;
  reg32(kTimer64P1 + kTmrTgcr) = 0u;
  reg32(kTimer64P1 + kTmrTim12) = 0u;
  reg32(kTimer64P1 + kTmrTim34) = 0u;
  reg32(kTimer64P1 + kTmrPrd12) = static_cast<std::uint32_t>(prd);
  reg32(kTimer64P1 + kTmrPrd34) = static_cast<std::uint32_t>(prd >> 32);
  reg32(kTimer64P1 + kTmrTgcr) = (2u << 2) | 0x3u;  // watchdog mode, both halves out of reset
  reg32(kTimer64P1 + kTmrWdtcr) = (kWdKey1 << 16) | (1u << 14);  // WDEN: pre-active
  reg32(kTimer64P1 + kTmrWdtcr) = (kWdKey2 << 16) | (1u << 14);  // active, counting
}

void Timer64Watchdog::kick() {
  reg32(kTimer64P1 + kTmrWdtcr) = (kWdKey1 << 16) | (1u << 14);
  reg32(kTimer64P1 + kTmrWdtcr) = (kWdKey2 << 16) | (1u << 14);
}

bool Timer64Watchdog::caused_last_reset() { return last_reset_was_watchdog_; }

// ---- CPU ------------------------------------------------------------------------------------------------
bool DspCpu::wait_for_interrupt() {
  idle();
  return true;  // the real board never shuts down
}

void DspCpu::irq_lock() {
  const std::uint32_t s = irq_disable();
  if (depth_++ == 0) saved_ = s;
}

void DspCpu::irq_unlock() {
  if (depth_ > 0 && --depth_ == 0) irq_restore(saved_);
}

// ---- Board ------------------------------------------------------------------------------------------------
C6748Board::C6748Board(const BoardConfig& cfg)
    : cfg_(cfg),
      irq_(cfg_),
      flash_(cfg_),
      board_{fpga_, irq_, clock_, uart_, host_, flash_, wdog_, cpu_} {}

void C6748Board::init() {
  // Pin multiplexing (EMIFA, UART2, SPI1, the cycle GPIO) is part of the boot loader's board
  // configuration (AIS); SYSCFG is unlocked here for the modules that need it.
  reg32(kKick0R) = kKick0Unlock;
  reg32(kKick1R) = kKick1Unlock;
  wdog_.latch_reset_cause();
  clock_.init();
  fpga_.init();
  uart_.init(cfg_.uart_baud);
  flash_.init();
}

}  // namespace c6748
}  // namespace rins
