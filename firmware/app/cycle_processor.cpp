#include "app/cycle_processor.h"

#include <cmath>

#include "io/front_end.h"
#include "nav/attitude.h"

namespace rins {
namespace app {

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::kBoot: return "boot";
    case Mode::kCoarseAlign: return "coarse-align";
    case Mode::kFineAlign: return "fine-align";
    case Mode::kSelfCal: return "calibrating";
    case Mode::kNavigation: return "navigating";
    case Mode::kFault: return "fault";
  }
  return "?";
}

Mat3 CycleProcessor::base_attitude(const Mat3& C_b_n, double outer_rad, double inner_rad) {
  const Mat3 C_b_t = nav::rot_x(outer_rad) * nav::rot_z(inner_rad);
  return C_b_n * C_b_t.transpose();
}

void CycleProcessor::configure(const ProcessorConfig& cfg, CalibrationPlugin* plugin) {
  cfg_ = cfg;
  plugin_ = plugin;
  nav_.set_config(cfg.strapdown);
  fine_.set_config(cfg.fine);
  coarse_.set_config(cfg.coarse);
  coarse_.reset();
  path_armed_ = cfg.rotation_path && cfg.path_after_alignment;
}

bool CycleProcessor::arm_path(bool armed) {
  if (mode_ != Mode::kBoot && mode_ != Mode::kCoarseAlign && mode_ != Mode::kFineAlign) return false;
  path_armed_ = armed && cfg_.rotation_path;
  return path_armed_ == armed;
}

bool CycleProcessor::request_path() {
  if (mode_ != Mode::kNavigation || !cfg_.rotation_path || !nav_.initialised()) return false;
  path_req_ = true;
  return true;
}

void CycleProcessor::set_mode(Mode m) {
  if (m != mode_) ++c_.mode_changes;
  mode_ = m;
}

void CycleProcessor::start(const ImuParams& params, bool from_store, std::uint32_t run_count) {
  if (!comp_.set(params)) comp_.set(ImuParams());
  run_count_ = run_count;
  if (!from_store) out_flags_ |= kOutNoStoredParams;
  coarse_.reset();
  set_mode(cfg_.start_in_navigation ? Mode::kNavigation : Mode::kCoarseAlign);
}

bool CycleProcessor::take_path_start(double* t_s) {
  if (!path_start_req_) return false;
  path_start_req_ = false;
  if (t_s != nullptr) *t_s = path_start_t_s_;
  return true;
}

bool CycleProcessor::take_save(ImuParams* params, ParamMeta* meta) {
  if (!save_req_) return false;
  save_req_ = false;
  if (params != nullptr) *params = params_to_save_;
  if (meta != nullptr) *meta = meta_to_save_;
  return true;
}

