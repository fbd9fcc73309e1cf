// The TCP server of `rins-emu hil` (emulator/cli/cmd_hil.cpp): several clients at once, each response
// to the client that asked (sequence numbers remapped), telemetry per client at its own rate, one
// writer at a time (kBusy, `rins calibrate --wait` attaching to another client's calibration), the
// lockstep clock (EMU_STEP), idle and half-sent connections that delay nobody, and the resync of a
// session after stray bytes. Raw TCP clients speak the link protocol with firmware/link's codecs;
// the rins CLI runs as a process.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "link/auth.h"
#include "link/dev_key.h"
#include "link/frame.h"
#include "link/messages.h"
#include "proc.h"

using namespace rins;
using namespace rins::host::test;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kRins = RINS_BIN, kEmu = RINS_EMU_BIN;
const std::string kScenario = std::string(RINS_SOURCE_DIR) + "/tests/app/scenarios/calib-store-short.toml";

fs::path tmpdir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("rins_bridge_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<std::uint8_t> frame(link::MsgId id, std::uint16_t seq, const std::vector<std::uint8_t>& payload = {}) {
  link::FrameHeader h;
  h.msg_id = static_cast<std::uint8_t>(id);
  h.seq = seq;
  std::vector<std::uint8_t> out(link::kMaxFrame);
  out.resize(link::encode_frame(h, payload.data(), payload.size(), out.data(), out.size()));
  return out;
}

// A state-changing request signed with the development key for rins-emu hil's default board id.
std::vector<std::uint8_t> signed_frame(link::MsgId id, std::uint16_t seq, std::uint64_t counter) {
  std::uint8_t key[link::kDevKeyBytes];
  link::development_key(key);
  const std::uint8_t ver = link::auth_payload_version(static_cast<std::uint8_t>(id));
  std::vector<std::uint8_t> p(link::kAuthTrailerBytes);
  link::auth_wrap(key, sizeof key, static_cast<std::uint8_t>(id), ver, 0xE0B0A4D1u, counter, nullptr, 0, p.data(),
                  p.size());
  link::FrameHeader h;
  h.msg_id = static_cast<std::uint8_t>(id);
  h.payload_ver = ver;
  h.seq = seq;
  std::vector<std::uint8_t> out(link::kMaxFrame);
  out.resize(link::encode_frame(h, p.data(), p.size(), out.data(), out.size()));
  return out;
}

struct Got {
  link::FrameHeader hdr;
  std::vector<std::uint8_t> payload;
};

// A protocol client on a raw socket.
struct RawClient {
  int fd = -1;
  link::FrameDecoder dec;
  std::vector<double> telemetry_t_s;
  std::vector<Got> pending;
  explicit RawClient(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ~RawClient() {
    if (fd >= 0) ::close(fd);
  }
  void send(const std::vector<std::uint8_t>& b) const { ASSERT_EQ(::send(fd, b.data(), b.size(), MSG_NOSIGNAL), static_cast<ssize_t>(b.size())); }
  // The response with this seq within ms of wall time (responses to other seqs are kept for later
  // calls, telemetry on the way is collected).
  bool response(std::uint16_t seq, int ms, Got* out) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(ms);
    for (;;) {
      for (auto it = pending.begin(); it != pending.end(); ++it)
        if ((it->hdr.flags & link::kFlagResponse) && it->hdr.seq == seq) {
          *out = *it;
          pending.erase(it);
          return true;
        }
      const auto now = Clock::now();
      if (now >= deadline) return false;
      pollfd p{fd, POLLIN, 0};
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count());
      if (::poll(&p, 1, std::max(1, left)) <= 0) continue;
      std::uint8_t buf[8192];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return false;
      const std::uint8_t* q = buf;
      std::size_t rest = static_cast<std::size_t>(n);
      for (;;) {
        link::Frame f;
        bool got = false;
        const std::size_t used = dec.feed(q, rest, &f, &got);
        q += used;
        rest -= used;
        if (got) {
          if (f.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kTelemetry)) {
            link::Telemetry t;
            if (link::decode(f.payload, f.hdr.len, f.hdr.payload_ver, &t)) telemetry_t_s.push_back(t.t_s);
          } else {
            pending.push_back({f.hdr, std::vector<std::uint8_t>(f.payload, f.payload + f.hdr.len)});
          }
        } else if (rest == 0) {
          break;
        }
      }
    }
  }
  link::Ack ack(std::uint16_t seq, int ms) {
    Got g;
    link::Ack a;
    a.code = link::AckCode::kUnknownMessage;
    a.request = 0xFF;
    if (response(seq, ms, &g) && g.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kAck)) {
      EXPECT_TRUE(link::decode(g.payload.data(), g.payload.size(), g.hdr.payload_ver, &a));
    }
    return a;
  }
  // EMU_STEP: the board time after the cycles (t_s < 0: no answer).
  link::EmuTime step(std::uint16_t seq, std::uint32_t cycles, int ms = 10000) {
    std::vector<std::uint8_t> p(4);
    link::encode(link::EmuStep{cycles}, p.data(), p.size());
    send(frame(link::MsgId::kEmuStep, seq, p));
    Got g;
    link::EmuTime t;
    t.t_s = -1.0;
    if (response(seq, ms, &g) && g.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kEmuTime)) {
      EXPECT_TRUE(link::decode(g.payload.data(), g.payload.size(), g.hdr.payload_ver, &t));
    }
    return t;
  }
  bool status(std::uint16_t seq, int ms, link::StatusInfo* s) {
    send(frame(link::MsgId::kGetStatus, seq));
    Got g;
    return response(seq, ms, &g) && g.hdr.msg_id == static_cast<std::uint8_t>(link::MsgId::kStatus) &&
           link::decode(g.payload.data(), g.payload.size(), g.hdr.payload_ver, s);
  }
};

