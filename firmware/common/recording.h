// Recording format (docs/recording-format.md): a 128-byte file header followed by blocks of FPGA
// frames. Every block has a sync marker, its index, the index of its first frame, a frame count and a
// CRC-32, so a damaged or truncated file is read up to the last good block, the damage is reported
// with its byte range, and reading resumes at the next good block (resync on the sync marker).
// Heap-free and exception-free (firmware rules): the Cortex-M7 target reads recordings over
// semihosting with it, the host RecordingReader (emulator/include/emu/recording.h) wraps it.
// All multi-byte fields little-endian; doubles are IEEE-754 binary64.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/fpga_frame.h"

namespace rins {
namespace rec {

constexpr std::uint8_t kMagic[8] = {'R', 'I', 'N', 'S', 'R', 'E', 'C', 0x1A};
constexpr std::uint16_t kVersion = 1;
constexpr std::size_t kFileHeaderBytes = 128;
constexpr std::size_t kBlockHeaderBytes = 24;
constexpr std::uint32_t kBlockSync = 0x4B4C4252u;  // bytes "RBLK"
constexpr std::uint16_t kMaxFramesPerBlock = 256;
constexpr std::size_t kMaxBlockBytes = kBlockHeaderBytes + kMaxFramesPerBlock * kFrameBytes;
constexpr std::size_t kScanChunkBytes = 4096;
// Work memory a BlockReader needs (caller-provided, e.g. a static buffer on the target).
constexpr std::size_t kReaderWorkBytes = kMaxBlockBytes + kScanChunkBytes;

// Incompatible feature flags: a reader must refuse a file with any bit it does not know. None are
// defined in version 1 (reserved for e.g. compressed payloads).
constexpr std::uint32_t kIncompatKnownMask = 0u;
// Compatible feature flags: informational, unknown bits are ignored.
enum CompatFlag : std::uint32_t {
  kCompatSynthetic = 1u << 0,  // written by the emulator (truth reproducible from scenario + seed)
  kCompatBoard = 1u << 1,      // written by a real board's recorder
};

struct FileHeader {
  std::uint16_t version = kVersion;
  std::uint32_t incompat_flags = 0;
  std::uint32_t compat_flags = 0;
  std::uint16_t frame_bytes = kFrameBytes;
  std::uint16_t max_frames_per_block = kMaxFramesPerBlock;
  std::uint32_t frame_rate_hz = 4000;
  std::uint32_t nav_rate_hz = 200;
  double fog_lsb_rad = 0.0;
  double piga_lsb_mps = 0.0;
  double fog_delay_s = 0.0;
  std::uint8_t piga_counter_bits = 24;
  std::uint8_t encoder_bits = 23;
  std::uint8_t outer_axis = 0;     // 0 = base x (East), 1 = base y (North)
  std::uint8_t reserved0 = 0;
  std::uint32_t scenario_digest = 0;  // CRC-32 of the scenario's canonical text (0 = none)
  std::uint64_t seed = 0;
  double latitude_rad = 0.0;
  double longitude_rad = 0.0;
  double height_m = 0.0;
  double first_frame_time_s = 0.0;    // time stamp (interval end) of frame index 0, scenario axis
  double encoder_latency_s = 0.0;
};

enum class HeaderStatus : std::uint8_t {
  kOk,
  kShort,              // fewer than kFileHeaderBytes available
  kBadMagic,           // not a rins recording (foreign file)
  kBadCrc,             // header damaged
  kUnsupportedVersion,
  kUnknownIncompat,    // an incompatible feature this reader does not implement
  kBadField,           // frame_bytes / rates / widths out of range
};
const char* header_status_text(HeaderStatus s);

void encode_file_header(const FileHeader& h, std::uint8_t out[kFileHeaderBytes]);
HeaderStatus decode_file_header(const std::uint8_t* in, std::size_t len, FileHeader* h);

// Header field ranges (docs/recording-format.md "File header"); decode_file_header returns kBadField
// when header_field_error names a field.
constexpr std::uint32_t kMinFrameRateHz = 100, kMaxFrameRateHz = 100000;
constexpr std::uint32_t kMinNavRateHz = 10;
constexpr double kMaxFogLsbRad = 1e-3;
constexpr double kMaxPigaLsbMps = 1.0;
constexpr double kMaxFogDelayS = 0.1;
constexpr double kHalfPi = 1.57079632679489661923;
constexpr double kMinHeightM = -1e4, kMaxHeightM = 1e5;
constexpr double kMaxFirstFrameTimeS = 1e7;
constexpr double kMaxEncoderLatencyS = 0.01;
// The first field out of range with its allowed range, or nullptr when every field is in range.
const char* header_field_error(const FileHeader& h);

// Encodes one block into out (capacity cap); returns bytes written, 0 if count is 0, too large or cap
// is too small. frames: count * kFrameBytes bytes.
std::size_t encode_block(std::uint32_t block_index, std::uint64_t first_frame_index,
                         const std::uint8_t* frames, std::uint16_t count, std::uint8_t* out,
                         std::size_t cap);

// Random-access byte source: reads up to len bytes at offset, returns the number read (short at EOF).
struct ByteSource {
  void* ctx;
  std::size_t (*read)(void* ctx, std::uint64_t offset, std::uint8_t* buf, std::size_t len);
};

enum class DamageKind : std::uint8_t {
  kBadBlock,   // bytes that do not form a valid block (bad sync, bad CRC, bad fields)
  kTruncated,  // the file ends inside a block
  kGap,        // valid blocks, but block/frame indices jump (frames missing)
};
const char* damage_kind_text(DamageKind k);

struct Damage {
  DamageKind kind;
  std::uint64_t begin_offset;  // first damaged byte
  std::uint64_t end_offset;    // first byte after the damage (next good block or end of file)
  std::uint64_t frames_lost;   // from the frame indices of the good blocks around it (0 if unknown)
};

// Reads blocks in order, validating each; after damage it scans for the next valid block.
class BlockReader {
 public:
  enum class Next : std::uint8_t { kBlock, kDamage, kEnd };

