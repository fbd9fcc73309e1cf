// The board link inside the navigation firmware (docs/firmware.md "Link service", docs/protocol.md):
// link::LinkServer on hal::Board::host_link, served from app::Firmware::background() with a bounded
// number of bytes per pass, and the LinkHandler over the firmware's state:
//   status/telemetry  mode, calibration state and progress, navigation state of the cycle processor,
//                     the plug-in's current estimates and sigmas (CalibrationPlugin::estimates)
//   results           the last completed self-calibration of this boot (snapshot at its end)
//   CAL_START         boot/alignment: the path after fine alignment self-calibrates (armed; already
//                     armed = attach); self-calibration: already running (attach); navigation: a new
//                     rotation path from the current navigation state; fault: kWrongState
//   CAL_ABORT         alignment: disarm; self-calibration: stop the path (H), the compensation returns
//                     to the set the run started from, nothing stored; otherwise kWrongState
//   params            read: the compensation in use; write (not during self-calibration): refused
//                     when check_imu_params refuses the set (range, singular matrix), else stored in
//                     the ParamStore (flash, source 2) and applied
//   firmware update   into the staging image slot (app/boot_slots.h), active after REBOOT when its
//                     SHA-256 and image MAC verify; the new image confirms itself after 1 s of healthy loop
//   replay counter    a high-water mark (accepted counter + kCounterReserve) in a FlashLog, written
//                     only when a counter passes it; after a boot only counters above it are accepted
//   key               the board key: the KeyStore's (flash, written by KEY_SET) when it holds one, else
//                     the factory key of LinkConfig (built into the image / given at first flash); the
//                     public development key only on a development build (RINS_DEVELOPMENT_BOARD),
//                     otherwise no authenticated command is accepted and KEY_SET never stores it
// Firmware code: C++14, no heap, no exceptions; every call bounded. Background context only.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/boot_slots.h"
#include "app/compensation.h"
#include "app/cycle_processor.h"
#include "app/flash_log.h"
#include "app/key_store.h"
#include "hal/hal.h"
#include "link/server.h"

namespace rins {
namespace app {

class Firmware;

constexpr std::uint32_t kFirmwareVersion = (0u << 16) | (2u << 8) | 0u;  // 0.2.0, the built-in image
constexpr std::uint32_t kEmuTargetId = 1;                               // board type of the emulated board

struct LinkConfig {
  std::uint8_t key[link::kMaxAuthKeyBytes] = {};
  std::size_t key_len = 0;
  std::uint32_t board_id = 0;
  std::uint32_t target_id = kEmuTargetId;
  std::uint32_t builtin_version = kFirmwareVersion;
  std::uint32_t confirm_cycles = 200;  // a new image confirms itself after this many healthy cycles
};

// Link source of a parameter set written by the host (ParamMeta::source).
constexpr std::uint32_t kParamSourceLink = 2;

// Euler angles and 1-sigma of an attitude with the n-frame attitude-error covariance P_phi (the
// projection used for calibration.json's alignment block).
struct AttitudeSigma {
  double roll_rad = 0.0, pitch_rad = 0.0, heading_rad = 0.0;
  double roll_sigma_rad = 0.0, pitch_sigma_rad = 0.0, heading_sigma_rad = 0.0;
};
AttitudeSigma attitude_sigma(const Quat& q_b_n, const Mat3& P_phi);

struct LinkServiceCounters {
  std::uint32_t passes = 0, rx_bytes = 0, tx_bytes = 0;
  std::uint32_t param_writes = 0, param_refused = 0;
  std::uint32_t counter_mark_writes = 0, counter_store_failures = 0;
  std::uint32_t key_sets = 0, key_set_refused = 0;
};

// Where the key in force came from.
enum class KeySource : std::uint8_t { kNone, kFactory, kStored };

// The link's mode code (link::LinkMode) of a firmware mode.
std::uint8_t link_mode_of(Mode m);

class LinkService final : public link::LinkHandler {
 public:
  // Bytes taken from the host link per pass: a frame of up to 1038 bytes arrives over several passes
  // (the decoder keeps the partial frame), and at most two parameter writes (a flash save each,
  // ~21 ms on the emulated part) fit into one pass, far inside the 100 ms watchdog.
  static constexpr std::size_t kRxBytesPerPass = 128;

  LinkService(Firmware& fw, const LinkConfig& cfg);
  // One bounded pass (Firmware::background): boot decision at the first pass, receive up to
  // kRxBytesPerPass bytes, serve the frames completed by them, telemetry, send, calibration state.
  void background();
  bool reboot_requested() const { return server_.reboot_requested(); }
  bool tx_idle() const { return server_.tx_pending() == 0; }
  bool booted() const { return booted_; }
  BootOutcome boot_outcome() const { return outcome_; }
  const BootSlots& slots() const { return slots_; }
  link::CalState cal_state() const { return cal_; }
  const link::LinkServer& server() const { return server_; }
  const LinkServiceCounters& counters() const { return c_; }

  // link::LinkHandler
  void fill_status(link::StatusInfo* s) override;
  void fill_telemetry(link::Telemetry* t) override;
  link::AckCode start_calibration() override;
  link::AckCode abort_calibration() override;
  link::AckCode reboot() override;
  void fill_results(link::Results* r) override;
  void read_params(link::ParamValues* p) override;
  link::AckCode write_params(const link::ParamWrite& w, std::uint32_t* detail) override;
  link::AckCode fw_begin(const link::ImageHeader& h) override;
  link::AckCode fw_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) override;
  link::AckCode fw_commit(const link::ImageHeader& h, const std::uint8_t tag[link::kImageTagBytes]) override;
  link::AckCode set_key(const std::uint8_t* key, std::size_t key_len) override;
  std::uint64_t load_auth_counter() override { return counter_; }
  bool store_auth_counter(std::uint64_t c) override;
  // False when the configured key is the development key and this build is not a development board
  // (the link then accepts no authenticated command).
  bool key_accepted() const { return key_accepted_; }
  KeySource key_source() const { return key_source_; }

 private:
  void on_boot();
  void observe();
  void snapshot_results();
  void progress(float* p, float* elapsed, float* total) const;
  std::uint8_t link_mode() const;

  Firmware& fw_;
  hal::Board& b_;
  LinkConfig cfg_;
  bool key_accepted_;
  link::LinkServer server_;
  BootSlots slots_;
  FlashLog auth_log_;
  KeyStore keys_;
  KeySource key_source_;
  Compensation check_;  // validates a written set before it is stored
  bool booted_ = false;
  BootOutcome outcome_ = BootOutcome::kBuiltIn;
  std::uint64_t counter_ = 0;  // last accepted counter (RAM)
  std::uint64_t mark_ = 0;     // persisted high-water mark: no counter <= mark_ is accepted after a boot
  link::CalState cal_ = link::CalState::kNone;
  bool host_abort_ = false;
  double run_start_s_ = 0.0, run_total_s_ = 0.0, run_end_s_ = 0.0;
  Mode prev_mode_ = Mode::kBoot;
  std::uint32_t results_seen_ = 0;
  link::Results results_;
  std::uint8_t rx_[kRxBytesPerPass];
  LinkServiceCounters c_;
};

}  // namespace app
}  // namespace rins
