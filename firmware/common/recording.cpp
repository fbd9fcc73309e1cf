#include "common/recording.h"

#include <cstring>

#include "common/crc32.h"

namespace rins {
namespace rec {
namespace {

void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
void put64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
void putf64(std::uint8_t* p, double d) {
  std::uint64_t v = 0;
  std::memcpy(&v, &d, sizeof v);
  put64(p, v);
}
std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (static_cast<unsigned>(p[1]) << 8));
}
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
std::uint64_t get64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
double getf64(const std::uint8_t* p) {
  const std::uint64_t v = get64(p);
  double d = 0.0;
  std::memcpy(&d, &v, sizeof d);
  return d;
}
bool finite(double x) { return x == x && x - x == 0.0; }

// Header layout (offsets).
enum : std::size_t {
  kOffMagic = 0, kOffVersion = 8, kOffHeaderBytes = 10, kOffIncompat = 12, kOffCompat = 16,
  kOffFrameBytes = 20, kOffMaxPerBlock = 22, kOffFrameRate = 24, kOffNavRate = 28, kOffFogLsb = 32,
  kOffPigaLsb = 40, kOffFogDelay = 48, kOffPigaBits = 56, kOffEncBits = 57, kOffOuterAxis = 58,
  kOffReserved0 = 59, kOffDigest = 60, kOffSeed = 64, kOffLat = 72, kOffLon = 80, kOffHeight = 88,
  kOffFirstTime = 96, kOffEncLatency = 104, kOffHeaderCrc = 124
};
// Block header layout.
enum : std::size_t { kBOffSync = 0, kBOffIndex = 4, kBOffFirst = 8, kBOffCount = 16, kBOffFrameBytes = 18,
                     kBOffCrc = 20 };

}  // namespace

const char* header_status_text(HeaderStatus s) {
  switch (s) {
    case HeaderStatus::kOk: return "ok";
    case HeaderStatus::kShort: return "file shorter than the 128-byte header";
    case HeaderStatus::kBadMagic: return "not a rins recording (bad magic)";
    case HeaderStatus::kBadCrc: return "header damaged (CRC mismatch)";
    case HeaderStatus::kUnsupportedVersion: return "unsupported recording version";
    case HeaderStatus::kUnknownIncompat: return "recording uses an incompatible feature this reader does not know";
    case HeaderStatus::kBadField: return "header field out of range";
  }
  return "?";
}

const char* damage_kind_text(DamageKind k) {
  switch (k) {
    case DamageKind::kBadBlock: return "bad block";
    case DamageKind::kTruncated: return "truncated";
    case DamageKind::kGap: return "gap";
  }
  return "?";
}

void encode_file_header(const FileHeader& h, std::uint8_t out[kFileHeaderBytes]) {
  for (std::size_t i = 0; i < kFileHeaderBytes; ++i) out[i] = 0;
  for (std::size_t i = 0; i < 8; ++i) out[kOffMagic + i] = kMagic[i];
  put16(out + kOffVersion, h.version);
  put16(out + kOffHeaderBytes, static_cast<std::uint16_t>(kFileHeaderBytes));
  put32(out + kOffIncompat, h.incompat_flags);
  put32(out + kOffCompat, h.compat_flags);
  put16(out + kOffFrameBytes, h.frame_bytes);
  put16(out + kOffMaxPerBlock, h.max_frames_per_block);
  put32(out + kOffFrameRate, h.frame_rate_hz);
  put32(out + kOffNavRate, h.nav_rate_hz);
  putf64(out + kOffFogLsb, h.fog_lsb_rad);
  putf64(out + kOffPigaLsb, h.piga_lsb_mps);
  putf64(out + kOffFogDelay, h.fog_delay_s);
  out[kOffPigaBits] = h.piga_counter_bits;
  out[kOffEncBits] = h.encoder_bits;
  out[kOffOuterAxis] = h.outer_axis;
  out[kOffReserved0] = h.reserved0;
  put32(out + kOffDigest, h.scenario_digest);
  put64(out + kOffSeed, h.seed);
  putf64(out + kOffLat, h.latitude_rad);
  putf64(out + kOffLon, h.longitude_rad);
  putf64(out + kOffHeight, h.height_m);
  putf64(out + kOffFirstTime, h.first_frame_time_s);
  putf64(out + kOffEncLatency, h.encoder_latency_s);
  put32(out + kOffHeaderCrc, crc32(out, kOffHeaderCrc));
}

