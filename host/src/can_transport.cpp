#include "can_transport.h"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <vector>

namespace rins::host {

std::uint64_t monotonic_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

// ---- SocketCAN --------------------------------------------------------------------------------------
namespace {
class SocketCanBus final : public CanBus {
 public:
  SocketCanBus(int fd, std::string iface) : fd_(fd), iface_(std::move(iface)) {}
  ~SocketCanBus() override { ::close(fd_); }
  void send(const link::CanFrame& f) override {
    can_frame cf{};
    cf.can_id = f.id > 0x7FF ? (f.id | CAN_EFF_FLAG) : f.id;
    cf.can_dlc = f.dlc;
    std::memcpy(cf.data, f.data, 8);
    for (int tries = 0; tries < 100; ++tries) {
      if (::write(fd_, &cf, sizeof cf) == static_cast<ssize_t>(sizeof cf)) return;
      if (errno == ENOBUFS || errno == EAGAIN) {  // TX queue full: wait a little
        ::usleep(1000);
        continue;
      }
      if (errno == ENETDOWN || errno == ENODEV)
        throw LinkError(LinkErrorKind::kDeviceLost, "can://" + iface_ + ": interface went down");
      throw LinkError(LinkErrorKind::kIo, "can://" + iface_ + ": write failed (" + std::strerror(errno) + ")");
    }
    throw LinkError(LinkErrorKind::kTimeout, "can://" + iface_ + ": transmit queue stays full (bus off?)");
  }
  bool receive(link::CanFrame* f, int timeout_ms) override {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r <= 0) return false;
    can_frame cf{};
    const ssize_t n = ::read(fd_, &cf, sizeof cf);
    if (n != static_cast<ssize_t>(sizeof cf)) {
      if (n < 0 && (errno == ENETDOWN || errno == ENODEV))
        throw LinkError(LinkErrorKind::kDeviceLost, "can://" + iface_ + ": interface went down");
      return false;
    }
    f->id = cf.can_id & ((cf.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
    f->dlc = cf.can_dlc > 8 ? 8 : cf.can_dlc;
    std::memcpy(f->data, cf.data, 8);
    return true;
  }
  std::string describe() const override { return "can://" + iface_; }

 private:
  int fd_;
  std::string iface_;
};
}  // namespace

bool socketcan_available() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

std::unique_ptr<CanBus> open_socketcan(const std::string& iface) {
  const std::string desc = "can://" + iface;
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0)
    throw LinkError(LinkErrorKind::kNoDevice,
                    desc + ": this kernel has no SocketCAN (AF_CAN socket: " + std::strerror(errno) + ")");
  ifreq ifr{};
  if (iface.size() >= sizeof ifr.ifr_name) {
    ::close(fd);
    throw LinkError(LinkErrorKind::kUsage, desc + ": interface name too long");
  }
  std::strncpy(ifr.ifr_name, iface.c_str(), sizeof ifr.ifr_name - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    ::close(fd);
    throw LinkError(LinkErrorKind::kNoDevice, desc + ": no such CAN interface");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    ::close(fd);
    throw LinkError(LinkErrorKind::kNoDevice, desc + ": bind failed (" + std::strerror(errno) + ")");
  }
  return std::make_unique<SocketCanBus>(fd, iface);
}

// ---- loopback pair ------------------------------------------------------------------------------------
namespace {
struct Wire {
  std::mutex m;
  std::condition_variable cv;
  std::deque<link::CanFrame> q[2];  // q[i]: frames for endpoint i
};
class LoopbackBus final : public CanBus {
 public:
  LoopbackBus(std::shared_ptr<Wire> w, int side) : w_(std::move(w)), side_(side) {}
  void send(const link::CanFrame& f) override {
    {
      std::lock_guard<std::mutex> l(w_->m);
      w_->q[1 - side_].push_back(f);
    }
    w_->cv.notify_all();
  }
  bool receive(link::CanFrame* f, int timeout_ms) override {
    std::unique_lock<std::mutex> l(w_->m);
    auto& q = w_->q[side_];
    if (!w_->cv.wait_for(l, std::chrono::milliseconds(timeout_ms), [&] { return !q.empty(); })) return false;
    *f = q.front();
    q.pop_front();
    return true;
  }
  std::string describe() const override { return "can-loopback"; }

 private:
  std::shared_ptr<Wire> w_;
  int side_;
};
}  // namespace

std::pair<std::unique_ptr<CanBus>, std::unique_ptr<CanBus>> make_loopback_can_pair() {
  auto w = std::make_shared<Wire>();
  return {std::make_unique<LoopbackBus>(w, 0), std::make_unique<LoopbackBus>(w, 1)};
}

// ---- CanTransport -------------------------------------------------------------------------------------
CanTransport::CanTransport(std::unique_ptr<CanBus> bus, std::uint32_t tx_id, std::uint32_t rx_id)
    : bus_(std::move(bus)), tp_(std::make_unique<link::IsoTp>(tx_id, rx_id)) {}

std::string CanTransport::describe() const { return bus_->describe(); }

void CanTransport::service(int timeout_ms) {
  link::CanFrame f;
  const std::uint64_t now = monotonic_us();
  if (bus_->receive(&f, timeout_ms)) tp_->on_frame(f, monotonic_us());
  while (tp_->poll_tx(&f, monotonic_us())) bus_->send(f);
  std::vector<std::uint8_t> buf(link::IsoTp::kMaxMessage);
  std::size_t n = 0;
  while (tp_->take_rx(buf.data(), buf.size(), &n)) rx_.insert(rx_.end(), buf.begin(), buf.begin() + n);
  (void)now;
}

void CanTransport::write(const std::uint8_t* data, std::size_t n) {
  while (n > 0) {
    const std::size_t m = n < link::IsoTp::kMaxMessage ? n : link::IsoTp::kMaxMessage;
    const std::uint32_t timeouts_before = tp_->stats().timeouts + tp_->stats().overflows;
    if (!tp_->send(data, m, monotonic_us()))
      throw LinkError(LinkErrorKind::kIo, describe() + ": ISO-TP transmitter busy");
    // Bounded by the ISO-TP N_Bs timeout (1 s per flow-control wait).
    while (tp_->tx_busy()) service(1);
    if (tp_->stats().timeouts + tp_->stats().overflows != timeouts_before)
      throw LinkError(LinkErrorKind::kTimeout, describe() + ": no ISO-TP flow control from the board");
    data += m;
    n -= m;
  }
}

std::size_t CanTransport::read(std::uint8_t* out, std::size_t cap, int timeout_ms) {
  const std::uint64_t deadline = monotonic_us() + static_cast<std::uint64_t>(timeout_ms) * 1000u;
  while (rx_.empty()) {
    const std::uint64_t now = monotonic_us();
    if (now >= deadline) return 0;
    const int left_ms = static_cast<int>((deadline - now + 999) / 1000);
    service(left_ms < 5 ? left_ms : 5);
  }
  std::size_t n = 0;
  while (n < cap && !rx_.empty()) {
    out[n++] = rx_.front();
    rx_.pop_front();
  }
  return n;
}

}  // namespace rins::host
