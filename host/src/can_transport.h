// CAN link: classic CAN frames through a CanBus (SocketCAN raw socket, or an in-process loopback pair
// for tests), ISO-TP segmentation (firmware/link/isotp.h) on top, exposed as a byte Transport.
// Default ids: host -> board 0x7E0, board -> host 0x7E8 (can://IFACE?tx=0x7E0&rx=0x7E8).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <utility>

#include "link/isotp.h"
#include "transport.h"

namespace rins::host {

class CanBus {
 public:
  virtual ~CanBus() = default;
  virtual void send(const link::CanFrame& f) = 0;
  // False when nothing arrived within timeout_ms.
  virtual bool receive(link::CanFrame* f, int timeout_ms) = 0;
  virtual std::string describe() const = 0;
};

// SocketCAN raw socket on IFACE (e.g. vcan0). Throws LinkError(kNoDevice) when the kernel has no
// AF_CAN or the interface does not exist.
std::unique_ptr<CanBus> open_socketcan(const std::string& iface);
// True when this kernel supports AF_CAN sockets.
bool socketcan_available();

// Two connected in-process buses: what one sends, the other receives (thread-safe).
std::pair<std::unique_ptr<CanBus>, std::unique_ptr<CanBus>> make_loopback_can_pair();

class CanTransport final : public Transport {
 public:
  static constexpr std::uint32_t kHostToBoardId = 0x7E0;
  static constexpr std::uint32_t kBoardToHostId = 0x7E8;
  CanTransport(std::unique_ptr<CanBus> bus, std::uint32_t tx_id = kHostToBoardId,
               std::uint32_t rx_id = kBoardToHostId);
  void write(const std::uint8_t* data, std::size_t n) override;
  std::size_t read(std::uint8_t* out, std::size_t cap, int timeout_ms) override;
  std::string describe() const override;
  const link::IsoTpStats& isotp_stats() const { return tp_->stats(); }

 private:
  void service(int timeout_ms);  // one bus receive + flow control + completed messages
  std::unique_ptr<CanBus> bus_;
  std::unique_ptr<link::IsoTp> tp_;  // 8 KB of buffers: on the heap on the host
  std::deque<std::uint8_t> rx_;
};

// Board-side helper (tests, emulated boards): moves CAN frames between a bus and an IsoTp endpoint.
std::uint64_t monotonic_us();

}  // namespace rins::host