namespace {
bool within(double x, double lo, double hi) { return finite(x) && x >= lo && x <= hi; }
}  // namespace

const char* header_field_error(const FileHeader& h) {
  if (h.frame_bytes != kFrameBytes) return "frame_bytes must be 64";
  if (h.max_frames_per_block == 0 || h.max_frames_per_block > kMaxFramesPerBlock)
    return "max_frames_per_block must be 1..256";
  if (h.frame_rate_hz < kMinFrameRateHz || h.frame_rate_hz > kMaxFrameRateHz)
    return "frame_rate_hz must be 100..100000 Hz";
  if (h.nav_rate_hz < kMinNavRateHz || h.nav_rate_hz > h.frame_rate_hz || h.frame_rate_hz % h.nav_rate_hz != 0u)
    return "nav_rate_hz must be >= 10 Hz and divide frame_rate_hz";
  if (h.piga_counter_bits < 8 || h.piga_counter_bits > 32) return "piga_counter_bits must be 8..32";
  if (h.encoder_bits < 1 || h.encoder_bits > 32) return "encoder_bits must be 1..32";
  if (h.outer_axis > 1) return "outer_axis must be 0 or 1";
  if (!within(h.fog_lsb_rad, 1e-15, kMaxFogLsbRad)) return "fog_lsb_rad must be in [1e-15, 1e-3] rad";
  if (!within(h.piga_lsb_mps, 1e-15, kMaxPigaLsbMps)) return "piga_lsb_mps must be in [1e-15, 1] m/s";
  if (!within(h.fog_delay_s, 0.0, kMaxFogDelayS)) return "fog_delay_s must be 0..0.1 s";
  if (!within(h.latitude_rad, -kHalfPi, kHalfPi)) return "latitude_rad must be in [-pi/2, pi/2]";
  if (!within(h.longitude_rad, -4.0 * kHalfPi, 4.0 * kHalfPi)) return "longitude_rad must be in [-2 pi, 2 pi]";
  if (!within(h.height_m, kMinHeightM, kMaxHeightM)) return "height_m must be -10000..100000 m";
  if (!within(h.first_frame_time_s, 0.0, kMaxFirstFrameTimeS)) return "first_frame_time_s must be 0..1e7 s";
  if (!within(h.encoder_latency_s, 0.0, kMaxEncoderLatencyS)) return "encoder_latency_s must be 0..0.01 s";
  return nullptr;
}

HeaderStatus decode_file_header(const std::uint8_t* in, std::size_t len, FileHeader* h) {
  if (len < 8) return HeaderStatus::kShort;
  for (std::size_t i = 0; i < 8; ++i)
    if (in[i] != kMagic[i]) return HeaderStatus::kBadMagic;
  if (len < kFileHeaderBytes) return HeaderStatus::kShort;
  if (get32(in + kOffHeaderCrc) != crc32(in, kOffHeaderCrc)) return HeaderStatus::kBadCrc;
  h->version = get16(in + kOffVersion);
  h->incompat_flags = get32(in + kOffIncompat);
  h->compat_flags = get32(in + kOffCompat);
  h->frame_bytes = get16(in + kOffFrameBytes);
  h->max_frames_per_block = get16(in + kOffMaxPerBlock);
  h->frame_rate_hz = get32(in + kOffFrameRate);
  h->nav_rate_hz = get32(in + kOffNavRate);
  h->fog_lsb_rad = getf64(in + kOffFogLsb);
  h->piga_lsb_mps = getf64(in + kOffPigaLsb);
  h->fog_delay_s = getf64(in + kOffFogDelay);
  h->piga_counter_bits = in[kOffPigaBits];
  h->encoder_bits = in[kOffEncBits];
  h->outer_axis = in[kOffOuterAxis];
  h->reserved0 = in[kOffReserved0];
  h->scenario_digest = get32(in + kOffDigest);
  h->seed = get64(in + kOffSeed);
  h->latitude_rad = getf64(in + kOffLat);
  h->longitude_rad = getf64(in + kOffLon);
  h->height_m = getf64(in + kOffHeight);
  h->first_frame_time_s = getf64(in + kOffFirstTime);
  h->encoder_latency_s = getf64(in + kOffEncLatency);
  if (h->version != kVersion) return HeaderStatus::kUnsupportedVersion;
  if (get16(in + kOffHeaderBytes) != kFileHeaderBytes) return HeaderStatus::kBadField;
  if ((h->incompat_flags & ~kIncompatKnownMask) != 0u) return HeaderStatus::kUnknownIncompat;
  if (header_field_error(*h) != nullptr) return HeaderStatus::kBadField;
  return HeaderStatus::kOk;
}

