// The FPGA latch frame: what the navigation DSP reads over EMIF for each 4 kHz sample.
// Byte layout (little-endian, 64 bytes = 32 EMIF 16-bit words); docs/frame-format.md is the
// reference and must match kFrame* below.
//
//  off size field
//   0   2   sync            0xA55A
//   2   2   seq             sample sequence counter, +1 per 250 us sample, wraps at 2^16
//   4  12   fog_counts[3]   int32 FOG angle increment over the sample, LSB = fog_lsb_rad (header),
//                           as output by the FOG (i.e. 4 ms late, see docs/conventions.md)
//  16   6   fog_status[3]   uint16 per-FOG status word (bit0 valid, bit1 light-source fault, ...)
//  22   2   flags           uint16, FrameFlag bits below
//  24  12   piga_count[3]   uint32 snapshot of free-running up/down I/F pulse counters; only the low
//                           piga_counter_bits (header) are meaningful, upper bits are zero
//  36   4   enc_outer       uint32 outer-axis encoder angle, LSB = 2^-32 revolution
//  40   4   enc_inner       uint32 inner-axis encoder angle, LSB = 2^-32 revolution
//  44   2   enc_outer_age   uint16 age of the outer encoder reading at latch time, us
//  46   2   enc_inner_age   uint16 age of the inner encoder reading at latch time, us
//  48   4   time_us         uint32 FPGA time at the end of the sample interval, us, wraps at 2^32
//  52   4   reserved        zero
//  56   2   seq_tail        copy of seq written last by the FPGA (torn-read detection)
//  58   2   reserved        zero
//  60   4   check           CRC-32 (common/crc32.h) over bytes 0..59
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {

constexpr std::size_t kFrameBytes = 64;
constexpr std::uint16_t kFrameSync = 0xA55Au;
constexpr std::size_t kFrameCheckedBytes = 60;

enum FrameFlag : std::uint16_t {
  kFlagFifoOverflow = 1u << 0,   // the FPGA latch FIFO overflowed before this frame (samples lost)
  kFlagFogInvalid = 1u << 1,     // at least one FOG status word is not valid
  kFlagEncoderStale = 1u << 2,   // the motion controller has not refreshed an encoder in time
  kFlagPigaOverrange = 1u << 3,  // an I/F converter saturated during the sample
  kFlagSerialError = 1u << 4,    // the encoder serial link reported a framing/parity error
};

struct FpgaFrame {
  std::uint16_t seq;
  std::int32_t fog_counts[3];
  std::uint16_t fog_status[3];
  std::uint16_t flags;
  std::uint32_t piga_count[3];
  std::uint32_t enc_outer;
  std::uint32_t enc_inner;
  std::uint16_t enc_outer_age_us;
  std::uint16_t enc_inner_age_us;
  std::uint32_t time_us;
  std::uint16_t seq_tail;  // equals seq in a frame that was not torn
};

enum class FrameDecode : std::uint8_t { kOk, kBadSync, kBadCheck, kTorn };

// Writes the 64 bytes of a frame, computing the check word. seq_tail is written as given (the
// emulator uses that to model torn reads; normally seq_tail == seq).
void encode_frame(const FpgaFrame& f, std::uint8_t out[kFrameBytes]);
// Decodes and validates: sync, then seq == seq_tail (torn), then the check word. Fields are filled even on error.
FrameDecode decode_frame(const std::uint8_t in[kFrameBytes], FpgaFrame* f);
// decode_frame of the frame's 32 little-endian 16-bit words (the EMIF window) without a byte buffer:
// the same fields and result as decode_frame on the words' bytes.
constexpr std::size_t kFrameWords = kFrameBytes / 2;
FrameDecode decode_frame_words(const std::uint16_t in[kFrameWords], FpgaFrame* f);
// decode_frame_words in its two parts: the validation (sync, torn, check word: the result, from the
// words alone) and the fields (no validation).
FrameDecode check_frame_words(const std::uint16_t in[kFrameWords]);
void parse_frame_words(const std::uint16_t in[kFrameWords], FpgaFrame* f);
// The fields only, no validation (decode_frame's first step; for frames known to be intact).
void parse_frame(const std::uint8_t in[kFrameBytes], FpgaFrame* f);

}  // namespace rins
