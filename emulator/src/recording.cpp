// Host recording writer/reader (see emu/recording.h).
#include "emu/recording.h"

#include <cerrno>
#include <cstring>

#include "common/units.h"

namespace rins::emu {

rec::FileHeader make_header(const Scenario& s, std::uint64_t seed) {
  rec::FileHeader h;
  h.compat_flags = rec::kCompatSynthetic;
  h.frame_rate_hz = static_cast<std::uint32_t>(s.board.frame_rate_hz + 0.5);
  h.nav_rate_hz = static_cast<std::uint32_t>(s.board.nav_rate_hz + 0.5);
  h.fog_lsb_rad = s.board.fog_lsb_rad;
  h.piga_lsb_mps = s.board.piga_lsb_mps;
  h.fog_delay_s = s.board.fog_delay_s;
  h.piga_counter_bits = static_cast<std::uint8_t>(s.board.piga_counter_bits);
  h.encoder_bits = static_cast<std::uint8_t>(s.board.encoder_bits);
  h.outer_axis = static_cast<std::uint8_t>(s.board.outer_axis);
  h.scenario_digest = scenario_digest(s);
  h.seed = seed;
  h.latitude_rad = s.site.lat_deg * units::kDeg_rad;
  h.longitude_rad = s.site.lon_deg * units::kDeg_rad;
  h.height_m = s.site.height_m;
  h.first_frame_time_s = s.sample_period_s();
  h.encoder_latency_s = s.board.encoder_latency_s;
  return h;
}

RecordingWriter::RecordingWriter(const std::string& path, const rec::FileHeader& h, std::uint16_t per_block)
    : path_(path), per_block_(per_block) {
  if (per_block_ == 0 || per_block_ > rec::kMaxFramesPerBlock)
    throw RecordingError("frames per block must be 1.." + std::to_string(rec::kMaxFramesPerBlock), 0);
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) throw RecordingError(path + ": cannot create: " + std::strerror(errno), 0);
  rec::FileHeader hh = h;
  hh.max_frames_per_block = per_block_;
  std::uint8_t buf[rec::kFileHeaderBytes];
  rec::encode_file_header(hh, buf);
  if (std::fwrite(buf, 1, sizeof buf, f_) != sizeof buf) throw RecordingError(path + ": write failed", 0);
  bytes_ = sizeof buf;
  pending_.resize(static_cast<std::size_t>(per_block_) * kFrameBytes);
  block_.resize(rec::kMaxBlockBytes);
}

RecordingWriter::~RecordingWriter() {
  try {
    close();
  } catch (...) {
  }
}

void RecordingWriter::write(const std::uint8_t frame[kFrameBytes]) {
  if (!f_) throw RecordingError(path_ + ": write after close", bytes_);
  std::memcpy(pending_.data() + static_cast<std::size_t>(n_pending_) * kFrameBytes, frame, kFrameBytes);
  ++n_pending_;
  ++frames_;
  if (n_pending_ == per_block_) flush_block();
}

void RecordingWriter::flush_block() {
  if (n_pending_ == 0) return;
  const std::uint64_t first = frames_ - n_pending_;
  const std::size_t n = rec::encode_block(block_index_, first, pending_.data(), n_pending_, block_.data(), block_.size());
  if (n == 0 || std::fwrite(block_.data(), 1, n, f_) != n) throw RecordingError(path_ + ": write failed", bytes_);
  bytes_ += n;
  ++block_index_;
  n_pending_ = 0;
}

void RecordingWriter::close() {
  if (!f_) return;
  flush_block();
  const bool bad = std::fclose(f_) != 0;
  f_ = nullptr;
  if (bad) throw RecordingError(path_ + ": close failed", bytes_);
}

std::size_t RecordingReader::read_cb(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  auto* self = static_cast<RecordingReader*>(ctx);
  if (off >= self->size_) return 0;
  if (std::fseek(self->f_, static_cast<long>(off), SEEK_SET) != 0) return 0;
  return std::fread(buf, 1, len, self->f_);
}

RecordingReader::RecordingReader(const std::string& path)
    : work_(rec::kReaderWorkBytes), reader_(rec::ByteSource{this, &RecordingReader::read_cb}, work_.data(), work_.size()) {
  f_ = std::fopen(path.c_str(), "rb");
  if (!f_) throw RecordingError(path + ": cannot open: " + std::strerror(errno), 0);
  std::fseek(f_, 0, SEEK_END);
  size_ = static_cast<std::uint64_t>(std::ftell(f_));
  std::fseek(f_, 0, SEEK_SET);
  const rec::HeaderStatus st = reader_.open(&hdr_);
  if (st != rec::HeaderStatus::kOk) {
    std::fclose(f_);
    f_ = nullptr;
    const char* field = st == rec::HeaderStatus::kBadField ? rec::header_field_error(hdr_) : nullptr;
    throw RecordingError(path + ": offset 0: " + rec::header_status_text(st) + (field ? std::string(": ") + field : ""), 0);
  }
}

RecordingReader::~RecordingReader() {
  if (f_) std::fclose(f_);
}

std::uint64_t RecordingReader::frames_in_file() const {
  if (size_ <= rec::kFileHeaderBytes) return 0;
  const std::uint64_t per = hdr_.max_frames_per_block;
  const std::uint64_t block = rec::kBlockHeaderBytes + per * hdr_.frame_bytes;
  const std::uint64_t body = size_ - rec::kFileHeaderBytes;
  const std::uint64_t rest = body % block;
  return body / block * per + (rest > rec::kBlockHeaderBytes ? (rest - rec::kBlockHeaderBytes) / hdr_.frame_bytes : 0);
}

bool RecordingReader::next(std::uint8_t frame[kFrameBytes]) {
  while (pos_ >= in_block_) {
    if (end_) return false;
    const rec::BlockReader::Next n = reader_.next();
    if (n == rec::BlockReader::Next::kEnd) {
      end_ = true;
      return false;
    }
    if (n == rec::BlockReader::Next::kDamage) {
      damage_.push_back(reader_.damage());
      continue;
    }
    in_block_ = reader_.frame_count();
    pos_ = 0;
  }
  std::memcpy(frame, reader_.frames() + static_cast<std::size_t>(pos_) * kFrameBytes, kFrameBytes);
  index_ = reader_.first_frame_index() + pos_;
  ++pos_;
  ++frames_read_;
  return true;
}

}  // namespace rins::emu