// Telemetry times at the given period of board time: the board's frames fall on 5 ms cycles, so
// each gap is the period within two cycles and the mean gap the period within 1 %.
void expect_period(const std::vector<double>& t, double period_s) {
  ASSERT_GE(t.size(), 4u);
  for (std::size_t i = 2; i < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], period_s, 0.0101) << i;
  EXPECT_NEAR((t.back() - t[1]) / static_cast<double>(t.size() - 2), period_s, 0.01 * period_s);
}

std::vector<std::uint8_t> rate_payload(float hz) {
  std::vector<std::uint8_t> p(4);
  link::encode(link::TelemetryRate{hz}, p.data(), p.size());
  return p;
}

}  // namespace

TEST(HilBridge, RecordWatchAndCalibrateWaitSideBySide) {
  const fs::path d = tmpdir("three");
  HilProcess hil(kEmu, "--scenario " + kScenario, (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  const std::string L = kRins + " --link " + hil.link() + " ";
  ProcResult rec, watch;
  std::thread t1([&] { rec = run(L + "record " + (d / "tm.csv").string() + " --csv --rate-hz 5 --duration-s 2"); });
  std::thread t2([&] { watch = run(L + "watch --rate-hz 2 --count 40"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const ProcResult cal = run(L + "calibrate --wait");
  t1.join();
  t2.join();
  EXPECT_EQ(cal.status, 0) << cal.out;
  EXPECT_NE(cal.out.find("100.0%"), std::string::npos) << cal.out;
  EXPECT_EQ(watch.status, 0) << watch.out;
  EXPECT_EQ(count_lines(watch.out), 40) << watch.out;
  ASSERT_EQ(rec.status, 0) << rec.out;
  // record at 5 Hz of board time: consecutive rows 0.2 s apart while watch asked for 2 Hz
  std::ifstream f(d / "tm.csv");
  std::string line;
  std::getline(f, line);
  std::vector<double> t;
  while (std::getline(f, line)) t.push_back(std::stod(line.substr(0, line.find(','))));
  expect_period(t, 0.2);
  fs::remove_all(d);
}

TEST(HilBridge, TelemetryPerClientRateAndResponsesToTheirOwnClient) {
  const fs::path d = tmpdir("rates");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --clock lockstep", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient a(hil.port), b(hil.port);
  ASSERT_GE(a.fd, 0);
  ASSERT_GE(b.fd, 0);
  // Both use seq 7 at the same time: each gets its own answer (a: STATUS, b: PARAMS), once.
  a.send(frame(link::MsgId::kSetTelemetry, 6, rate_payload(10.0f)));
  b.send(frame(link::MsgId::kSetTelemetry, 6, rate_payload(2.0f)));
  a.send(frame(link::MsgId::kGetStatus, 7));
  b.send(frame(link::MsgId::kParamRead, 7));
  RawClient stepper(hil.port);
  ASSERT_GT(stepper.step(1, 400).t_s, 0.0);  // 2 s of board time
  Got ga, gb;
  ASSERT_TRUE(a.response(7, 2000, &ga));
  ASSERT_TRUE(b.response(7, 2000, &gb));
  EXPECT_EQ(ga.hdr.msg_id, static_cast<std::uint8_t>(link::MsgId::kStatus));
  EXPECT_EQ(gb.hdr.msg_id, static_cast<std::uint8_t>(link::MsgId::kParams));
  EXPECT_FALSE(a.response(7, 200, &ga));  // exactly one response
  EXPECT_FALSE(b.response(7, 1, &gb));
  link::StatusInfo s;
  ASSERT_TRUE(link::decode(ga.payload.data(), ga.payload.size(), 1, &s));
  EXPECT_EQ(s.telemetry_rate_hz, 10.0f);  // the board runs at the highest rate asked for
  expect_period(a.telemetry_t_s, 0.1);
  expect_period(b.telemetry_t_s, 0.5);
  fs::remove_all(d);
}

TEST(HilBridge, EightClientsServedWhileAnIdleAndAHalfSentConnectionAreHeld) {
  const fs::path d = tmpdir("eight");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --frame-timeout-ms 60000", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient idle(hil.port), half(hil.port);
  ASSERT_GE(idle.fd, 0);
  ASSERT_GE(half.fd, 0);
  std::vector<std::uint8_t> st = frame(link::MsgId::kGetStatus, 1);
  st.resize(7);  // sync, header up to part of seq: the rest never comes
  half.send(st);
  std::vector<ProcResult> r(8);
  std::vector<std::thread> th;
  const auto t0 = Clock::now();
  for (int i = 0; i < 8; ++i) th.emplace_back([&, i] { r[i] = run(kRins + " --link " + hil.link() + " --timeout-ms 3000 status"); });
  for (auto& t : th) t.join();
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(r[i].status, 0) << r[i].out;
    EXPECT_NE(r[i].out.find("mode          "), std::string::npos) << r[i].out;
  }
  EXPECT_LT(wall_s, 3.0);  // nobody waited for a timeout
  // The half-sent connection is still served once it completes a frame.
  Got g;
  half.send(frame(link::MsgId::kGetStatus, 2));
  EXPECT_TRUE(half.response(2, 2000, &g));
  fs::remove_all(d);
}

TEST(HilBridge, HalfSentFrameIsDroppedAfterTheFrameTimeout) {
  const fs::path d = tmpdir("halfto");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --frame-timeout-ms 200", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient c(hil.port);
  ASSERT_GE(c.fd, 0);
  // A header that claims 1000 payload bytes, then silence: after 200 ms the bytes are dropped and a
  // request whose bytes would otherwise be taken as that payload is answered.
  std::vector<std::uint8_t> big = frame(link::MsgId::kParamWrite, 1, std::vector<std::uint8_t>(1000, 0x11));
  big.resize(40);
  c.send(big);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  Got g;
  c.send(frame(link::MsgId::kGetStatus, 2));
  EXPECT_TRUE(c.response(2, 1000, &g));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::ifstream f(d / "hil.log");
  const std::string log((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("half-sent frame dropped after 200 ms (40 bytes)"), std::string::npos) << log;
  fs::remove_all(d);
}

TEST(HilBridge, IdleClientIsClosedAfterTheIdleTimeout) {
  const fs::path d = tmpdir("idle");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --idle-timeout-s 0.3", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient c(hil.port);
  ASSERT_GE(c.fd, 0);
  std::uint8_t b;
  pollfd p{c.fd, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 3000), 1);
  EXPECT_EQ(::recv(c.fd, &b, 1, 0), 0);  // closed by the server
  fs::remove_all(d);
}

TEST(HilBridge, SecondWriterIsBusyAndCalibrateWaitAttaches) {
  const fs::path d = tmpdir("busy");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --clock lockstep", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient a(hil.port), b(hil.port);
  ASSERT_GE(a.fd, 0);
  ASSERT_GE(b.fd, 0);
  a.send(signed_frame(link::MsgId::kCalStart, 1, 1));
  ASSERT_GT(a.step(2, 1).t_s, -1.0);
  EXPECT_EQ(a.ack(1, 2000).code, link::AckCode::kOk);  // a holds the calibration
  // b's writes: answered at once (the board is not stepped), nothing reaches the board
  const link::MsgId writes[] = {link::MsgId::kCalAbort, link::MsgId::kCalStart, link::MsgId::kReboot, link::MsgId::kFwCommit};
  std::uint16_t seq = 10;
  for (link::MsgId w : writes) {
    b.send(frame(w, ++seq));
    const link::Ack k = b.ack(seq, 500);
    EXPECT_EQ(k.code, link::AckCode::kBusy) << static_cast<int>(w);
    EXPECT_EQ(k.request, static_cast<std::uint8_t>(w));
    EXPECT_EQ(k.detail, static_cast<std::uint32_t>(link::BusyState::kCalibration));
  }
  // The rins CLI: abort refused with exit status 3; calibrate --wait follows a's calibration.
  std::atomic<bool> done{false};
  std::thread stepper([&] {
    std::uint16_t s = 100;
    while (!done) a.step(++s, 400);  // 2 s of board time per step
  });
  const ProcResult ab = run(kRins + " --link " + hil.link() + " calibrate --abort");
  const ProcResult w = run(kRins + " --link " + hil.link() + " calibrate --wait");
  done = true;
  stepper.join();
  EXPECT_EQ(ab.status, 3) << ab.out;
  EXPECT_NE(ab.out.find("board busy: calibration running (started by another client)"), std::string::npos) << ab.out;
  EXPECT_EQ(count_lines(ab.out), 2) << ab.out;  // the development-key warning and the one failure line
  EXPECT_EQ(ab.out.rfind("rins: WARNING: using the public development link key", 0), 0u) << ab.out;
  EXPECT_EQ(w.status, 0) << w.out;
  EXPECT_NE(w.out.find("attaching"), std::string::npos) << w.out;
  EXPECT_NE(w.out.find("100.0%"), std::string::npos) << w.out;
  // The calibration is over: the lock is gone, b may write again (CAL_ABORT in navigation: the
  // firmware's own answer, wrong state).
  b.send(signed_frame(link::MsgId::kCalAbort, 50, 2));
  b.step(51, 2);
  EXPECT_EQ(b.ack(50, 2000).code, link::AckCode::kWrongState);
  fs::remove_all(d);
}

TEST(HilBridge, LockstepBoardTimeAdvancesByTheSteppedCyclesOnly) {
  const fs::path d = tmpdir("lockstep");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --clock lockstep", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient c(hil.port);
  ASSERT_GE(c.fd, 0);
  const link::EmuTime t0 = c.step(1, 10);
  ASSERT_EQ(t0.cycles, 10u);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // wall time passes, board time does not
  const link::EmuTime t1 = c.step(2, 200);
  EXPECT_EQ(t1.cycles, 210u);
  EXPECT_NEAR(t1.t_s - t0.t_s, 200 * 0.005, 1e-9);
  // A request waits for the next stepped cycle; its answer carries that cycle's time.
  c.send(frame(link::MsgId::kGetStatus, 3));
  Got g;
  EXPECT_FALSE(c.response(3, 300, &g));
  const link::EmuTime t2 = c.step(4, 1);
  ASSERT_TRUE(c.response(3, 1000, &g));
  link::StatusInfo s;
  ASSERT_TRUE(link::decode(g.payload.data(), g.payload.size(), 1, &s));
  EXPECT_EQ(t2.cycles, 211u);
  EXPECT_NEAR(s.uptime_ms * 1e-3, t2.t_s, 0.0051);
  // rins step N
  const ProcResult r = run(kRins + " --link " + hil.link() + " step 1000");
  ASSERT_EQ(r.status, 0) << r.out;
  char want[64];
  std::snprintf(want, sizeof want, "board time %.3f s (cycle 1211)", t2.t_s + 5.0);
  EXPECT_NE(r.out.find(want), std::string::npos) << r.out;
  // EMU_STEP to a board that is not in lockstep: refused by the bridge
  fs::remove_all(d);
}

TEST(HilBridge, StepRefusedUnlessLockstep) {
  const fs::path d = tmpdir("nostep");
  HilProcess hil(kEmu, "--scenario " + kScenario, (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  const ProcResult r = run(kRins + " --link " + hil.link() + " step 10");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("--clock lockstep"), std::string::npos) << r.out;
  fs::remove_all(d);
}

TEST(HilBridge, StrayBytesThenTheNextRequestIsAnsweredAtOnce) {
  const fs::path d = tmpdir("stray");
  HilProcess hil(kEmu, "--scenario " + kScenario, (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient c(hil.port);
  ASSERT_GE(c.fd, 0);
  link::StatusInfo s;
  ASSERT_TRUE(c.status(1, 2000, &s));
  std::vector<std::uint8_t> truncated = frame(link::MsgId::kParamWrite, 2, std::vector<std::uint8_t>(1000, 0x22));
  truncated.resize(30);
  const std::vector<std::vector<std::uint8_t>> stray = {
      {0x00, 0x13, 0x37, 0xFF, 0x5A, 0x01}, {0xA5, 0x5A}, {0xA5, 0x5A, 0xA5, 0x5A}, truncated};
  std::uint16_t seq = 300;  // the stray sync bytes read this seq as a 300-byte payload length
  for (const auto& g : stray) {
    std::vector<std::uint8_t> b = g;
    const std::vector<std::uint8_t> req = frame(link::MsgId::kGetStatus, ++seq);
    b.insert(b.end(), req.begin(), req.end());
    c.send(b);
    Got got;
    const auto t0 = Clock::now();
    EXPECT_TRUE(c.response(seq, 1000, &got)) << "after " << g.size() << " stray bytes";
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 0.5);
  }
  fs::remove_all(d);
}

TEST(HilBridge, RequestsBeyondTheQueueBoundAreDroppedAndLogged) {
  const fs::path d = tmpdir("queue");
  HilProcess hil(kEmu, "--scenario " + kScenario + " --clock lockstep", (d / "hil.log").string());
  ASSERT_GT(hil.port, 0);
  RawClient c(hil.port), stepper(hil.port);
  ASSERT_GE(c.fd, 0);
  std::vector<std::uint8_t> burst;
  for (std::uint16_t seq = 1; seq <= 100; ++seq) {
    const std::vector<std::uint8_t> f = frame(link::MsgId::kGetStatus, seq);
    burst.insert(burst.end(), f.begin(), f.end());
  }
  c.send(burst);  // 64 waiting (one segment: none forwarded yet), 36 dropped
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_GT(stepper.step(1, 400).t_s, 0.0);
  Got g;
  for (std::uint16_t seq = 1; seq <= 64; ++seq) EXPECT_TRUE(c.response(seq, 1000, &g)) << seq;
  EXPECT_FALSE(c.response(65, 300, &g));
  c.send(frame(link::MsgId::kGetStatus, 200));  // the client is served again
  stepper.step(2, 2);
  EXPECT_TRUE(c.response(200, 1000, &g));
  ::close(c.fd);
  c.fd = -1;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::ifstream f(d / "hil.log");
  const std::string log((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("more than 64 requests waiting"), std::string::npos) << log;
  EXPECT_NE(log.find("36 requests dropped (queue full)"), std::string::npos) << log;
  fs::remove_all(d);
}

TEST(HilBridge, FreeClockRunsWithoutClientsRealtimeFollowsTheWallClock) {
  const fs::path d = tmpdir("clocks");
  {
    HilProcess hil(kEmu, "--scenario " + kScenario + " --clock free", (d / "free.log").string());
    ASSERT_GT(hil.port, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // nobody connected
    link::StatusInfo s1, s2;
    {
      RawClient c(hil.port);
      ASSERT_TRUE(c.status(1, 2000, &s1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // nobody connected again
    RawClient c(hil.port);
    ASSERT_TRUE(c.status(2, 2000, &s2));
    EXPECT_GT(s1.uptime_ms, 5000u);  // ran faster than real time before the first client
    EXPECT_GT(s2.uptime_ms, s1.uptime_ms + 5000u);
  }
  {
    const auto t0 = Clock::now();
    HilProcess hil(kEmu, "--scenario " + kScenario + " --clock realtime", (d / "rt.log").string());
    ASSERT_GT(hil.port, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    RawClient c(hil.port);
    link::StatusInfo s;
    ASSERT_TRUE(c.status(1, 2000, &s));
    const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_LE(s.uptime_ms * 1e-3, wall_s + 0.01);
    EXPECT_GE(s.uptime_ms * 1e-3, 0.3 * wall_s);
  }
  fs::remove_all(d);
}
