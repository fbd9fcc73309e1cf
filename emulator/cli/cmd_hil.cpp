// rins-emu hil: the emulated board behind a TCP link, for `rins --link tcp://HOST:PORT` (docs/host-tools.md).
//
// The board: the same chain `rins-emu calibrate` runs (calibrate_runner.h: FrameGenerator -> FPGA frame
// decode -> io::FrontEnd -> compensation -> coarse/fine alignment -> 43-state filter), stepped one 200 Hz
// navigation cycle at a time on board time, with the link endpoint (firmware/link LinkServer) serviced
// between cycles. So `rins calibrate --wait` + `rins results --json` give exactly what the offline
// `rins-emu calibrate` gives for the same scenario and seed. Board time runs as fast as the host allows
// (emulated time) or paced to the wall clock (--realtime). One host connection at a time; the board
// keeps running when the host disconnects.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "calibrate_runner.h"
#include "commands.h"
#include "link/server.h"
#include "link/sha256.h"

namespace {

using namespace rins;
using namespace rins::emu;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr std::uint32_t kHilFwVersion = (0u << 16) | (1u << 8) | 0u;  // 0.1.0
constexpr std::uint32_t kHilTargetId = 1;                              // board type of the emulated board

struct HilArgs {
  std::string scenario, listen = "127.0.0.1:5760", key_file, model = "paper";
  std::uint64_t seed = 0;
  bool have_seed = false, realtime = false, autostart = false;
  std::uint32_t board_id = 0xE0B0A4D1u;
};

class HilBoard final : public link::LinkHandler {
 public:
  HilBoard(const Scenario& s, const calrun::RunOptions& o) : scn_(s), opt_(o) {
    for (int i = 0; i < kNumImuParams; ++i) store_.value[i] = imu_param_si(s.prior, i) / imu_param_info(i).si_per_unit;
  }
  // Board time advances by one 5 ms cycle; returns true while a calibration runs (work to do).
  bool cycle() {
    uptime_us_ += 5000;
    if (!run_ || state_ != link::CalState::kRunning) return false;
    bool more = false;
    try {
      more = run_->step();
    } catch (const std::exception& e) {  // e.g. coarse alignment impossible: the procedure fails
      state_ = link::CalState::kFailed;
      results_.cal_state = static_cast<std::uint8_t>(state_);
      std::fprintf(stderr, "hil: calibration failed: %s\n", e.what());
      return false;
    }
    if (!more) {
      const calrun::RunResult& r = run_->result();
      results_.cal_state = static_cast<std::uint8_t>(link::CalState::kDone);
      results_.model = r.model == "traditional" ? 1 : 0;
      results_.duration_s = r.duration_s;
      for (int i = 0; i < kNumImuParams; ++i) {
        const ImuParamInfo& info = imu_param_info(i);
        results_.params[i].value = imu_param_si(r.estimate, i) / info.si_per_unit;
        results_.params[i].sigma = r.sigma_si[i] / info.si_per_unit;
        store_.value[i] = results_.params[i].value;  // the firmware stores the new set after self-cal
      }
      results_.roll_deg = {r.alignment.roll_rad / units::kDeg_rad, r.alignment.roll_sigma_rad / units::kDeg_rad};
      results_.pitch_deg = {r.alignment.pitch_rad / units::kDeg_rad, r.alignment.pitch_sigma_rad / units::kDeg_rad};
      results_.heading_deg = {r.alignment.heading_rad / units::kDeg_rad,
                              r.alignment.heading_sigma_rad / units::kDeg_rad};
      state_ = link::CalState::kDone;
      std::fprintf(stderr, "hil: calibration done at board time %.1f s\n", r.duration_s);
      return false;
    }
    return true;
  }
  std::uint64_t uptime_us() const { return uptime_us_; }
  bool calibrating() const { return state_ == link::CalState::kRunning; }