std::size_t encode_block(std::uint32_t block_index, std::uint64_t first_frame_index, const std::uint8_t* frames,
                         std::uint16_t count, std::uint8_t* out, std::size_t cap) {
  if (count == 0 || count > kMaxFramesPerBlock) return 0;
  const std::size_t payload = static_cast<std::size_t>(count) * kFrameBytes;
  const std::size_t total = kBlockHeaderBytes + payload;
  if (cap < total) return 0;
  put32(out + kBOffSync, kBlockSync);
  put32(out + kBOffIndex, block_index);
  put64(out + kBOffFirst, first_frame_index);
  put16(out + kBOffCount, count);
  put16(out + kBOffFrameBytes, static_cast<std::uint16_t>(kFrameBytes));
  std::memcpy(out + kBlockHeaderBytes, frames, payload);
  std::uint32_t c = crc32_update(0u, out, kBOffCrc);
  c = crc32_update(c, out + kBlockHeaderBytes, payload);
  put32(out + kBOffCrc, c);
  return total;
}

BlockReader::BlockReader(ByteSource src, std::uint8_t* work, std::size_t work_bytes)
    : src_(src), work_(work), work_bytes_(work_bytes) {}

HeaderStatus BlockReader::open(FileHeader* h) {
  ok_ = false;
  if (work_ == nullptr || work_bytes_ < kReaderWorkBytes || src_.read == nullptr) return HeaderStatus::kShort;
  const std::size_t n = src_.read(src_.ctx, 0u, work_, kFileHeaderBytes);
  const HeaderStatus s = decode_file_header(work_, n, h);
  if (s != HeaderStatus::kOk) return s;
  ok_ = true;
  off_ = kFileHeaderBytes;
  have_prev_ = true;  // a recording starts with block 0, frame 0
  expect_block_ = 0u;
  expect_frame_ = 0u;
  pending_block_ = false;
  pending_gap_ = false;
  return s;
}

bool BlockReader::try_block(std::uint64_t at, std::size_t* size, bool* eof) {
  *eof = false;
  const std::size_t n = src_.read(src_.ctx, at, work_, kBlockHeaderBytes);
  if (n < kBlockHeaderBytes) {
    *eof = true;
    return false;
  }
  if (get32(work_ + kBOffSync) != kBlockSync) return false;
  const std::uint16_t count = get16(work_ + kBOffCount);
  if (count == 0 || count > kMaxFramesPerBlock || get16(work_ + kBOffFrameBytes) != kFrameBytes) return false;
  const std::size_t payload = static_cast<std::size_t>(count) * kFrameBytes;
  const std::size_t m = src_.read(src_.ctx, at + kBlockHeaderBytes, work_ + kBlockHeaderBytes, payload);
  if (m < payload) {
    *eof = true;
    return false;
  }
  std::uint32_t c = crc32_update(0u, work_, kBOffCrc);
  c = crc32_update(c, work_ + kBlockHeaderBytes, payload);
  if (c != get32(work_ + kBOffCrc)) return false;
  count_ = count;
  block_index_ = get32(work_ + kBOffIndex);
  first_frame_ = get64(work_ + kBOffFirst);
  block_off_ = at;
  *size = kBlockHeaderBytes + payload;
  return true;
}

