#include "app/link_service.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "app/firmware.h"
#include "common/imu_params.h"
#include "common/units.h"
#include "link/dev_key.h"
#include "nav/attitude.h"

namespace rins {
namespace app {

namespace {
constexpr std::uint32_t kAuthMagic = 0x31434152u;  // "RAC1"
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A key the board may use: 32..64 bytes, and not the public development key unless this is a
// development build.
bool key_allowed(const std::uint8_t* key, std::size_t len) {
  if (len < link::kMinAuthKeyBytes || len > link::kMaxAuthKeyBytes) return false;
#if RINS_DEVELOPMENT_BOARD
  (void)key;
  return true;
#else
  return !link::is_development_key(key, len);
#endif
}
}  // namespace

AttitudeSigma attitude_sigma(const Quat& q, const Mat3& P_phi) {
  AttitudeSigma a;
  const nav::Euler e = nav::euler_from_quat(q);
  a.roll_rad = e.roll_rad;
  a.pitch_rad = e.pitch_rad;
  a.heading_rad = e.heading_rad;
  // phi (n frame) -> Euler: for a near-level body, pitch ~ rotation about the body x axis, roll about
  // body y, heading = -phi_U. The covariance projected on the horizontal body axes.
  const Mat3 C = nav::dcm_from_quat(q);
  Vec3 xh = C.col(0);
  xh.z() = 0;
  Vec3 yh = C.col(1);
  yh.z() = 0;
  if (xh.norm() > 1e-6) xh.normalize();
  if (yh.norm() > 1e-6) yh.normalize();
  const double px = xh.transpose() * P_phi * xh;
  const double py = yh.transpose() * P_phi * yh;
  a.pitch_sigma_rad = std::sqrt(px > 0.0 ? px : 0.0);
  a.roll_sigma_rad = std::sqrt(py > 0.0 ? py : 0.0);
  a.heading_sigma_rad = std::sqrt(P_phi(2, 2) > 0.0 ? P_phi(2, 2) : 0.0);
  return a;
}

LinkService::LinkService(Firmware& fw, const LinkConfig& cfg)
    : fw_(fw), b_(fw.b_), cfg_(cfg), key_accepted_(key_allowed(cfg.key, cfg.key_len)),
      server_(*this, cfg.key, key_accepted_ ? cfg.key_len : 0u, cfg.board_id),
      slots_(fw.b_.flash, flash_layout(fw.b_.flash.sector_count()), cfg.key, key_accepted_ ? cfg.key_len : 0u),
      auth_log_(fw.b_.flash, flash_layout(fw.b_.flash.sector_count()).auth_sector, kAuthMagic),
      keys_(fw.b_.flash, flash_layout(fw.b_.flash.sector_count()).key_sector),
      key_source_(key_accepted_ ? KeySource::kFactory : KeySource::kNone) {}

void LinkService::on_boot() {
  booted_ = true;
  // The stored key (the last KEY_SET) replaces the factory key, also for the image MAC at this boot.
  std::uint8_t k[link::kMaxAuthKeyBytes];
  std::size_t n = 0;
  if (keys_.load(k, &n) == StoreStatus::kOk && key_allowed(k, n)) {
    std::memcpy(cfg_.key, k, sizeof k);
    cfg_.key_len = n;
    server_.set_key(k, n);
    slots_.set_key(k, n);
    key_accepted_ = true;
    key_source_ = KeySource::kStored;
  }
  std::memset(k, 0, sizeof k);
  outcome_ = slots_.boot(cfg_.builtin_version);
  std::uint8_t p[kLogPayloadBytes];
  mark_ = 0;
  if (auth_log_.load(p)) {
    for (int i = 0; i < 8; ++i) mark_ |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  }
  counter_ = mark_;  // every counter up to the mark may have been used before the restart
  b_.cpu.irq_lock();
  const bool armed = fw_.proc_.path_armed();
  prev_mode_ = fw_.proc_.mode();
  results_seen_ = fw_.proc_.counters().selfcal_results;
  b_.cpu.irq_unlock();
  if (armed) {  // the firmware self-calibrates after alignment at every boot
    cal_ = link::CalState::kRunning;
    run_start_s_ = 0.0;
    run_total_s_ = fw_.cfg_.coarse_s + fw_.cfg_.fine_s + fw_.cfg_.path.duration_s;
  }
}

void LinkService::background() {
  ++c_.passes;
  if (!booted_) on_boot();
  observe();
  const std::size_t n = b_.host_link.read(rx_, sizeof rx_);
  if (n > 0) {
    c_.rx_bytes += static_cast<std::uint32_t>(n);
    server_.on_rx(rx_, n);
  }
  server_.tick(b_.clock.uptime_us());
  if (server_.tx_pending() > 0) {
    const std::size_t w = b_.host_link.write(server_.tx_data(), server_.tx_pending());
    server_.consume_tx(w);
    c_.tx_bytes += static_cast<std::uint32_t>(w);
  }
  // The running new image confirms itself once the loop has run healthy.
  if (slots_.trial() && fw_.proc_.mode() != Mode::kFault && fw_.c_.cycles >= cfg_.confirm_cycles) slots_.confirm();
}

void LinkService::observe() {
  b_.cpu.irq_lock();
  const Mode m = fw_.proc_.mode();
  const std::uint32_t results = fw_.proc_.counters().selfcal_results;
  const double t = fw_.proc_.time_s();
  b_.cpu.irq_unlock();
  if (m == Mode::kSelfCal && prev_mode_ != Mode::kSelfCal && cal_ != link::CalState::kRunning) {
    cal_ = link::CalState::kRunning;
    run_start_s_ = t;
    run_total_s_ = fw_.cfg_.path.duration_s;
  }
  if (prev_mode_ == Mode::kSelfCal && m != Mode::kSelfCal) {
    if (results != results_seen_) {
      snapshot_results();
      cal_ = link::CalState::kDone;
    } else {
      cal_ = host_abort_ ? link::CalState::kAborted : link::CalState::kFailed;
    }
    run_end_s_ = t;
    host_abort_ = false;
  }
  results_seen_ = results;
  prev_mode_ = m;
}

void LinkService::snapshot_results() {
  link::Results r;
  r.cal_state = static_cast<std::uint8_t>(link::CalState::kDone);
  CalEstimates e;
  b_.cpu.irq_lock();
  const bool have = fw_.plugin_ != nullptr && fw_.plugin_->estimates(&e);
  const Quat q = fw_.proc_.aligned_attitude();
  const Mat3 P = fw_.proc_.fine_alignment().attitude_covariance();
  b_.cpu.irq_unlock();
  if (have) {
    r.model = e.model;
    r.duration_s = e.t_s;
    for (int i = 0; i < kNumImuParams; ++i) {
      const double k = imu_param_info(i).si_per_unit;
      r.params[i].value = imu_param_si(e.estimate, i) / k;
      r.params[i].sigma = e.sigma_si[i] / k;
    }
    r.have_filter = true;
    for (int i = 0; i < 3; ++i) {
      r.lever_total_mm[i].value = e.lever_sum_m[i] / units::kMm_m;
      r.lever_total_mm[i].sigma = e.lever_sum_sigma_m[i] / units::kMm_m;
    }
    r.path_s = e.path_s;
    r.epochs = e.epochs;
    r.scalar_updates = e.scalar_updates;
    r.gated = e.gated;
    r.recoveries = e.recoveries;
    r.covariance_resets = e.covariance_resets;
    r.calibrated_start = e.calibrated_start ? 1u : 0u;
    r.reference_attitude = e.reference_attitude ? 1u : 0u;
    r.relinearised_at_path_s = e.relinearised_at_path_s;
  }
  const AttitudeSigma a = attitude_sigma(q, P);
  r.roll_deg.value = a.roll_rad / units::kDeg_rad;
  r.roll_deg.sigma = a.roll_sigma_rad / units::kDeg_rad;
  r.pitch_deg.value = a.pitch_rad / units::kDeg_rad;
  r.pitch_deg.sigma = a.pitch_sigma_rad / units::kDeg_rad;
  r.heading_deg.value = a.heading_rad / units::kDeg_rad;
  r.heading_deg.sigma = a.heading_sigma_rad / units::kDeg_rad;
  results_ = r;
}

std::uint8_t LinkService::link_mode() const { return link_mode_of(fw_.proc_.mode()); }

std::uint8_t link_mode_of(Mode m) {
  switch (m) {
    case Mode::kBoot: return static_cast<std::uint8_t>(link::LinkMode::kBoot);
    case Mode::kCoarseAlign: return static_cast<std::uint8_t>(link::LinkMode::kCoarseAlign);
    case Mode::kFineAlign: return static_cast<std::uint8_t>(link::LinkMode::kFineAlign);
    case Mode::kSelfCal: return static_cast<std::uint8_t>(link::LinkMode::kCalibrating);
    case Mode::kNavigation: return static_cast<std::uint8_t>(link::LinkMode::kNavigating);
    case Mode::kFault: return static_cast<std::uint8_t>(link::LinkMode::kFault);
  }
  return static_cast<std::uint8_t>(link::LinkMode::kFault);
}

void LinkService::progress(float* p, float* elapsed, float* total) const {
  double e = 0.0;
  if (cal_ == link::CalState::kRunning) e = fw_.proc_.time_s() - run_start_s_;
  else if (cal_ != link::CalState::kNone) e = run_end_s_ - run_start_s_;
  if (e < 0.0) e = 0.0;
  double f = run_total_s_ > 0.0 ? e / run_total_s_ : 0.0;
  if (f > 1.0 || cal_ == link::CalState::kDone) f = 1.0;
  if (cal_ == link::CalState::kRunning && f > 0.999) f = 0.999f;  // 100 % only when done
  *p = static_cast<float>(f);
  *elapsed = static_cast<float>(e);
  *total = static_cast<float>(run_total_s_);
}

void LinkService::fill_status(link::StatusInfo* s) {
  s->fw_version = booted_ ? slots_.running_version() : cfg_.builtin_version;
  b_.cpu.irq_lock();
  s->mode = link_mode();
  progress(&s->cal_progress, &s->cal_elapsed_s, &s->cal_total_s);
  b_.cpu.irq_unlock();
  s->cal_state = static_cast<std::uint8_t>(cal_);
  s->uptime_ms = static_cast<std::uint32_t>(b_.clock.uptime_us() / 1000u);
}

void LinkService::fill_telemetry(link::Telemetry* t) {
  b_.cpu.irq_lock();
  const CycleProcessor& p = fw_.proc_;
  const Mode m = p.mode();
  t->t_s = p.time_s();
  t->mode = link_mode();
  t->cal_state = static_cast<std::uint8_t>(cal_);
  float el = 0.0f, tot = 0.0f;
  progress(&t->cal_progress, &el, &tot);
  const ProcessorConfig& pc = p.config();
  bool att = true;
  Quat q = p.aligned_attitude();
  if (p.strapdown().initialised()) {
    const nav::NavState& s = p.strapdown().state();
    t->lat_rad = s.lat_rad;
    t->lon_rad = s.lon_rad;
    t->height_m = static_cast<float>(s.h_m);
    for (int i = 0; i < 3; ++i) t->vel_enu_mps[i] = static_cast<float>(s.v_n_mps[i]);
    q = s.q_b_n;
  } else {
    t->lat_rad = pc.lat_rad;
    t->lon_rad = pc.lon_rad;
    t->height_m = static_cast<float>(pc.h_m);
    if (m == Mode::kFineAlign) {
      q = p.fine_alignment().q_b_n();
      const Vec3 v = p.fine_alignment().v_n_mps();
      for (int i = 0; i < 3; ++i) t->vel_enu_mps[i] = static_cast<float>(v[i]);
    } else {
      att = false;  // no attitude before the coarse solution
    }
  }
  if (att) {
    const nav::Euler e = nav::euler_from_quat(q);
    t->roll_deg = static_cast<float>(e.roll_rad / units::kDeg_rad);
    t->pitch_deg = static_cast<float>(e.pitch_rad / units::kDeg_rad);
    t->heading_deg = static_cast<float>(e.heading_rad / units::kDeg_rad);
  } else {
    t->roll_deg = t->pitch_deg = t->heading_deg = kNaN;
  }
  CalEstimates e;
  const bool est = m == Mode::kSelfCal && fw_.plugin_ != nullptr && fw_.plugin_->estimates(&e);
  const ImuParams& cur = p.compensation().params();
  for (int i = 0; i < kNumImuParams; ++i) {
    const double k = imu_param_info(i).si_per_unit;
    t->est[i] = static_cast<float>(imu_param_si(est ? e.estimate : cur, i) / k);
    t->sigma[i] = est ? static_cast<float>(e.sigma_si[i] / k) : kNaN;
  }
  b_.cpu.irq_unlock();
}

link::AckCode LinkService::start_calibration() {
  if (fw_.cfg_.path.n_stages <= 0 || fw_.plugin_ == nullptr) return link::AckCode::kRejected;
  b_.cpu.irq_lock();
  const Mode m = fw_.proc_.mode();
  bool ok = false;
  if (m == Mode::kBoot || m == Mode::kCoarseAlign || m == Mode::kFineAlign) ok = fw_.proc_.arm_path(true);
  else if (m == Mode::kNavigation) ok = fw_.proc_.request_path();
  else if (m == Mode::kSelfCal) ok = true;
  const double t = fw_.proc_.time_s();
  b_.cpu.irq_unlock();
  if (!ok) return link::AckCode::kWrongState;
  if (m == Mode::kSelfCal || cal_ == link::CalState::kRunning) return link::AckCode::kOk;  // attach
  host_abort_ = false;
  cal_ = link::CalState::kRunning;
  if (m == Mode::kNavigation) {
    run_start_s_ = t;
    run_total_s_ = fw_.cfg_.path.duration_s;
  } else {
    run_start_s_ = 0.0;
    run_total_s_ = fw_.cfg_.coarse_s + fw_.cfg_.fine_s + fw_.cfg_.path.duration_s;
  }
  return link::AckCode::kOk;
}

link::AckCode LinkService::abort_calibration() {
  b_.cpu.irq_lock();
  const Mode m = fw_.proc_.mode();
  const bool armed = fw_.proc_.path_armed();
  if ((m == Mode::kBoot || m == Mode::kCoarseAlign || m == Mode::kFineAlign) && armed) fw_.proc_.arm_path(false);
  b_.cpu.irq_unlock();
  if (m == Mode::kSelfCal) {
    host_abort_ = true;
    fw_.sched_.abort();  // the processor ends the path in the next cycle and restores the starting set
    return link::AckCode::kOk;
  }
  if ((m == Mode::kBoot || m == Mode::kCoarseAlign || m == Mode::kFineAlign) && armed) {
    cal_ = link::CalState::kAborted;
    run_end_s_ = run_start_s_;
    return link::AckCode::kOk;
  }
  return link::AckCode::kWrongState;
}

link::AckCode LinkService::reboot() { return link::AckCode::kOk; }

void LinkService::fill_results(link::Results* r) {
  if (cal_ == link::CalState::kDone || results_.cal_state == static_cast<std::uint8_t>(link::CalState::kDone)) {
    *r = results_;
    if (cal_ != link::CalState::kDone) r->cal_state = static_cast<std::uint8_t>(cal_);
    return;
  }
  *r = link::Results();
  r->cal_state = static_cast<std::uint8_t>(cal_);
}

void LinkService::read_params(link::ParamValues* p) {
  b_.cpu.irq_lock();
  const ImuParams cur = fw_.proc_.compensation().params();
  b_.cpu.irq_unlock();
  for (int i = 0; i < kNumImuParams; ++i) p->value[i] = imu_param_si(cur, i) / imu_param_info(i).si_per_unit;
}

link::AckCode LinkService::write_params(const link::ParamWrite& w, std::uint32_t* detail) {
  *detail = 0;
  b_.cpu.irq_lock();
  const Mode m = fw_.proc_.mode();
  ImuParams p = fw_.proc_.compensation().params();
  b_.cpu.irq_unlock();
  if (m == Mode::kSelfCal) return link::AckCode::kWrongState;  // the filter owns the set now
  for (int i = 0; i < w.count && i < kNumImuParams; ++i) {
    const int idx = w.index[i];
    if (idx < 0 || idx >= kNumImuParams) return link::AckCode::kMalformed;
    if (!imu_param_value_ok(w.value[i])) {  // e.g. a subnormal that would underflow to 0 in SI
      ++c_.param_refused;
      *detail = static_cast<std::uint32_t>(idx);
      return link::AckCode::kParamRange;
    }
    // SI in the store: it reads back as the same value or (a unit that is not a power of two) the
    // nearest double, 1 ulp off.
    imu_param_si(p, idx) = w.value[i] * imu_param_info(idx).si_per_unit;
  }
  const ParamCheck chk = check_imu_params(p);  // ranges and matrix condition (imu_params.h)
  if (chk.fault != ParamFault::kNone) {
    ++c_.param_refused;
    *detail = static_cast<std::uint32_t>(chk.index);
    return chk.fault == ParamFault::kSingular ? link::AckCode::kParamSingular : link::AckCode::kParamRange;
  }
  if (!check_.set(p)) {
    ++c_.param_refused;
    return link::AckCode::kRejected;  // the compensation refuses it: nothing stored or applied
  }
  ParamMeta meta;
  StoredParams sp;
  if (fw_.store_.load(&sp) == StoreStatus::kOk) meta.run_count = sp.meta.run_count;
  meta.source = kParamSourceLink;
  meta.estimate_time_s = fw_.proc_.time_s();
  if (fw_.store_.save(p, meta) != StoreStatus::kOk) {
    ++c_.param_refused;
    return link::AckCode::kRejected;
  }
  b_.cpu.irq_lock();
  const bool ok = fw_.proc_.set_params(p);
  b_.cpu.irq_unlock();
  if (!ok) return link::AckCode::kRejected;
  ++c_.param_writes;
  return link::AckCode::kOk;
}

link::AckCode LinkService::fw_begin(const link::ImageHeader& h) {
  if (h.target_id != cfg_.target_id || h.image_bytes == 0u || h.image_bytes > slots_.slot_capacity())
    return link::AckCode::kRejected;
  if (fw_.proc_.mode() == Mode::kSelfCal || slots_.trial()) return link::AckCode::kWrongState;
  return slots_.stage_begin(h) ? link::AckCode::kOk : link::AckCode::kRejected;
}

link::AckCode LinkService::fw_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) {
  return slots_.stage_write(offset, data, n) ? link::AckCode::kOk : link::AckCode::kRejected;
}

link::AckCode LinkService::fw_commit(const link::ImageHeader& h, const std::uint8_t tag[link::kImageTagBytes]) {
  return slots_.stage_commit(h, tag) ? link::AckCode::kOk : link::AckCode::kRejected;
}

link::AckCode LinkService::set_key(const std::uint8_t* key, std::size_t key_len) {
  // Authenticated under the key in force (the server checked it); the development key is never
  // stored on a production board, and a key that is not stored is not used.
  if (!key_allowed(key, key_len) || keys_.save(key, key_len) != StoreStatus::kOk) {
    ++c_.key_set_refused;
    return link::AckCode::kRejected;
  }
  std::memcpy(cfg_.key, key, key_len);
  for (std::size_t i = key_len; i < sizeof cfg_.key; ++i) cfg_.key[i] = 0u;
  cfg_.key_len = key_len;
  slots_.set_key(key, key_len);
  key_accepted_ = true;
  key_source_ = KeySource::kStored;
  ++c_.key_sets;
  return link::AckCode::kOk;
}

bool LinkService::store_auth_counter(std::uint64_t c) {
  counter_ = c;
  if (c <= mark_) return true;  // inside the reserved window: nothing to write
  // Write ahead: the new mark reserves the next kCounterReserve counters (saturating at 2^64 - 1).
  const std::uint64_t mark = c > ~std::uint64_t{0} - link::kCounterReserve ? ~std::uint64_t{0} : c + link::kCounterReserve;
  std::uint8_t p[kLogPayloadBytes] = {};
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(mark >> (8 * i));
  if (!auth_log_.append(p)) {
    ++c_.counter_store_failures;
    return false;
  }
  mark_ = mark;
  ++c_.counter_mark_writes;
  return true;
}

}  // namespace app
}  // namespace rins