void CycleProcessor::process(const IncrementCycle& cyc, const PathStatus& path) {
  mark(Stage::kInput);
  if (cyc.n < 1 || cyc.n > IncrementCycle::kMaxSamples || cyc.dtheta_rad == nullptr || cyc.dv_mps == nullptr ||
      !(cyc.dt_s > 0.0) || !(cyc.dt_s < 1.0)) {
    ++c_.rejected_cycles;
    return;
  }
  ++c_.cycles;
  const std::uint16_t cf = cyc.flags;
  if ((cf & io::kCycleInvalid) != 0u) out_flags_ |= kOutCycleInvalid;
  if ((cf & io::kCycleBridged) != 0u) out_flags_ |= kOutBridged;
  if ((cf & io::kCycleOverflow) != 0u) out_flags_ |= kOutOverflow;
  if ((cf & io::kCycleResync) != 0u) out_flags_ |= kOutResync;
  if ((cf & io::kCycleFogInvalid) != 0u) out_flags_ |= kOutFogInvalid;
  if ((cf & io::kCycleEncoderStale) != 0u) out_flags_ |= kOutEncoderStale;
  if ((cf & io::kCyclePigaOverrange) != 0u) out_flags_ |= kOutPigaOverrange;
  if ((cf & io::kCyclePriming) != 0u) {
    ++c_.priming_cycles;
    return;
  }
  if ((cf & io::kCycleInvalid) != 0u) ++c_.invalid_cycles;
  const int n = cyc.n;
  const double Ts = cyc.dt_s;
  for (int i = 0; i < n; ++i) {
    dth_[i] = cyc.dtheta_rad[i];
    dv_[i] = cyc.dv_mps[i];
    comp_.apply(&dth_[i], &dv_[i], Ts);
  }
  mark(Stage::kCompensation);
  const double T = Ts * n;
  t_s_ = cyc.t_s;
  enc_outer_rad_ = cyc.enc_outer_rad;
  enc_inner_rad_ = cyc.enc_inner_rad;
  enc_stale_ = (cf & io::kCycleEncoderStale) != 0u;
  const bool valid = (cf & io::kCycleInvalid) == 0u;
  bool work_marked = false;

  switch (mode_) {
    case Mode::kBoot:
    case Mode::kFault:
      break;
    case Mode::kCoarseAlign: {
      if (coarse_end_s_ == 0.0) coarse_end_s_ = cfg_.coarse_s;
      Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
      for (int i = 0; i < n; ++i) {
        sum_th += dth_[i];
        sum_dv += dv_[i];
      }
      if (valid) coarse_.add_cycle(sum_th, sum_dv, T);
      if (t_s_ >= coarse_end_s_) {
        Quat q;
        if (coarse_.solve(cfg_.lat_rad, cfg_.h_m, &q) == nav::CoarseStatus::kOk) {
          q_aligned_ = q;
          nav::FineConfig fc = cfg_.fine;  // lever-arm velocity of sway from the current parameters
          fc.lever_b_m = comp_.params().lever_outer_m + comp_.params().lever_inner_m;
          fine_.set_config(fc);
          fine_.start(q, cfg_.lat_rad, cfg_.h_m, t_s_);
          fine_end_s_ = coarse_end_s_ + cfg_.fine_s;
          set_mode(Mode::kFineAlign);
        } else {
          ++c_.coarse_failures;  // retry over a new window
          coarse_.reset();
          coarse_end_s_ = t_s_ + cfg_.coarse_s;
        }
      }
      break;
    }
    case Mode::kFineAlign: {
      nav::CompensatedIncrements ci;
      nav::compensate_increments(dth_, dv_, n, nullptr, nullptr, cfg_.strapdown.comp, &ci);
      fine_.step(ci.dphi_rad, ci.dv_b_mps, T);
      if (t_s_ >= fine_end_s_) end_of_fine_alignment();
      break;
    }
    case Mode::kSelfCal:
    case Mode::kNavigation: {
      if (!nav_.initialised()) {
        // start_in_navigation: the state given is the state at the start of this cycle.
        nav_.init(cfg_.initial_state, t_s_ - T);
        nav_start_s_ = t_s_ - T;
      }
      if (nav_.update(dth_, dv_, n, Ts) != nav::UpdateStatus::kOk) ++c_.nav_rejected;
      mark(Stage::kModeWork);
      work_marked = true;
      if (mode_ == Mode::kSelfCal) {
        selfcal_cycle(cyc, path);  // marks kSelfCal
      } else if (path_req_) {
        path_req_ = false;
        const nav::NavState s = nav_.state();
        begin_path(s);
      }
      break;
    }
  }
  if (!work_marked) mark(Stage::kModeWork);
  if (++cycles_since_out_ >= cfg_.output_decimation) {
    cycles_since_out_ = 0;
    emit_record();
  }
  mark(Stage::kOutput);
}

void CycleProcessor::end_of_fine_alignment() {
  q_aligned_ = fine_.q_b_n();
  nav::NavState s;
  s.q_b_n = fine_.q_b_n();
  s.v_n_mps = Vec3::Zero();
  s.lat_rad = cfg_.lat_rad;
  s.lon_rad = cfg_.lon_rad;
  s.h_m = cfg_.h_m;
  const bool selfcal = cfg_.rotation_path && path_armed_;
  if (selfcal) begin_path(s);  // sets the height mode the strapdown starts with
  else nav_.set_height_mode(cfg_.strapdown.height_mode, cfg_.h_m);
  nav_.init(s, t_s_);
  nav_start_s_ = t_s_;
  set_mode(selfcal ? Mode::kSelfCal : Mode::kNavigation);
}

void CycleProcessor::begin_path(const nav::NavState& s) {
  path_start_t_s_ = t_s_;
  path_start_req_ = true;
  params_before_selfcal_ = comp_.params();
  const bool plugin_active = plugin_ != nullptr && plugin_->begin(s, t_s_, comp_.params());
  // An active self-calibration filter measures the height every epoch and models its error: the
  // vertical channel runs free on the path (the configured mode again afterwards). Without one (no
  // plug-in, or it stays inactive) the configured mode holds it.
  nav_.set_height_mode(plugin_active ? nav::HeightMode::kFree : cfg_.strapdown.height_mode, cfg_.h_m);
  set_mode(Mode::kSelfCal);
}