  // work: kReaderWorkBytes bytes, owned by the caller, alive as long as the reader.
  BlockReader(ByteSource src, std::uint8_t* work, std::size_t work_bytes);
  // Reads and checks the file header. Call once before next().
  HeaderStatus open(FileHeader* h);
  // kBlock: frames() / frame_count() / first_frame_index() describe the block;
  // kDamage: damage() describes a damaged range (call next() again to continue);
  // kEnd: no more data.
  Next next();
  const std::uint8_t* frames() const { return work_ + kBlockHeaderBytes; }
  std::uint16_t frame_count() const { return count_; }
  std::uint64_t first_frame_index() const { return first_frame_; }
  std::uint32_t block_index() const { return block_index_; }
  std::uint64_t block_offset() const { return block_off_; }
  const Damage& damage() const { return damage_; }
  std::uint64_t offset() const { return off_; }  // next byte to read

 private:
  // Validates a block at offset `at` into work_; returns true and its size if good; sets *eof when the
  // file ended inside the candidate.
  bool try_block(std::uint64_t at, std::size_t* size, bool* eof);
  bool check_continuity();

  ByteSource src_;
  std::uint8_t* work_;
  std::size_t work_bytes_;
  bool ok_ = false;
  std::uint64_t off_ = 0;
  std::uint64_t block_off_ = 0;
  std::uint16_t count_ = 0;
  std::uint64_t first_frame_ = 0;
  std::uint32_t block_index_ = 0;
  bool have_prev_ = false;
  std::uint32_t expect_block_ = 0;
  std::uint64_t expect_frame_ = 0;
  bool pending_block_ = false;  // a good block was found after a damage report, deliver it next
  bool pending_gap_ = false;
  Damage damage_{DamageKind::kBadBlock, 0, 0, 0};
};

}  // namespace rec
}  // namespace rins