  // ---- LinkHandler --------------------------------------------------------------------------------
  void fill_status(link::StatusInfo* s) override {
    s->fw_version = fw_version_;
    s->mode = static_cast<std::uint8_t>(mode());
    s->cal_state = static_cast<std::uint8_t>(state_);
    s->uptime_ms = static_cast<std::uint32_t>(uptime_us_ / 1000u);
    if (run_) {
      s->cal_elapsed_s = static_cast<float>(run_->t_s());
      s->cal_total_s = static_cast<float>(run_->total_s());
      s->cal_progress = state_ == link::CalState::kDone ? 1.0f : static_cast<float>(run_->t_s() / run_->total_s());
    } else {
      s->cal_total_s = static_cast<float>(scn_.total_duration_s());
    }
  }
  void fill_telemetry(link::Telemetry* t) override {
    t->t_s = run_ ? run_->t_s() : uptime_us_ * 1e-6;
    t->mode = static_cast<std::uint8_t>(mode());
    t->cal_state = static_cast<std::uint8_t>(state_);
    t->cal_progress = run_ ? static_cast<float>(std::min(1.0, run_->t_s() / run_->total_s())) : 0.0f;
    // The base is static: the navigation position is the site's (the filter's nav state is internal).
    t->lat_rad = scn_.site.lat_deg * units::kDeg_rad;
    t->lon_rad = scn_.site.lon_deg * units::kDeg_rad;
    t->height_m = static_cast<float>(scn_.site.height_m);
    const bool have_filter = run_ && run_->path_started() && !run_->done();
    for (int i = 0; i < kNumImuParams; ++i) {
      const double k = imu_param_info(i).si_per_unit;
      if (have_filter) {
        t->est[i] = static_cast<float>(imu_param_si(run_->pipeline().filter().estimate(), i) / k);
        t->sigma[i] = static_cast<float>(run_->pipeline().filter().param_sigma(i) / k);
      } else if (state_ == link::CalState::kDone) {
        t->est[i] = static_cast<float>(results_.params[i].value);
        t->sigma[i] = static_cast<float>(results_.params[i].sigma);
      } else {
        t->est[i] = static_cast<float>(store_.value[i]);
        t->sigma[i] = NAN;
      }
    }
    if (state_ == link::CalState::kDone) {
      t->roll_deg = static_cast<float>(results_.roll_deg.value);
      t->pitch_deg = static_cast<float>(results_.pitch_deg.value);
      t->heading_deg = static_cast<float>(results_.heading_deg.value);
    } else {
      t->roll_deg = t->pitch_deg = t->heading_deg = NAN;
    }
  }
  link::AckCode start_calibration() override {
    if (state_ == link::CalState::kRunning) return link::AckCode::kWrongState;
    Scenario s = scn_;
    for (int i = 0; i < kNumImuParams; ++i) imu_param_si(s.prior, i) = store_.value[i] * imu_param_info(i).si_per_unit;
    try {
      run_ = std::make_unique<calrun::SyntheticRun>(s, opt_);
    } catch (const calrun::CalibInputError& e) {
      throw cli::InputError(e.what());
    }
    state_ = link::CalState::kRunning;
    results_ = link::Results();
    results_.cal_state = static_cast<std::uint8_t>(state_);
    std::fprintf(stderr, "hil: calibration started\n");
    return link::AckCode::kOk;
  }
  link::AckCode abort_calibration() override {
    if (state_ != link::CalState::kRunning) return link::AckCode::kWrongState;
    state_ = link::CalState::kAborted;
    results_.cal_state = static_cast<std::uint8_t>(state_);
    std::fprintf(stderr, "hil: calibration aborted\n");
    return link::AckCode::kOk;
  }
  link::AckCode reboot() override {
    reboot_pending_ = true;
    return link::AckCode::kOk;
  }
  void do_reboot() {
    reboot_pending_ = false;
    if (state_ == link::CalState::kRunning) state_ = link::CalState::kAborted;
    run_.reset();
    uptime_us_ = 0;
    if (staged_ok_) fw_version_ = staged_.fw_version;  // the committed image boots
    staged_ok_ = false;
    std::fprintf(stderr, "hil: reboot (firmware %u.%u.%u)\n", fw_version_ >> 16, (fw_version_ >> 8) & 0xFF,
                 fw_version_ & 0xFF);
  }
  bool reboot_pending() const { return reboot_pending_; }
  void fill_results(link::Results* r) override { *r = results_; }
  void read_params(link::ParamValues* p) override { *p = store_; }
  link::AckCode write_params(const link::ParamWrite& w) override {
    if (state_ == link::CalState::kRunning) return link::AckCode::kWrongState;
    for (int i = 0; i < w.count; ++i) store_.value[w.index[i]] = w.value[i];
    return link::AckCode::kOk;
  }
  link::AckCode fw_begin(const link::ImageHeader& h) override {
    if (h.target_id != kHilTargetId || h.image_bytes == 0 || h.image_bytes > (8u << 20))
      return link::AckCode::kRejected;
    if (state_ == link::CalState::kRunning) return link::AckCode::kWrongState;
    staging_.assign(h.image_bytes, 0xFF);
    staged_ok_ = false;
    return link::AckCode::kOk;
  }
  link::AckCode fw_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) override {
    if (offset + n > staging_.size()) return link::AckCode::kRejected;
    std::memcpy(staging_.data() + offset, data, n);
    return link::AckCode::kOk;
  }
  link::AckCode fw_commit(const link::ImageHeader& h) override {
    staged_ = h;
    staged_ok_ = true;
    std::fprintf(stderr, "hil: firmware image %u bytes committed, active after reboot\n", h.image_bytes);
    return link::AckCode::kOk;
  }
  std::uint64_t load_auth_counter() override { return auth_counter_; }
  void store_auth_counter(std::uint64_t c) override { auth_counter_ = c; }

