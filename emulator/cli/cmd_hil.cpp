// rins-emu hil: the emulated board behind a TCP link, for `rins --link tcp://HOST:PORT`
// (docs/host-tools.md). The board is emu::Harness - the emulated board, the frame generator with the
// gimbal driven by the firmware's commands, and app::Firmware with its self-calibration and its link
// service (app::LinkService on hal::Board::host_link). This tool is a bridge: it serves up to 16 TCP
// clients, decodes each client's frames (link::FrameDecoder), forwards their requests to the board's
// one host link one at a time under its own sequence numbers and routes each response back to the
// client that asked; telemetry runs on the board at the highest rate any client asked for and goes
// to each client at its own rate. It answers by itself only the bridge-level EMU_STEP and the kBusy
// refusal of a second writer (docs/protocol.md section 7), reboots the board when the firmware asks
// for it (end_boot + boot, the flash kept) and keeps the flash in --flash FILE.
//
// Board time (--clock): connected (default) = as fast as the PC allows while at least one client is
// connected, from the first request of a boot on, standing still otherwise; free = as fast as the PC
// allows, always; realtime = paced to the wall clock; lockstep = only the cycles clients ask for with
// EMU_STEP. Each boot runs without an end: after a calibration the board navigates on.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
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
#include "link/messages.h"
#include "link/server.h"
#include "link/sha256.h"

