// Host recording writer/reader over the heap-free block format of common/recording.h
// (docs/recording-format.md).
#pragma once

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/recording.h"
#include "emu/scenario.h"

namespace rins::emu {

// Foreign, damaged or unsupported header, or I/O failure. offset() = byte offset of the problem.
struct RecordingError : std::runtime_error {
  RecordingError(const std::string& what, std::uint64_t offset)
      : std::runtime_error(what), offset_(offset) {}
  std::uint64_t offset() const { return offset_; }
 private:
  std::uint64_t offset_;
};

// Header filled from a scenario (rates, pulse weights, widths, site, digest) and seed.
rec::FileHeader make_header(const Scenario& s, std::uint64_t seed);

class RecordingWriter {
 public:
  RecordingWriter(const std::string& path, const rec::FileHeader& h,
                  std::uint16_t frames_per_block = rec::kMaxFramesPerBlock);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;
  void write(const std::uint8_t frame[kFrameBytes]);
  void close();  // flushes the last (partial) block; also done by the destructor
  std::uint64_t frames_written() const { return frames_; }
  std::uint64_t bytes_written() const { return bytes_; }
 private:
  void flush_block();
  std::FILE* f_ = nullptr;
  std::string path_;
  std::uint16_t per_block_;
  std::vector<std::uint8_t> pending_, block_;
  std::uint16_t n_pending_ = 0;
  std::uint32_t block_index_ = 0;
  std::uint64_t frames_ = 0, bytes_ = 0;
};

class RecordingReader {
 public:
  // Throws RecordingError (with the offset) for a missing file or a foreign/damaged/unsupported header.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;
  const rec::FileHeader& header() const { return hdr_; }
  // Next frame of the next good block; false at the end. Damage found on the way is appended to
  // damage(). frame_index() is the recorded index of the frame just returned.
  bool next(std::uint8_t frame[kFrameBytes]);
  std::uint64_t frame_index() const { return index_; }
  std::uint64_t frames_read() const { return frames_read_; }
  const std::vector<rec::Damage>& damage() const { return damage_; }
  std::uint64_t file_bytes() const { return size_; }
  // Frames a clean file of this size holds (full blocks of max_frames_per_block, the last one shorter).
  std::uint64_t frames_in_file() const;
 private:
  static std::size_t read_cb(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len);
  std::FILE* f_ = nullptr;
  std::uint64_t size_ = 0;
  std::vector<std::uint8_t> work_;
  rec::BlockReader reader_;
  rec::FileHeader hdr_;
  std::uint16_t in_block_ = 0, pos_ = 0;
  std::uint64_t index_ = 0, frames_read_ = 0;
  bool end_ = false;
  std::vector<rec::Damage> damage_;
};

}  // namespace rins::emu
