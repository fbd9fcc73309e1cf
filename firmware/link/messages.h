// Link messages (docs/protocol.md section 3): ids, payload structs and their little-endian codecs.
// Every payload layout has a version (FrameHeader::payload_ver); decoders refuse other versions and
// malformed lengths. Parameter values travel in the reporting units of docs/interfaces.md
// section 3 (deg/h, ppm, arcsec, ug, ...), in the order of firmware/common/imu_params.h.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/imu_params.h"
#include "link/sha256.h"

namespace rins {
namespace link {

enum class MsgId : std::uint8_t {
  // host -> board requests (the board answers with the response flag set and the same seq)
  kGetStatus = 0x01,      // -> kStatus
  kSetTelemetry = 0x02,   // TelemetryRate -> kAck
  kCalStart = 0x10,       // AUTH(empty), payload v2 -> kAck
  kCalAbort = 0x11,       // AUTH(empty), payload v2 -> kAck
  kReboot = 0x12,         // AUTH(empty), payload v2 -> kAck (sent before the reboot)
  kGetResults = 0x20,     // -> kResults
  kParamRead = 0x30,      // -> kParams
  kParamWrite = 0x31,     // AUTH(ParamWrite) -> kAck
  kGetAuthInfo = 0x38,    // -> kAuthInfo
  kKeySet = 0x39,         // AUTH(KeySet) -> kAck (detail = key check value of the new key)
  kFwBegin = 0x40,        // AUTH(ImageHeader) -> kAck
  kFwChunk = 0x41,        // AUTH(FwChunk) -> kAck (detail32 = bytes received)
  kFwCommit = 0x42,       // AUTH(FwCommit), payload v2 -> kAck after the digest and image-MAC checks
  // bridge-level (rins-emu hil answers them itself; a board answers kUnknownMessage)
  kEmuStep = 0x70,        // EmuStep -> kEmuTime once the cycles have run (--clock lockstep)
  // board -> host
  kTelemetry = 0x80,      // unsolicited, at the chosen rate
  kStatus = 0x81,
  kAck = 0x82,
  kResults = 0x83,
  kParams = 0x84,
  kAuthInfo = 0x85,
  kEmuTime = 0xF0,        // bridge-level answer to kEmuStep
};

// Commands that change the board's state (calibration start/abort, reboot, parameters, firmware, key)
// carry an AUTH trailer (auth.h) and are refused without.
bool msg_requires_auth(std::uint8_t msg_id);
// The payload version of an authenticated command (2 for CAL_START, CAL_ABORT, REBOOT and FW_COMMIT,
// 1 for the others); the board refuses any other with kPayloadVersion.
std::uint8_t auth_payload_version(std::uint8_t msg_id);

enum class AckCode : std::uint8_t {
  kOk = 0,
  kUnknownMessage = 1,
  kMalformed = 2,           // payload length or content wrong for its version
  kPayloadVersion = 3,      // payload_ver not supported
  kAuthFailed = 4,          // missing or wrong MAC tag
  kReplay = 5,              // counter not greater than the last accepted one
  kWrongState = 6,          // e.g. calibration start while calibrating, chunk before begin
  kRejected = 7,            // handler refused (value out of range, target mismatch, ...)
  kBadOffset = 8,           // firmware chunk not at the next offset
  kDigestMismatch = 9,      // image SHA-256 differs from the header's
  kProtocolVersion = 10,    // frame protocol version not spoken by the board
  kBusy = 11,               // another client holds a write in progress (rins-emu hil); detail = BusyState
  kCounterAhead = 12,       // counter more than kMaxCounterStep ahead of the last accepted one
  kParamRange = 13,         // a parameter outside its range (detail = parameter index)
  kParamSingular = 14,      // I + S_g (detail 0) or I + S_a (detail 1) singular / ill-conditioned
};
constexpr std::uint8_t kMaxAckCode = static_cast<std::uint8_t>(AckCode::kParamSingular);
const char* ack_code_name(AckCode c);

// What holds the board when a command is answered kBusy (Ack::detail).
enum class BusyState : std::uint32_t { kCalibration = 1, kFirmwareUpdate = 2 };
const char* busy_state_text(std::uint32_t detail);

// Board modes as reported on the link (the app's mode machine maps onto these).
enum class LinkMode : std::uint8_t {
  kBoot = 0,
  kIdle = 1,
  kCoarseAlign = 2,
  kFineAlign = 3,
  kCalibrating = 4,
  kNavigating = 5,
  kFault = 6,
  kUpdating = 7,
};
const char* link_mode_name(std::uint8_t mode);

enum class CalState : std::uint8_t { kNone = 0, kRunning = 1, kDone = 2, kAborted = 3, kFailed = 4 };
const char* cal_state_name(std::uint8_t s);

constexpr int kNumParams = kNumImuParams;  // 34

// ---- payloads (version 1 each) -------------------------------------------------------------------
struct StatusInfo {                      // kStatus v1
  std::uint32_t fw_version = 0;          // major<<16 | minor<<8 | patch
  std::uint8_t protocol = 1;             // protocol version the board speaks
  std::uint8_t mode = 0;                 // LinkMode
  std::uint8_t cal_state = 0;            // CalState
  std::uint32_t uptime_ms = 0;           // board time since boot (virtual time in emulation)
  float cal_progress = 0.0f;             // 0..1 of the calibration timeline
  float cal_elapsed_s = 0.0f;
  float cal_total_s = 0.0f;
  float telemetry_rate_hz = 0.0f;        // 0 = off
  std::uint32_t board_id = 0;
  std::uint64_t auth_counter = 0;        // last accepted authenticated-command counter
  std::uint32_t rx_frames = 0;           // link statistics (board side)
  std::uint32_t rx_crc_errors = 0;
  std::uint32_t auth_failures = 0;
  std::uint32_t tx_dropped = 0;
};

struct Telemetry {                       // kTelemetry v1
  double t_s = 0.0;                      // board time of the navigation cycle
  std::uint8_t mode = 0;                 // LinkMode
  std::uint8_t cal_state = 0;
  float cal_progress = 0.0f;
  double lat_rad = 0.0, lon_rad = 0.0;
  float height_m = 0.0f;
  float vel_enu_mps[3] = {0, 0, 0};
  float roll_deg = 0.0f, pitch_deg = 0.0f, heading_deg = 0.0f;  // conventions.md Euler angles
  float est[kNumParams] = {};            // current filter estimates, reporting units
  float sigma[kNumParams] = {};          // their 1-sigma, reporting units
};

struct ValueSigma {
  double value = 0.0;
  double sigma = 0.0;
};

struct Results {                         // kResults v3 (v2: without relinearised_at_path_s; v1: without the filter block)
  std::uint8_t cal_state = 0;            // CalState; parameters meaningful when kDone
  std::uint8_t model = 0;                // 0 paper, 1 traditional
  double duration_s = 0.0;
  ValueSigma params[kNumParams];         // reporting units
  ValueSigma roll_deg, pitch_deg, heading_deg;  // attitude at the end of fine alignment
  // v2: the lever-arm sums and the filter's summary (have_filter false when decoded from v1)
  bool have_filter = false;
  ValueSigma lever_total_mm[3];          // lever.outer + lever.inner, mm
  double path_s = 0.0;                   // rotation-path time with the filter
  std::uint32_t epochs = 0, scalar_updates = 0, gated = 0, recoveries = 0, covariance_resets = 0;
  std::uint8_t calibrated_start = 0;     // 1: the self-calibration began from a calibrated set
  std::uint8_t reference_attitude = 0;   // 1: F/H at the reference attitude
  // v3: path time (s) of the boot's relinearisation; < 0: none (or not sent: v1, v2)
  double relinearised_at_path_s = -1.0;
};
constexpr std::uint8_t kResultsVersion = 3;

struct ParamValues {                     // kParams v1: the board's parameter store (compensation)
  double value[kNumParams] = {};         // reporting units
};

struct ParamWrite {                      // kParamWrite v1 body
  std::uint8_t count = 0;                // 1..kNumParams
  std::uint8_t index[kNumParams] = {};
  double value[kNumParams] = {};         // reporting units
};

struct AuthInfo {                        // kAuthInfo v1
  std::uint32_t board_id = 0;
  std::uint64_t last_counter = 0;        // the next command must use a larger counter
};

constexpr std::size_t kKeyWrapBytes = 64;  // the new key, zero-padded, encrypted (auth.h key_wrap)
struct KeySet {                          // kKeySet v1 body (65 bytes)
  std::uint8_t key_len = 0;              // 32..64
  std::uint8_t wrapped[kKeyWrapBytes] = {};
};

struct TelemetryRate {                   // kSetTelemetry v1
  float rate_hz = 0.0f;                  // 0 = off; the board clamps to its loop rate
};

constexpr std::uint32_t kImageMagic = 0x31574652u;  // "RFW1" little-endian
struct ImageHeader {                     // kFwBegin v1 body; also the first 64 bytes of an image file
  std::uint32_t magic = kImageMagic;
  std::uint32_t image_bytes = 0;         // size of the image body that follows the header
  std::uint32_t fw_version = 0;
  std::uint32_t target_id = 0;           // board type the image is built for
  std::uint8_t digest[kSha256DigestBytes] = {};  // SHA-256 of the image body
};
constexpr std::size_t kImageFileHeaderBytes = 64;  // ImageHeader (48) + reserved (12) + CRC-32 (4)

constexpr std::size_t kImageTagBytes = 32;  // image MAC (auth.h ImageMac), after the body in a file
struct FwCommit {                        // kFwCommit v2 body
  std::uint8_t tag[kImageTagBytes] = {};  // HMAC-SHA256 of the image under the board key
};

constexpr std::size_t kFwChunkMax = 768;
struct FwChunk {                         // kFwChunk v1 body
  std::uint32_t offset = 0;              // byte offset in the image body
  std::uint16_t len = 0;
  const std::uint8_t* data = nullptr;    // points into the received payload
};

struct EmuStep {                         // kEmuStep v1 (bridge-level)
  std::uint32_t cycles = 0;              // 200 Hz main-loop cycles to run, 1..kEmuStepMax
};
constexpr std::uint32_t kEmuStepMax = 8640000;  // 12 h of board time

struct EmuTime {                         // kEmuTime v1 (bridge-level)
  std::uint64_t cycles = 0;              // main-loop cycles this boot has run
  double t_s = 0.0;                      // board time: the firmware's cycle time, s
};

struct Ack {                             // kAck v1
  std::uint8_t request = 0;              // msg id acknowledged
  AckCode code = AckCode::kOk;
  std::uint32_t detail = 0;              // e.g. firmware bytes received so far
};

// Encoders return the payload length written into out (0 when cap is too small). Decoders return
// false for a wrong length or content; `ver` is the frame's payload_ver (only 1 is known).
std::size_t encode(const StatusInfo& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const Telemetry& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const Results& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const ParamValues& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const ParamWrite& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const AuthInfo& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const KeySet& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const TelemetryRate& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const ImageHeader& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const FwChunk& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const FwCommit& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const Ack& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const EmuStep& m, std::uint8_t* out, std::size_t cap);
std::size_t encode(const EmuTime& m, std::uint8_t* out, std::size_t cap);

bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, StatusInfo* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Telemetry* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Results* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ParamValues* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ParamWrite* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, AuthInfo* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, KeySet* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, TelemetryRate* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, ImageHeader* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, FwChunk* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, FwCommit* m);  // ver 2
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, Ack* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, EmuStep* m);
bool decode(const std::uint8_t* p, std::size_t n, std::uint8_t ver, EmuTime* m);

// Image file (docs/protocol.md section 5): header (64 bytes: ImageHeader, 12 reserved zero bytes,
// CRC-32 of the first 60 bytes), the body, the 32-byte image MAC.
std::size_t encode_image_file_header(const ImageHeader& h, std::uint8_t out[kImageFileHeaderBytes]);
// False for a wrong magic, CRC or reserved bytes.
bool decode_image_file_header(const std::uint8_t* p, std::size_t n, ImageHeader* h);

}  // namespace link
}  // namespace rins