 private:
  link::LinkMode mode() const {
    if (state_ == link::CalState::kFailed) return link::LinkMode::kFault;
    if (state_ != link::CalState::kRunning || !run_)
      return state_ == link::CalState::kDone ? link::LinkMode::kNavigating : link::LinkMode::kIdle;
    const double t = run_->t_s();
    if (t <= scn_.timeline.coarse_alignment_s) return link::LinkMode::kCoarseAlign;
    if (!run_->path_started()) return link::LinkMode::kFineAlign;
    return link::LinkMode::kCalibrating;
  }
  Scenario scn_;
  calrun::RunOptions opt_;
  std::unique_ptr<calrun::SyntheticRun> run_;
  link::CalState state_ = link::CalState::kNone;
  link::Results results_;
  link::ParamValues store_;
  std::uint64_t uptime_us_ = 0;
  std::uint64_t auth_counter_ = 0;
  std::uint32_t fw_version_ = kHilFwVersion;
  std::vector<std::uint8_t> staging_;
  link::ImageHeader staged_;
  bool staged_ok_ = false, reboot_pending_ = false;
};

std::vector<std::uint8_t> load_key(const std::string& path) {
  if (path.empty()) {  // the development key rins uses by default (host/src/client.cpp)
    static const char kText[] = "rins development link key v1";
    std::vector<std::uint8_t> k(32);
    link::Sha256::hash(kText, sizeof kText - 1, k.data());
    return k;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) throw cli::InputError("--key: cannot read " + path);
  const std::vector<std::uint8_t> raw((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::string hex;
  bool all_hex = true;
  for (std::uint8_t c : raw) {
    if (std::isspace(c)) continue;
    if (!std::isxdigit(c)) all_hex = false;
    hex += static_cast<char>(c);
  }
  std::vector<std::uint8_t> k;
  if (all_hex && hex.size() % 2 == 0 && hex.size() >= 64 && hex.size() <= 128) {
    for (std::size_t i = 0; i < hex.size(); i += 2) k.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  } else {
    k = raw;
  }
  if (k.size() < 32 || k.size() > link::kMaxAuthKeyBytes)
    throw cli::InputError("--key: " + path + ": key must be 32..64 raw bytes or 64..128 hex digits");
  return k;
}

int listen_on(const std::string& spec, int* port_out) {
  const auto colon = spec.rfind(':');
  if (colon == std::string::npos) throw cli::InputError("--listen: expected HOST:PORT, got '" + spec + "'");
  const std::string host = spec.substr(0, colon);
  int port = -1;
  try {
    port = std::stoi(spec.substr(colon + 1));
  } catch (...) {
  }
  if (port < 0 || port > 65535) throw cli::InputError("--listen: bad port in '" + spec + "'");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw cli::InputError("--listen: '" + host + "' is not an IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 || ::listen(fd, 2) < 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("--listen " + spec + ": " + err);
  }
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *port_out = ntohs(a.sin_port);
  return fd;
}

void run(const HilArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  calrun::RunOptions o;
  if (a.model == "paper") o.model = calib::CalibModel::kPaper;
  else if (a.model == "traditional") o.model = calib::CalibModel::kTraditional;
  else throw cli::InputError("--model: '" + a.model + "' is not paper or traditional");
  o.seed = a.have_seed ? a.seed : s.seed;
  o.convergence = true;
  const std::vector<std::uint8_t> key = load_key(a.key_file);
  HilBoard board(s, o);
  auto server = std::make_unique<link::LinkServer>(board, key.data(), key.size(), a.board_id);
  int port = 0;
  const int lfd = listen_on(a.listen, &port);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  std::printf("hil: listening on %s:%d (%s time, scenario %s, seed %llu)\n",
              a.listen.substr(0, a.listen.rfind(':')).c_str(), port, a.realtime ? "real" : "emulated",
              s.source.c_str(), static_cast<unsigned long long>(o.seed));
  std::fflush(stdout);
  if (a.autostart) board.start_calibration();

  int cfd = -1;
  std::uint8_t buf[4096];
  const auto wall0 = std::chrono::steady_clock::now();
  const std::uint64_t board0_us = board.uptime_us();
  while (!g_stop) {
    // Link service: accept, receive, hand bytes to the server, send what it queued.
    const bool busy = board.calibrating();
    pollfd p[2] = {{lfd, POLLIN, 0}, {cfd, POLLIN, 0}};
    const int timeout_ms = (busy && !a.realtime) ? 0 : 1;
    const int nfds = cfd >= 0 ? 2 : 1;
    if (::poll(p, static_cast<nfds_t>(nfds), timeout_ms) > 0) {
      if ((p[0].revents & POLLIN) && cfd < 0) {
        cfd = ::accept(lfd, nullptr, nullptr);
        if (cfd >= 0) {
          const int one = 1;
          ::setsockopt(cfd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          server = std::make_unique<link::LinkServer>(board, key.data(), key.size(), a.board_id);  // fresh session
        }
      }
      if (cfd >= 0 && (p[1].revents & (POLLIN | POLLHUP | POLLERR))) {
        const ssize_t n = ::recv(cfd, buf, sizeof buf, 0);
        if (n <= 0) {
          ::close(cfd);
          cfd = -1;
        } else {
          server->on_rx(buf, static_cast<std::size_t>(n));
        }
      }
    }
    // Board time: in emulated time a burst of cycles per pass while calibrating; otherwise (idle, or
    // --realtime) cycles follow the wall clock.
    int cycles = 0;
    if (busy && !a.realtime) {
      cycles = 20;
    } else {
      const double wall_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - wall0).count();
      const double due_us = wall_us - static_cast<double>(board.uptime_us() - board0_us);
      cycles = due_us > 0 ? static_cast<int>(std::min(200.0, due_us / 5000.0)) : 0;
    }
    for (int i = 0; i < cycles; ++i) {
      board.cycle();
      server->tick(board.uptime_us());
    }
    if (board.reboot_pending() && server->tx_pending() == 0) board.do_reboot();
    if (cfd >= 0) {
      while (server->tx_pending() > 0) {
        const ssize_t w = ::send(cfd, server->tx_data(), server->tx_pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
          server->consume_tx(static_cast<std::size_t>(w));
          continue;
        }
        if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        ::close(cfd);
        cfd = -1;
        break;
      }
    } else {
      server->consume_tx(server->tx_pending());  // nobody listening
    }
  }
  if (cfd >= 0) ::close(cfd);
  ::close(lfd);
  std::fprintf(stderr, "hil: stopped\n");
}

void setup(CLI::App& sub) {
  static HilArgs args;  // one per process, lives as long as the app (no heap, no leak report)
  HilArgs* a = &args;
  sub.add_option("--scenario", a->scenario, "scenario TOML file (docs/emulator.md)")->required();
  sub.add_option("--seed", a->seed, "noise seed, overrides the scenario's seed")
      ->each([a](const std::string&) { a->have_seed = true; });
  sub.add_option("--listen", a->listen, "HOST:PORT to listen on (IPv4; port 0 = any free port, printed)")
      ->capture_default_str();
  sub.add_flag("--realtime", a->realtime, "pace board time to the wall clock (default: emulated time, as fast as possible)");
  sub.add_option("--key", a->key_file, "MAC key file (32-64 raw bytes or hex); default: the development key");
  sub.add_option("--model", a->model, "paper | traditional [paper]");
  sub.add_option("--board-id", a->board_id, "board id the MAC tags are bound to");
  sub.add_flag("--autostart", a->autostart, "start the calibration at power-on, without a host command");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("hil", "Emulated board behind a TCP link for the rins host tool (HIL on a PC)", &setup);

}  // namespace