void CycleProcessor::selfcal_cycle(const IncrementCycle& cyc, const PathStatus& path) {
  if (plugin_ != nullptr) {
    CalCycle cc;
    cc.t_s = t_s_;
    cc.T_s = cyc.dt_s * cyc.n;
    cc.valid = (cyc.flags & io::kCycleInvalid) == 0u;
    cc.flags = cyc.flags;
    cc.n_samples = cyc.n;
    cc.dtheta_rad = dth_;
    cc.dv_mps = dv_;
    cc.nav = &nav_.last_cycle();
    cc.state = &nav_.state();
    cc.enc_outer_rad = enc_outer_rad_;
    cc.enc_inner_rad = enc_inner_rad_;
    cc.gimbal_moving = path.moving;
    plugin_->on_cycle(cc);
    NavCorrection corr;
    if (plugin_->take_nav_correction(&corr))
      nav_.correct(corr.phi_n_rad, corr.dv_n_mps, corr.dlat_rad, corr.dlon_rad, corr.dh_m);
    ImuParams p;
    if (plugin_->take_params(&p)) {
      comp_.set(p);
      calib::SizeVec sz;
      if (plugin_->take_size_effect(&sz)) comp_.set_size_effect(sz);
    }
  }
  mark(Stage::kSelfCal);
  if (path_start_req_ || !(path.finished || path.aborted)) return;
  const bool done = path.finished;
  ImuParams fin = comp_.params();
  const bool have = plugin_ != nullptr && plugin_->end(done, &fin);
  // No result (aborted path, refused estimates): back to the set the run started from, not the
  // intermediate estimates the plug-in fed to the compensation on the way.
  if (!have && plugin_ != nullptr) comp_.set(params_before_selfcal_);
  if (have) {
    comp_.set(fin);
    ++c_.selfcal_results;
    if (cfg_.save_after_selfcal && done) {
      params_to_save_ = fin;
      meta_to_save_.estimate_time_s = t_s_;
      meta_to_save_.duration_s = t_s_ - path_start_t_s_;
      meta_to_save_.source = 1;
      meta_to_save_.run_count = ++run_count_;
      save_req_ = true;
    }
  }
  nav_.set_height_mode(cfg_.strapdown.height_mode, cfg_.h_m);  // a held height: the site's again
  set_mode(Mode::kNavigation);
}

void CycleProcessor::emit_record() {
  NavRecord r;
  r.t_s = t_s_;
  r.mode = mode_;
  r.flags = out_flags_;
  out_flags_ = 0;
  r.cycle = c_.cycles;
  r.enc_outer_rad = enc_outer_rad_;
  r.enc_inner_rad = enc_inner_rad_;
  Mat3 C = Mat3::Identity();
  if (nav_.initialised()) {
    const nav::NavState& s = nav_.state();
    r.lat_rad = s.lat_rad;
    r.lon_rad = s.lon_rad;
    r.h_m = s.h_m;
    r.v_n_mps = s.v_n_mps;
    C = s.q_b_n.toRotationMatrix();
  } else {
    r.lat_rad = cfg_.lat_rad;
    r.lon_rad = cfg_.lon_rad;
    r.h_m = cfg_.h_m;
    r.v_n_mps = mode_ == Mode::kFineAlign ? fine_.v_n_mps() : Vec3(Vec3::Zero());
    C = (mode_ == Mode::kFineAlign ? fine_.q_b_n() : q_aligned_).toRotationMatrix();
  }
  const nav::Euler e = nav::euler_from_dcm(C);
  r.roll_rad = e.roll_rad;
  r.pitch_rad = e.pitch_rad;
  r.heading_rad = e.heading_rad;
  const nav::Euler eb = nav::euler_from_dcm(base_attitude(C, enc_outer_rad_, enc_inner_rad_));
  r.base_roll_rad = eb.roll_rad;
  r.base_pitch_rad = eb.pitch_rad;
  r.base_heading_rad = eb.heading_rad;
  if (ring_len_ == kOutputRing) {
    ring_head_ = (ring_head_ + 1) % kOutputRing;
    --ring_len_;
    ++c_.output_dropped;
  }
  ring_[(ring_head_ + ring_len_) % kOutputRing] = r;
  ++ring_len_;
}

bool CycleProcessor::pop_output(NavRecord* out) {
  const bool have = ring_len_ > 0;
  if (have) {
    *out = ring_[ring_head_];
    ring_head_ = (ring_head_ + 1) % kOutputRing;
    --ring_len_;
  }
  return have;
}

}  // namespace app
}  // namespace rins
