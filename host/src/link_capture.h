// Link captures (`rins record FILE`) and the telemetry CSV (`rins record --csv`, `rins-emu export`):
// one implementation for the writer and both readers (docs/host-tools.md).
//
// Capture file: the 8 bytes "RINSLNK1", then per received link frame a 12-byte record header (u64
// host time in us since the capture started, u32 frame length, little-endian) and the frame's bytes
// as received (docs/protocol.md section 2: sync .. CRC).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "link/frame.h"
#include "link/messages.h"

namespace rins::host {

constexpr char kCaptureMagic[8] = {'R', 'I', 'N', 'S', 'L', 'N', 'K', '1'};
constexpr std::size_t kCaptureRecordHeaderBytes = 12;

// The 12-byte record header in front of each captured frame.
void encode_capture_record_header(std::uint64_t host_time_us, std::uint32_t frame_bytes,
                                  std::uint8_t out[kCaptureRecordHeaderBytes]);

// The telemetry CSV: header line and one line per telemetry message (each with its '\n').
std::string telemetry_csv_header();
std::string telemetry_csv_row(const link::Telemetry& t);

// A capture that is not one, or is damaged: what and the byte offset of the problem.
struct CaptureError : std::runtime_error {
  CaptureError(const std::string& what, std::uint64_t offset) : std::runtime_error(what), offset_(offset) {}
  std::uint64_t offset() const { return offset_; }

 private:
  std::uint64_t offset_;
};

struct CaptureStats {
  std::uint64_t records = 0;            // frames in the file
  std::uint64_t telemetry = 0;          // telemetry messages decoded
  std::uint64_t other_frames = 0;       // good frames of other messages (responses, acks)
  std::uint64_t bad_frames = 0;         // records whose bytes are not one good link frame (CRC, length, sync)
  std::uint64_t bad_telemetry = 0;      // telemetry frames whose payload does not decode
  std::uint64_t first_bad_offset = 0;   // file offset of the first bad record (when bad_frames + bad_telemetry > 0)
  bool truncated = false;               // the file ends inside a record
  std::uint64_t truncated_offset = 0;   // offset of that record
};

// Reads a capture, calling on_telemetry(host_time_us, telemetry) for every good telemetry frame in
// file order. Throws CaptureError for a missing file or a foreign magic; damage (bad frames, a cut
// tail) is counted in the returned stats and reading goes on with the next record.
CaptureStats read_capture(const std::string& path,
                          const std::function<void(std::uint64_t, const link::Telemetry&)>& on_telemetry);

}  // namespace rins::host