// After a good block has been validated: report a gap in the indices (once) before delivering it.
bool BlockReader::check_continuity() {
  if (have_prev_ && (block_index_ != expect_block_ || first_frame_ != expect_frame_)) {
    damage_.kind = DamageKind::kGap;
    damage_.begin_offset = block_off_;
    damage_.end_offset = block_off_;
    damage_.frames_lost = first_frame_ > expect_frame_ ? first_frame_ - expect_frame_ : 0u;
    return false;
  }
  return true;
}

BlockReader::Next BlockReader::next() {
  if (!ok_) return Next::kEnd;
  if (pending_gap_) {  // deliver the block whose indices jumped, after its gap report
    pending_gap_ = false;
    have_prev_ = true;
    expect_block_ = block_index_ + 1u;
    expect_frame_ = first_frame_ + count_;
    return Next::kBlock;
  }
  if (pending_block_) {  // the good block found by the resync scan
    pending_block_ = false;  // frames lost before it were counted in the damage report
    have_prev_ = true;
    expect_block_ = block_index_ + 1u;
    expect_frame_ = first_frame_ + count_;
    return Next::kBlock;
  }
  std::size_t size = 0;
  bool eof = false;
  const std::uint64_t start = off_;
  if (try_block(start, &size, &eof)) {
    off_ = start + size;
    if (!check_continuity()) {
      pending_gap_ = true;
      return Next::kDamage;
    }
    have_prev_ = true;
    expect_block_ = block_index_ + 1u;
    expect_frame_ = first_frame_ + count_;
    return Next::kBlock;
  }
  // Clean end of file: nothing at all after the last block.
  if (eof) {
    const std::size_t n = src_.read(src_.ctx, start, work_, 1u);
    if (n == 0u) return Next::kEnd;
  }
  // Damage at `start`: scan forward for the next valid block.
  std::uint8_t* chunk = work_ + kMaxBlockBytes;
  std::uint64_t scan = start + 1u;
  const std::uint8_t s0 = static_cast<std::uint8_t>(kBlockSync & 0xFFu);
  // Bounded: every iteration advances `scan` by at least one byte or ends at EOF (and at most
  // kMaxScanChunks chunks, 4 TiB, are scanned).
  const std::uint32_t kMaxScanChunks = 1u << 30;
  for (std::uint32_t it = 0; it < kMaxScanChunks; ++it) {
    const std::size_t n = src_.read(src_.ctx, scan, chunk, kScanChunkBytes);
    if (n == 0u) break;
    std::size_t i = 0;
    for (; i < n; ++i) {
      if (chunk[i] != s0) continue;
      const std::uint64_t cand = scan + i;
      std::size_t csize = 0;
      bool ceof = false;
      if (try_block(cand, &csize, &ceof)) {
        damage_.kind = DamageKind::kBadBlock;
        damage_.begin_offset = start;
        damage_.end_offset = cand;
        damage_.frames_lost = (have_prev_ && first_frame_ > expect_frame_) ? first_frame_ - expect_frame_ : 0u;
        off_ = cand + csize;
        pending_block_ = true;
        return Next::kDamage;
      }
    }
    scan += n;
  }
  // No valid block after the damage: the rest of the file is damaged or truncated.
  std::uint64_t end = scan;
  damage_.kind = eof ? DamageKind::kTruncated : DamageKind::kBadBlock;
  // A tail that still starts with a plausible block header is a cut block (truncated).
  if (!eof) {
    const std::size_t n = src_.read(src_.ctx, start, work_, kBlockHeaderBytes);
    if (n >= kBlockHeaderBytes && get32(work_ + kBOffSync) == kBlockSync) {
      const std::uint16_t count = get16(work_ + kBOffCount);
      if (count > 0 && count <= kMaxFramesPerBlock && start + kBlockHeaderBytes + count * kFrameBytes > end)
        damage_.kind = DamageKind::kTruncated;
    } else if (n < kBlockHeaderBytes) {
      damage_.kind = DamageKind::kTruncated;
    }
  }
  damage_.begin_offset = start;
  damage_.end_offset = end;
  damage_.frames_lost = 0u;
  off_ = end;
  ok_ = false;  // nothing more to read
  return Next::kDamage;
}

}  // namespace rec
}  // namespace rins
