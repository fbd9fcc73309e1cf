// rins-emu hil: the emulated board behind a TCP link, for `rins --link tcp://HOST:PORT`
// (docs/host-tools.md). The board is emu::Harness - the emulated board, the frame generator with the
// gimbal driven by the firmware's commands, and app::Firmware with its self-calibration and its link
// service (app::LinkService on hal::Board::host_link). This tool only moves bytes between one TCP
// client at a time and EmuBoard::host_send/host_receive, reboots the board when the firmware asks for
// it (end_boot + boot, the flash kept) and keeps the flash in --flash FILE.
//
// Board time: emulated (as fast as the PC allows) while a host is connected, from its first byte on
// (after a reboot: from the next byte), and standing still otherwise, so a host's first command
// always lands at the same point of a boot (a fresh boot is at t = 0 when the first request arrives); --realtime paces it to the wall clock,
// connected or not. Each boot runs without an end: after a calibration the board navigates on.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "emu/flash_file.h"
#include "emu/harness.h"
#include "emu/scenario.h"
#include "link/dev_key.h"

namespace {

using namespace rins;
using namespace rins::emu;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct HilArgs {
  std::string scenario, listen = "127.0.0.1:5760", key_file, model, flash_file;
  std::uint64_t seed = 0;
  bool have_seed = false, realtime = false, autostart = false, dev_key_remote = false;
  std::uint32_t board_id = 0xE0B0A4D1u;
};

std::vector<std::uint8_t> load_key(const std::string& path) {
  if (path.empty()) {  // the development key rins uses by default (link/dev_key.h)
    std::vector<std::uint8_t> k(link::kDevKeyBytes);
    link::development_key(k.data());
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

std::string version_text(std::uint32_t v) {
  return std::to_string(v >> 16) + "." + std::to_string((v >> 8) & 0xFFu) + "." + std::to_string(v & 0xFFu);
}

// The board side of the bridge: the harness, its flash file, the messages a board's console would show.
class Bridge {
 public:
  Bridge(Harness& h, std::string flash_file) : h_(h), flash_file_(std::move(flash_file)) {}
  void boot() {
    h_.boot();
    reported_boot_ = false;
    last_cal_ = link::CalState::kNone;
    mark_writes_ = 0;
  }
  void reboot() {
    h_.end_boot();
    save(h_.flash());
    std::fprintf(stderr, "hil: reboot\n");
    boot();
  }
  // One main-loop pass; false when the board has shut down.
  bool step() {
    if (!h_.step()) return false;
    app::LinkService* l = h_.link();
    if (!reported_boot_ && l->booted()) {
      reported_boot_ = true;
      std::fprintf(stderr, "hil: boot %d: firmware %s (%s)\n", h_.boots_started(),
                   version_text(l->slots().running_version()).c_str(), app::boot_outcome_name(l->boot_outcome()));
    }
    if (l->counters().counter_mark_writes != mark_writes_) {
      // The replay mark is written rarely (docs/protocol.md section 4): the file follows at once, so a
      // killed tool (the emulated power cut) never forgets a mark the board already relied on.
      mark_writes_ = l->counters().counter_mark_writes;
      save_if_changed(true);
    }
    if (l->cal_state() != last_cal_) {
      last_cal_ = l->cal_state();
      std::fprintf(stderr, "hil: calibration %s at board time %.1f s\n", link::cal_state_name(static_cast<std::uint8_t>(last_cal_)),
                   h_.processor().time_s());
    }
    return true;
  }
  double board_time_s() { return static_cast<double>(h_.board()->clock().now_ns()) * 1e-9; }
  // Writes the flash file when the flash changed (at most every 0.5 s of wall time unless forced).
  void save_if_changed(bool force) {
    if (flash_file_.empty()) return;
    const std::uint64_t ops = h_.board()->flash().operations();
    if (ops == saved_ops_ && h_.boots_started() == saved_boot_) return;
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_save_ < std::chrono::milliseconds(500)) return;
    save(h_.board()->flash().raw());
    saved_ops_ = ops;
    saved_boot_ = h_.boots_started();
    last_save_ = now;
  }

 private:
  void save(const std::vector<std::uint8_t>& img) {
    if (!flash_file_.empty()) save_flash_file(flash_file_, img);
  }
  Harness& h_;
  std::string flash_file_;
  bool reported_boot_ = false;
  std::uint32_t mark_writes_ = 0;
  link::CalState last_cal_ = link::CalState::kNone;
  std::uint64_t saved_ops_ = 0;
  int saved_boot_ = 0;
  std::chrono::steady_clock::time_point last_save_{};
};

void run(const HilArgs& a) {
  Scenario s;
  try {
    s = load_scenario(a.scenario);
  } catch (const ScenarioError& e) {
    throw cli::InputError(e.what());
  }
  if (!a.model.empty()) {
    if (a.model != "paper" && a.model != "traditional")
      throw cli::InputError("--model: '" + a.model + "' is not paper or traditional");
    s.filter.model = a.model;
  }
  HarnessOptions o;
  o.seed = a.have_seed ? a.seed : s.seed;
  o.convergence = false;
  o.endless = true;
  o.link = true;
  o.path_after_alignment = a.autostart;
  const std::vector<std::uint8_t> key = load_key(a.key_file);
  if (link::is_development_key(key.data(), key.size())) {
    // The public key authenticates nothing: only on this host unless asked for explicitly.
    const std::string host = a.listen.substr(0, a.listen.rfind(':'));
    if (host.rfind("127.", 0) != 0 && !a.dev_key_remote)
      throw cli::InputError("--listen " + a.listen +
                            ": refusing a non-loopback address with the public development key "
                            "(give the board its own key with --key FILE, or --allow-dev-key-remote)");
    std::fprintf(stderr,
                 "hil: WARNING: the board uses the public development link key%s: anyone who can reach it "
                 "can command it and flash it (--key FILE for a board key)\n",
                 host.rfind("127.", 0) != 0 ? " on a non-loopback address" : "");
  }
  std::memcpy(o.link_cfg.key, key.data(), key.size());
  o.link_cfg.key_len = key.size();
  o.link_cfg.board_id = a.board_id;
  std::unique_ptr<Harness> h;
  try {
    if (!a.flash_file.empty()) o.flash = load_flash_file(a.flash_file);
    h = std::make_unique<Harness>(s, o);
  } catch (const HarnessInputError& e) {
    throw cli::InputError(e.what());
  }
  int port = 0;
  const int lfd = listen_on(a.listen, &port);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  Bridge board(*h, a.flash_file);
  board.boot();  // the board boots when the tool starts
  std::printf("hil: listening on %s:%d (%s time, scenario %s, seed %llu)\n",
              a.listen.substr(0, a.listen.rfind(':')).c_str(), port, a.realtime ? "real" : "emulated",
              s.source.c_str(), static_cast<unsigned long long>(o.seed));
  std::fflush(stdout);

  int cfd = -1;
  bool host_spoke = false;  // the connected host has sent bytes (emulated time runs from then on)
  std::vector<std::uint8_t> out;  // board -> host, not yet accepted by the socket
  std::uint8_t buf[4096];
  auto wall0 = std::chrono::steady_clock::now();  // --realtime: board time since wall0 follows the clock
  double board0_s = board.board_time_s();
  bool alive = true;
  while (!g_stop && alive) {
    const bool run_board = a.realtime || (cfd >= 0 && host_spoke);
    pollfd p[2] = {{lfd, POLLIN, 0}, {cfd, static_cast<short>(POLLIN | (out.empty() ? 0 : POLLOUT)), 0}};
    const int nfds = cfd >= 0 ? 2 : 1;
    const int timeout_ms = run_board && !a.realtime ? 0 : (a.realtime ? 1 : 20);
    if (::poll(p, static_cast<nfds_t>(nfds), timeout_ms) > 0) {
      if ((p[0].revents & POLLIN) && cfd < 0) {
        cfd = ::accept(lfd, nullptr, nullptr);
        if (cfd >= 0) {
          const int one = 1;
          ::setsockopt(cfd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          host_spoke = false;
          out.clear();
          h->board()->host_receive();  // what was meant for the previous host
        }
      }
      if (cfd >= 0 && (p[1].revents & (POLLIN | POLLHUP | POLLERR))) {
        const ssize_t n = ::recv(cfd, buf, sizeof buf, 0);
        if (n <= 0) {
          ::close(cfd);
          cfd = -1;
        } else {
          h->board()->host_send(buf, static_cast<std::size_t>(n));
          host_spoke = true;
        }
      }
    }
    // Board passes: emulated time in bursts of up to 20 ms wall time; real time as the clock allows.
    if (a.realtime || (cfd >= 0 && host_spoke)) {
      const auto burst0 = std::chrono::steady_clock::now();
      for (int i = 0; i < 4000 && alive; ++i) {
        if (a.realtime) {
          const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
          if (board.board_time_s() - board0_s >= wall_s) break;
        } else if (std::chrono::steady_clock::now() - burst0 > std::chrono::milliseconds(20)) {
          break;
        }
        alive = board.step();
        const std::vector<std::uint8_t> tx = h->board()->host_receive();
        if (cfd >= 0) out.insert(out.end(), tx.begin(), tx.end());
        app::LinkService* l = h->link();
        if (alive && l->reboot_requested() && l->tx_idle()) {
          // The ack is out (collected above); the board restarts with its flash.
          if (cfd >= 0 && !out.empty()) {
            const ssize_t w = ::send(cfd, out.data(), out.size(), MSG_NOSIGNAL);
            if (w > 0) out.erase(out.begin(), out.begin() + w);
          }
          board.reboot();
          host_spoke = false;  // the new boot's time starts with the next request
          wall0 = std::chrono::steady_clock::now();
          board0_s = board.board_time_s();
          break;
        }
        if (!out.empty() && i % 16 == 15) break;  // answers go out promptly
      }
    }
    if (cfd >= 0 && !out.empty()) {
      const ssize_t w = ::send(cfd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (w > 0) {
        out.erase(out.begin(), out.begin() + w);
      } else if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        ::close(cfd);
        cfd = -1;
        out.clear();
      }
    }
    board.save_if_changed(false);
  }
  if (!alive) std::fprintf(stderr, "hil: the board has shut down (end of its input)\n");
  board.save_if_changed(true);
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
  sub.add_option("--flash", a->flash_file,
                 "flash image file (parameter store, replay counter, image slots): loaded at start if it exists, "
                 "written when the flash changes, at each reboot and at exit");
  sub.add_flag("--realtime", a->realtime,
               "pace board time to the wall clock, connected or not (default: emulated time, as fast as possible "
               "while a host is connected, standing still otherwise)");
  sub.add_option("--key", a->key_file,
                 "the board's key (the factory-provisioned key; 32-64 raw bytes or hex, rins keygen); default: the "
                 "public development key (warned about; loopback only)");
  sub.add_flag("--allow-dev-key-remote", a->dev_key_remote,
               "listen on a non-loopback address even with the public development key (anyone on the network "
               "can then command the board)");
  sub.add_option("--model", a->model, "paper | traditional: overrides the scenario's [filter] model");
  sub.add_option("--board-id", a->board_id, "board id the MAC tags are bound to")->capture_default_str();
  sub.add_flag("--autostart", a->autostart,
               "self-calibrate after fine alignment at every boot without a CAL_START (as rins-emu run does)");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("hil", "Emulated board (the firmware with its link) behind a TCP link for the rins host tool", &setup);

}  // namespace
