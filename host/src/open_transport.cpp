#include <cstdlib>
#include <regex>

#include "can_transport.h"
#include "transport.h"
#include "usb_transport.h"

namespace rins::host {
namespace {
std::uint32_t parse_u32(const std::string& s, const std::string& url) {
  char* end = nullptr;
  const unsigned long v = std::strtoul(s.c_str(), &end, 0);
  if (s.empty() || *end != '\0' || v > 0x1FFFFFFFul)
    throw LinkError(LinkErrorKind::kUsage, "bad link URL '" + url + "': '" + s + "' is not a number");
  return static_cast<std::uint32_t>(v);
}
}  // namespace

std::unique_ptr<Transport> open_transport(const std::string& url) {
  std::smatch m;
  static const std::regex tcp(R"(^tcp://(\[[^\]]+\]|[^:/]+):(\d{1,5})$)");
  static const std::regex can(R"(^can://([A-Za-z0-9_.-]+)(?:\?tx=(\w+)&rx=(\w+))?$)");
  if (std::regex_match(url, m, tcp)) {
    std::string host = m[1];
    if (host.front() == '[') host = host.substr(1, host.size() - 2);
    const int port = std::stoi(m[2]);
    if (port < 1 || port > 65535) throw LinkError(LinkErrorKind::kUsage, "bad link URL '" + url + "': port out of range");
    return open_tcp(host, port);
  }
  if (url == "usb") return open_usb(kDefaultUsbVid, kDefaultUsbPid);
  if (url.rfind("usb://", 0) == 0) {
    const std::string id = url.substr(6);
    const auto hex4 = [](const std::string& s) {
      return s.size() == 4 && s.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos;
    };
    const auto colon = id.find(':');
    if (colon == std::string::npos || !hex4(id.substr(0, colon)) || !hex4(id.substr(colon + 1)))
      throw LinkError(LinkErrorKind::kUsage, "bad link URL '" + url + "': expected usb://VID:PID with 4 hex digits each");
    return open_usb(static_cast<std::uint16_t>(std::stoul(id.substr(0, colon), nullptr, 16)),
                    static_cast<std::uint16_t>(std::stoul(id.substr(colon + 1), nullptr, 16)));
  }
  if (std::regex_match(url, m, can)) {
    std::uint32_t tx = CanTransport::kHostToBoardId, rx = CanTransport::kBoardToHostId;
    if (m[2].matched) {
      tx = parse_u32(m[2], url);
      rx = parse_u32(m[3], url);
    }
    return std::make_unique<CanTransport>(open_socketcan(m[1]), tx, rx);
  }
  throw LinkError(LinkErrorKind::kUsage,
                  "bad link URL '" + url + "' (expected tcp://HOST:PORT, usb[://VID:PID] or can://IFACE)");
}

}  // namespace rins::host
