// FPGA register map on the EMIF window (16-bit word addresses), the contract between the FPGA
// design, the emulated FPGA (hal/emu/fpga_model.h) and the firmware's latch reader
// (firmware/io/emif_latch_reader.h). docs/hal.md describes the semantics in prose.
//
//  addr   name           access  meaning
//  0x00   ID             R       kFpgaId
//  0x01   STATUS         R, CoR  bit0 OVERFLOW: the latch FIFO was full when a sample was latched
//                                (that sample was dropped) since STATUS was last read; clear on read.
//                                bit1 RUNNING: the 4 kHz latch is running. bit2 NOT_EMPTY.
//  0x02   FIFO_LEVEL     R       number of complete frames in the latch FIFO (0..FIFO_DEPTH)
//  0x03   DROP_COUNT     R, CoR  samples dropped by overflow since last read, saturates at 0xFFFF
//  0x04   CTRL           W       bit0 POP: remove the head frame (the window then shows the next one)
//                                bit1 FIFO_RESET: empty the FIFO, clear OVERFLOW and DROP_COUNT
//  0x05   FIFO_DEPTH     R       capacity of the latch FIFO, frames
//  0x40.. WINDOW[32]     R       the head frame, 32 little-endian 16-bit words of the 64-byte frame
//  0x5F                          (common/fpga_frame.h); all words read 0 when the FIFO is empty.
//
// Frames stay in the FIFO until POP, so a frame can be read again (torn-read recovery by re-read).
#pragma once

#include <cstdint>

namespace rins {
namespace hal {
namespace fpga {

constexpr std::uint16_t kRegId = 0x00;
constexpr std::uint16_t kRegStatus = 0x01;
constexpr std::uint16_t kRegFifoLevel = 0x02;
constexpr std::uint16_t kRegDropCount = 0x03;
constexpr std::uint16_t kRegCtrl = 0x04;
constexpr std::uint16_t kRegFifoDepth = 0x05;
constexpr std::uint16_t kRegWindow = 0x40;
constexpr std::uint16_t kWindowWords = 32;

constexpr std::uint16_t kFpgaId = 0x5249;  // "RI"

constexpr std::uint16_t kStatusOverflow = 1u << 0;
constexpr std::uint16_t kStatusRunning = 1u << 1;
constexpr std::uint16_t kStatusNotEmpty = 1u << 2;

constexpr std::uint16_t kCtrlPop = 1u << 0;
constexpr std::uint16_t kCtrlFifoReset = 1u << 1;

}  // namespace fpga
}  // namespace hal
}  // namespace rins
