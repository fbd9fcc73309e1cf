// Host side of the board link: one byte-stream interface over TCP (rins-emu hil), USB bulk (libusb) and
// CAN (SocketCAN + ISO-TP). Every failure is a LinkError with a kind and one clear line of text.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

namespace rins::host {

enum class LinkErrorKind {
  kNoDevice,         // nothing at that address / no matching USB device / no such interface
  kTimeout,          // no (valid) answer in time
  kDeviceLost,       // connection closed or device removed while in use
  kIo,               // other transport failure
  kBadCrc,           // frames arrived but failed their CRC
  kAuthRefused,      // the board refused an authenticated command
  kVersionMismatch,  // protocol or payload version not spoken by the other side
  kRefused,          // the board answered with an error code
  kBusy,             // another client holds a write in progress (rins-emu hil; exit status 3)
  kProtocol,         // malformed answer
  kUsage,            // bad link URL or arguments (exit status 2)
};

struct LinkError : std::runtime_error {
  LinkError(LinkErrorKind k, const std::string& what) : std::runtime_error(what), kind(k) {}
  LinkErrorKind kind;
};

class Transport {
 public:
  virtual ~Transport() = default;
  // Sends all bytes or throws.
  virtual void write(const std::uint8_t* data, std::size_t n) = 0;
  // Returns 1..cap bytes, or 0 when nothing arrived within timeout_ms; throws on loss/failure.
  virtual std::size_t read(std::uint8_t* out, std::size_t cap, int timeout_ms) = 0;
  virtual std::string describe() const = 0;
};

// tcp://HOST:PORT, usb[://VID:PID], can://IFACE[?tx=ID&rx=ID]. Throws LinkError.
std::unique_ptr<Transport> open_transport(const std::string& url);

std::unique_ptr<Transport> open_tcp(const std::string& host, int port, int connect_timeout_ms = 2000);

}  // namespace rins::host