namespace {

using namespace rins;
using namespace rins::emu;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct HilArgs {
  std::string scenario, listen = "127.0.0.1:5760", key_file, model, flash_file, clock, recording;
  std::uint64_t seed = 0;
  bool have_seed = false, realtime = false, autostart = false, dev_key_remote = false;
  std::uint32_t board_id = 0xE0B0A4D1u;
  double idle_timeout_s = 30.0;  // wall time; 0 = never
  int frame_timeout_ms = 1000;   // wall time a half-sent frame may take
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
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 || ::listen(fd, 16) < 0) {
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
      const app::KeySource ks = l->key_source();
      std::fprintf(stderr, "hil: boot %d: firmware %s (%s), link key: %s\n", h_.boots_started(),
                   version_text(l->slots().running_version()).c_str(), app::boot_outcome_name(l->boot_outcome()),
                   ks == app::KeySource::kStored ? "stored (KEY_SET)" : (ks == app::KeySource::kFactory ? "factory" : "none"));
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

enum class ClockMode { kConnected, kFree, kRealtime, kLockstep };

const char* clock_name(ClockMode m) {
  switch (m) {
    case ClockMode::kConnected: return "connected";
    case ClockMode::kFree: return "free";
    case ClockMode::kRealtime: return "realtime";
    case ClockMode::kLockstep: return "lockstep";
  }
  return "?";
}

bool is_write(std::uint8_t id) {
  using link::MsgId;
  return id == static_cast<std::uint8_t>(MsgId::kCalStart) || id == static_cast<std::uint8_t>(MsgId::kCalAbort) ||
         id == static_cast<std::uint8_t>(MsgId::kParamWrite) || id == static_cast<std::uint8_t>(MsgId::kFwBegin) ||
         id == static_cast<std::uint8_t>(MsgId::kFwChunk) || id == static_cast<std::uint8_t>(MsgId::kFwCommit) ||
         id == static_cast<std::uint8_t>(MsgId::kReboot) || id == static_cast<std::uint8_t>(MsgId::kKeySet);
}

using WallClock = std::chrono::steady_clock;

// One TCP client: its own frame decoder (a half-sent frame stays here, never reaches the board),
// its unsent output and its telemetry subscription.
struct Client {
  int fd = -1;
  int id = 0;
  link::FrameDecoder dec;
  std::vector<std::uint8_t> out;
  float rate_hz = 0.0f;        // telemetry it asked for (board time)
  double next_tm_s = 0.0;      // board time its next telemetry frame is due
  WallClock::time_point last_rx, partial_since;
  bool partial = false;        // dec holds the start of a frame
  std::uint32_t tm_dropped = 0;
  std::uint32_t queued = 0;       // its requests waiting for the board
  std::uint32_t over_queue = 0;   // requests dropped: kMaxQueued already waiting
};

// A client request on its way to the board's single link.
struct Request {
  int client = 0;  // client id; 0: the bridge's own (telemetry rate)
  link::FrameHeader hdr;
  std::vector<std::uint8_t> payload;
};

// The TCP server: many clients, one board link. Requests go to the board one at a time with the
// bridge's own sequence numbers; each response goes back to the client that asked, with its seq.
class Server {
 public:
  static constexpr std::size_t kMaxClients = 16;
  static constexpr std::size_t kTelemetryBacklogBytes = 1u << 20;  // a client not reading loses telemetry
  static constexpr std::uint32_t kMaxQueued = 64;   // requests of one client waiting for the board
  static constexpr std::uint64_t kAnswerPasses = 400;  // no firmware answer within 2 s of board time: dropped

  Server(Harness& h, const HilArgs& a, ClockMode clock) : h_(h), a_(a), clock_(clock) {}

  void accept_from(int lfd) {
    const int fd = ::accept(lfd, nullptr, nullptr);
    if (fd < 0) return;
    if (clients_.size() >= kMaxClients) {
      std::fprintf(stderr, "hil: connection refused: %zu clients already\n", clients_.size());
      ::close(fd);
      return;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    auto c = std::make_unique<Client>();
    c->fd = fd;
    c->id = ++last_id_;
    c->last_rx = WallClock::now();
    clients_.push_back(std::move(c));
  }

  // Reads what the client sent and handles every complete frame; false when it hung up.
  bool receive(Client& c) {
    std::uint8_t buf[4096];
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
    if (n <= 0) return false;
    c.last_rx = WallClock::now();
    const std::uint8_t* p = buf;
    std::size_t left = static_cast<std::size_t>(n);
    for (;;) {
      link::Frame f;
      bool got = false;
      const std::size_t used = c.dec.feed(p, left, &f, &got);
      p += used;
      left -= used;
      if (got) on_client_frame(c, f);
      else if (left == 0) break;
    }
    const bool partial = c.dec.buffered() > 0;
    if (partial && !c.partial) c.partial_since = c.last_rx;
    c.partial = partial;
    return true;
  }

  // Whether the board should run now (by the clock mode); lockstep: only while a step is owed.
  bool board_runs() const {
    switch (clock_) {
      case ClockMode::kConnected: return !clients_.empty() && spoke_;
      case ClockMode::kFree:
      case ClockMode::kRealtime: return true;
      case ClockMode::kLockstep: return !steps_.empty();
    }
    return false;
  }

  // After one board pass: the board's output to the clients, the next request, steps, locks.
  void after_pass() {
    ++passes_;
    if (busy_) ++busy_passes_;
    drain_board();
    if (busy_ && busy_passes_ > kAnswerPasses) {
      std::fprintf(stderr, "hil: no answer from the firmware to message 0x%02X of client %d; dropped\n",
                   busy_req_.hdr.msg_id, busy_req_.client);
      busy_ = false;
    }
    if (!steps_.empty() && --steps_.front().left == 0) finish_step();
    forward_next();
  }

  // The board rebooted (its link and telemetry rate start afresh): the subscriptions are applied again.
  void on_reboot() {
    board_dec_.reset();
    busy_ = false;
    cal_holder_ = fw_holder_ = 0;
    passes_ = 0;
    spoke_ = false;
    board_rate_ = 0.0f;
    update_board_rate();
  }

  void housekeeping() {
    // Locks: a calibration holds only while it runs; the holder's disconnect frees both.
    if (cal_holder_ != 0 && (h_.link() == nullptr || h_.link()->cal_state() != link::CalState::kRunning))
      cal_holder_ = 0;
    const auto now = WallClock::now();
    for (auto& c : clients_) {
      if (c->fd < 0) continue;
      if (c->partial && now - c->partial_since > std::chrono::milliseconds(a_.frame_timeout_ms)) {
        std::fprintf(stderr, "hil: client %d: half-sent frame dropped after %d ms (%zu bytes)\n", c->id,
                     a_.frame_timeout_ms, c->dec.buffered());
        c->dec.reset();
        c->partial = false;
      }
      if (a_.idle_timeout_s > 0.0 && c->rate_hz <= 0.0f && !waiting(c->id) &&
          now - c->last_rx > std::chrono::duration<double>(a_.idle_timeout_s)) {
        std::fprintf(stderr, "hil: client %d idle for %g s: closed\n", c->id, a_.idle_timeout_s);
        drop(*c);
      }
    }
    remove_closed();
    forward_next();
  }

  // poll() set: the listening socket, then every client.
  std::vector<pollfd> poll_set(int lfd) const {
    std::vector<pollfd> p;
    p.push_back({lfd, POLLIN, 0});
    for (const auto& c : clients_) p.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
    return p;
  }
  // Handles poll() results (same order as poll_set).
  void serve(const std::vector<pollfd>& p) {
    if (p[0].revents & POLLIN) accept_from(p[0].fd);
    for (std::size_t i = 1; i < p.size(); ++i) {
      Client* c = find_fd(p[i].fd);
      if (c == nullptr) continue;
      if ((p[i].revents & (POLLIN | POLLHUP | POLLERR)) && !receive(*c)) drop(*c);
    }
    flush();
    remove_closed();
    forward_next();
  }
  // Sends what each client's socket accepts without blocking.
  void flush() {
    for (auto& c : clients_) {
      if (c->fd < 0 || c->out.empty()) continue;
      const ssize_t w = ::send(c->fd, c->out.data(), c->out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (w > 0) c->out.erase(c->out.begin(), c->out.begin() + w);
      else if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) drop(*c);
    }
  }
  bool output_pending() const {
    for (const auto& c : clients_)
      if (!c->out.empty()) return true;
    return false;
  }
  void close_all() {
    for (auto& c : clients_) drop(*c);
    remove_closed();
  }

 private:
  void on_client_frame(Client& c, const link::Frame& f) {
    using link::MsgId;
    const std::uint8_t id = f.hdr.msg_id;
    if (f.hdr.flags & link::kFlagResponse) return;  // clients send requests only
    if (id == static_cast<std::uint8_t>(MsgId::kEmuStep)) {
      link::EmuStep st;
      if (clock_ != ClockMode::kLockstep) return answer_ack(c, f.hdr, link::AckCode::kWrongState, 0);
      if (f.hdr.payload_ver != 1) return answer_ack(c, f.hdr, link::AckCode::kPayloadVersion, 0);
      if (!link::decode(f.payload, f.hdr.len, f.hdr.payload_ver, &st))
        return answer_ack(c, f.hdr, link::AckCode::kMalformed, 0);
      steps_.push_back(Step{c.id, f.hdr.seq, st.cycles});
      return;
    }
    if (refuse_if_busy(c, f.hdr)) return;
    Request r;
    r.client = c.id;
    r.hdr = f.hdr;
    r.payload.assign(f.payload, f.payload + f.hdr.len);
    link::TelemetryRate tr;
    if (id == static_cast<std::uint8_t>(MsgId::kSetTelemetry) && f.hdr.payload_ver == 1 &&
        link::decode(f.payload, f.hdr.len, 1, &tr)) {
      // The board runs at the highest rate any client asked for; this client gets its own.
      c.rate_hz = tr.rate_hz >= link::LinkServer::kMinTelemetryRateHz ? std::min(tr.rate_hz, 200.0f) : 0.0f;
      c.next_tm_s = 0.0;
      // The board's rate unchanged: answered here (a new SET_TELEMETRY would restart its schedule).
      if (max_rate() == board_rate_) return answer_ack(c, f.hdr, link::AckCode::kOk, 0);
      r.payload.resize(8);
      r.payload.resize(link::encode(link::TelemetryRate{max_rate()}, r.payload.data(), r.payload.size()));
      board_rate_ = max_rate();
    }
    if (c.queued >= kMaxQueued) {  // a client that does not wait for its answers
      if (c.over_queue++ == 0)
        std::fprintf(stderr, "hil: client %d: more than %u requests waiting; further ones dropped\n", c.id, kMaxQueued);
      return;
    }
    ++c.queued;
    queue_.push_back(std::move(r));
    spoke_ = true;
  }

  // One writer at a time: a write while another client holds the lock is answered kBusy at once.
  bool refuse_if_busy(Client& c, const link::FrameHeader& hdr) {
    if (!is_write(hdr.msg_id) || hdr.protocol != link::kProtocolVersion) return false;
    const int holder = cal_holder_ != 0 ? cal_holder_ : fw_holder_;
    if (holder == 0 || holder == c.id) return false;
    const link::BusyState why = cal_holder_ != 0 ? link::BusyState::kCalibration : link::BusyState::kFirmwareUpdate;
    answer_ack(c, hdr, link::AckCode::kBusy, static_cast<std::uint32_t>(why));
    return true;
  }

  void answer_ack(Client& c, const link::FrameHeader& req, link::AckCode code, std::uint32_t detail) {
    std::uint8_t p[8];
    const std::size_t n = link::encode(link::Ack{req.msg_id, code, detail}, p, sizeof p);
    send_to(c, static_cast<std::uint8_t>(link::MsgId::kAck), req.seq, p, n);
  }
  void send_to(Client& c, std::uint8_t msg_id, std::uint16_t seq, const std::uint8_t* p, std::size_t n) {
    link::FrameHeader h;
    h.msg_id = msg_id;
    h.flags = link::kFlagResponse;
    h.seq = seq;
    std::uint8_t frame[link::kMaxFrame];
    const std::size_t len = link::encode_frame(h, p, n, frame, sizeof frame);
    c.out.insert(c.out.end(), frame, frame + len);
  }

  float max_rate() const {
    float r = 0.0f;
    for (const auto& c : clients_)
      if (c->fd >= 0) r = std::max(r, c->rate_hz);
    return r;
  }
  // A bridge-own SET_TELEMETRY when the highest subscription changed.
  void update_board_rate() {
    const float r = max_rate();
    if (r == board_rate_) return;
    Request q;
    q.hdr.msg_id = static_cast<std::uint8_t>(link::MsgId::kSetTelemetry);
    q.payload.resize(8);
    q.payload.resize(link::encode(link::TelemetryRate{r}, q.payload.data(), q.payload.size()));
    queue_.push_front(std::move(q));
    board_rate_ = r;
  }

  void forward_next() {
    while (!busy_ && !queue_.empty()) {
      Request r = std::move(queue_.front());
      queue_.pop_front();
      Client* c = r.client != 0 ? find_id(r.client) : nullptr;
      if (r.client != 0 && c == nullptr) continue;  // its client has gone
      if (c != nullptr) --c->queued;
      if (c != nullptr && refuse_if_busy(*c, r.hdr)) continue;  // a lock taken while it waited
      busy_req_ = r;
      busy_seq_ = ++board_seq_;
      busy_req_.hdr.seq = busy_seq_;
      std::uint8_t frame[link::kMaxFrame];
      const std::size_t n = link::encode_frame(busy_req_.hdr, r.payload.data(), r.payload.size(), frame, sizeof frame);
      busy_req_.hdr.seq = r.hdr.seq;
      h_.board()->host_send(frame, n);
      busy_ = true;
      busy_passes_ = 0;
    }
  }

  // The board's output: responses to their client, telemetry to every subscriber at its rate.
  void drain_board() {
    const std::vector<std::uint8_t> tx = h_.board()->host_receive();
    const std::uint8_t* p = tx.data();
    std::size_t left = tx.size();
    for (;;) {
      link::Frame f;
      bool got = false;
      const std::size_t used = board_dec_.feed(p, left, &f, &got);
      p += used;
      left -= used;
      if (got) on_board_frame(f);
      else if (left == 0) break;
    }
  }

  void on_board_frame(const link::Frame& f) {
    const std::uint8_t* raw = f.payload - link::kHeaderBytes;
    const std::size_t raw_len = link::kHeaderBytes + f.hdr.len + link::kCrcBytes;
    if (!(f.hdr.flags & link::kFlagResponse)) {
      link::Telemetry t;
      if (f.hdr.msg_id != static_cast<std::uint8_t>(link::MsgId::kTelemetry) ||
          !link::decode(f.payload, f.hdr.len, f.hdr.payload_ver, &t))
        return;
      for (auto& c : clients_) {
        // due: at most half a 200 Hz cycle early (the board's frames fall on cycle times)
        if (c->fd < 0 || c->rate_hz <= 0.0f || t.t_s + 0.0025 < c->next_tm_s) continue;
        const double period = 1.0 / c->rate_hz;
        c->next_tm_s = c->next_tm_s + period > t.t_s ? c->next_tm_s + period : t.t_s + period;
        if (c->out.size() > kTelemetryBacklogBytes) {
          ++c->tm_dropped;
          continue;
        }
        c->out.insert(c->out.end(), raw, raw + raw_len);
      }
      return;
    }
    if (!busy_ || f.hdr.seq != busy_seq_) return;  // stale (its request was given up)
    busy_ = false;
    Client* c = busy_req_.client != 0 ? find_id(busy_req_.client) : nullptr;
    link::Ack ack;
    const bool ok = f.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kAck) &&
                    link::decode(f.payload, f.hdr.len, f.hdr.payload_ver, &ack) && ack.code == link::AckCode::kOk;
    const std::uint8_t req = busy_req_.hdr.msg_id;
    if (c != nullptr) {
      if (ok && req == static_cast<std::uint8_t>(link::MsgId::kCalStart)) cal_holder_ = c->id;
      if (ok && req == static_cast<std::uint8_t>(link::MsgId::kFwBegin)) fw_holder_ = c->id;
      link::FrameHeader h = f.hdr;
      h.seq = busy_req_.hdr.seq;
      std::uint8_t frame[link::kMaxFrame];
      const std::size_t n = link::encode_frame(h, f.payload, f.hdr.len, frame, sizeof frame);
        c->out.insert(c->out.end(), frame, frame + n);
    }
    if (req == static_cast<std::uint8_t>(link::MsgId::kFwCommit) && fw_holder_ == busy_req_.client) fw_holder_ = 0;
  }

  struct Step {
    int client;
    std::uint16_t seq;
    std::uint32_t left;
  };
  void finish_step() {
    const Step s = steps_.front();
    steps_.pop_front();
    Client* c = find_id(s.client);
    if (c == nullptr) return;
    link::EmuTime t;
    t.cycles = passes_;
    t.t_s = h_.processor().time_s();
    std::uint8_t p[16];
    const std::size_t n = link::encode(t, p, sizeof p);
    send_to(*c, static_cast<std::uint8_t>(link::MsgId::kEmuTime), s.seq, p, n);
  }

  // The client has a request queued or at the board, or a step running.
  bool waiting(int id) const {
    if (busy_ && busy_req_.client == id) return true;
    for (const Request& r : queue_)
      if (r.client == id) return true;
    for (const Step& s : steps_)
      if (s.client == id) return true;
    return false;
  }

  void drop(Client& c) {
    if (c.fd < 0) return;
    ::close(c.fd);
    c.fd = -1;
    if (cal_holder_ == c.id) cal_holder_ = 0;
    if (fw_holder_ == c.id) fw_holder_ = 0;
    if (c.tm_dropped > 0)
      std::fprintf(stderr, "hil: client %d: %u telemetry frames dropped (not read in time)\n", c.id, c.tm_dropped);
    if (c.over_queue > 0) std::fprintf(stderr, "hil: client %d: %u requests dropped (queue full)\n", c.id, c.over_queue);
    // its remaining steps are not run
    for (auto it = steps_.begin(); it != steps_.end();) it = it->client == c.id ? steps_.erase(it) : it + 1;
  }
  void remove_closed() {
    const std::size_t before = clients_.size();
    clients_.erase(std::remove_if(clients_.begin(), clients_.end(), [](const std::unique_ptr<Client>& c) { return c->fd < 0; }),
                   clients_.end());
    if (clients_.size() != before) update_board_rate();
  }
  Client* find_fd(int fd) {
    for (auto& c : clients_)
      if (c->fd == fd) return c.get();
    return nullptr;
  }
  Client* find_id(int id) {
    for (auto& c : clients_)
      if (c->id == id && c->fd >= 0) return c.get();
    return nullptr;
  }

  Harness& h_;
  const HilArgs& a_;
  ClockMode clock_;
  std::vector<std::unique_ptr<Client>> clients_;
  int last_id_ = 0;
  std::deque<Request> queue_;
  std::deque<Step> steps_;
  bool busy_ = false;  // a request is at the board
  Request busy_req_;   // its client and the client's seq
  std::uint16_t busy_seq_ = 0, board_seq_ = 0;
  std::uint64_t busy_passes_ = 0;
  link::FrameDecoder board_dec_;
  std::uint64_t passes_ = 0;  // main-loop passes of this boot
  bool spoke_ = false;        // a request arrived since the boot (--clock connected)
  float board_rate_ = 0.0f;
  int cal_holder_ = 0, fw_holder_ = 0;  // client ids holding the write lock (0: none)
};

ClockMode parse_clock(const HilArgs& a) {
  if (a.realtime) {
    if (!a.clock.empty() && a.clock != "realtime")
      throw cli::InputError("--realtime (= --clock realtime) contradicts --clock " + a.clock);
    return ClockMode::kRealtime;
  }
  if (a.clock.empty() || a.clock == "connected") return ClockMode::kConnected;
  if (a.clock == "free") return ClockMode::kFree;
  if (a.clock == "realtime") return ClockMode::kRealtime;
  if (a.clock == "lockstep") return ClockMode::kLockstep;
  throw cli::InputError("--clock: '" + a.clock + "' is not connected, free, realtime or lockstep");
}

void run(const HilArgs& a) {
  const ClockMode clock = parse_clock(a);
  if (a.frame_timeout_ms < 1) throw cli::InputError("--frame-timeout-ms: must be at least 1");
  if (!(a.idle_timeout_s >= 0.0)) throw cli::InputError("--idle-timeout-s: must be >= 0 (0 = never)");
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
  o.recording = a.recording;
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
  Server server(*h, a, clock);
  std::printf("hil: listening on %s:%d (clock %s, scenario %s, seed %llu)\n",
              a.listen.substr(0, a.listen.rfind(':')).c_str(), port, clock_name(clock), s.source.c_str(),
              static_cast<unsigned long long>(o.seed));
  std::fflush(stdout);

  auto wall0 = WallClock::now();  // realtime: board time since wall0 follows the clock
  double board0_s = board.board_time_s();
  bool alive = true;
  while (!g_stop && alive) {
    std::vector<pollfd> p = server.poll_set(lfd);
    const bool runs = server.board_runs();
    const int timeout_ms = runs && clock != ClockMode::kRealtime ? 0 : (clock == ClockMode::kRealtime ? 1 : 20);
    if (::poll(p.data(), static_cast<nfds_t>(p.size()), timeout_ms) > 0) server.serve(p);
    // Board passes in bursts of up to 20 ms wall time (realtime: as the clock allows); a burst ends
    // early when answers are waiting, so they go out promptly.
    const auto burst0 = WallClock::now();
    for (int i = 0; i < 4000 && alive && server.board_runs(); ++i) {
      if (clock == ClockMode::kRealtime) {
        const double wall_s = std::chrono::duration<double>(WallClock::now() - wall0).count();
        if (board.board_time_s() - board0_s >= wall_s) break;
      } else if (WallClock::now() - burst0 > std::chrono::milliseconds(20)) {
        break;
      }
      alive = board.step();
      if (!alive) break;
      server.after_pass();
      app::LinkService* l = h->link();
      if (l->reboot_requested() && l->tx_idle()) {
        // The ack is in its client's output (kept across the reboot); the board restarts with its flash.
        board.reboot();
        server.on_reboot();
        wall0 = WallClock::now();
        board0_s = board.board_time_s();
        break;
      }
      if (server.output_pending() && i % 16 == 15) break;
    }
    server.flush();
    server.housekeeping();
    board.save_if_changed(false);
  }
  if (!alive) std::fprintf(stderr, "hil: the board has shut down (end of its input)\n");
  board.save_if_changed(true);
  server.close_all();
  ::close(lfd);
  std::fprintf(stderr, "hil: stopped\n");
  h->end_boot();
  if (!h->input_damage().empty()) throw cli::DamagedInput("hil: the board ran on damaged input: " + h->input_damage());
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
  sub.add_option("--recording", a->recording,
                 "replay this recording as the board's frames (the board shuts down at its end); damaged input "
                 "ends the tool with exit status 3");
  sub.add_option("--clock", a->clock,
                 "board time: connected (default: as fast as the PC allows while a client is connected, from the "
                 "first request of a boot on, standing still otherwise) | free (as fast as possible, always) | "
                 "realtime (paced to the wall clock) | lockstep (only the cycles clients step with EMU_STEP, "
                 "`rins step N`; requests are served during stepped cycles)");
  sub.add_flag("--realtime", a->realtime, "same as --clock realtime");
  sub.add_option("--idle-timeout-s", a->idle_timeout_s,
                 "close a client that sent nothing for this long (wall time) and has no telemetry, request or step "
                 "pending; 0 = never")
      ->capture_default_str();
  sub.add_option("--frame-timeout-ms", a->frame_timeout_ms,
                 "drop a client's half-sent frame after this long (wall time); its next frame is served")
      ->capture_default_str();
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
  sub.footer(
      "Time: board time is the emulated board's virtual clock (status uptime, telemetry t_s). rins watch/record "
      "--rate-hz counts per second of board time; --idle-timeout-s, --frame-timeout-ms and rins --timeout-ms, "
      "record --duration-s are wall time. Clients: up to 16 at once; one writer at a time (a CAL_START, "
      "CAL_ABORT, PARAM_WRITE, FW_*, REBOOT while another client's calibration or image upload holds the "
      "board is answered 'busy', rins exit status 3).");
  sub.callback([a] { run(*a); });
}

cli::RegisterCommand reg("hil",
                        "Emulated board (the firmware with its link) behind a TCP server for rins clients "
                        "(several at once; telemetry rates are per second of board time, timeouts are wall time)",
                        &setup);

}  // namespace
