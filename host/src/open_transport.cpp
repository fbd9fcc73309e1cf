#include <cstdlib>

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
  const auto bad = [&](const std::string& why) {
    return LinkError(LinkErrorKind::kUsage, "bad link URL '" + url + "': " + why);
  };
  if (url.rfind("tcp://", 0) == 0) {
    const std::string rest = url.substr(6);
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0) throw bad("expected tcp://HOST:PORT");
    std::string host = rest.substr(0, colon);
    const std::string port_s = rest.substr(colon + 1);
    if (port_s.empty() || port_s.size() > 5 || port_s.find_first_not_of("0123456789") != std::string::npos)
      throw bad("port '" + port_s + "' is not a number");
    const int port = std::stoi(port_s);
    if (port < 1 || port > 65535) throw bad("port out of range");
    if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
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
      throw bad("expected usb://VID:PID with 4 hex digits each");
    return open_usb(static_cast<std::uint16_t>(std::stoul(id.substr(0, colon), nullptr, 16)),
                    static_cast<std::uint16_t>(std::stoul(id.substr(colon + 1), nullptr, 16)));
  }
  if (url.rfind("can://", 0) == 0) {
    std::string rest = url.substr(6);
    std::uint32_t tx = CanTransport::kHostToBoardId, rx = CanTransport::kBoardToHostId;
    const auto q = rest.find('?');
    if (q != std::string::npos) {
      const std::string query = rest.substr(q + 1);
      rest = rest.substr(0, q);
      const auto amp = query.find('&');
      if (query.rfind("tx=", 0) != 0 || amp == std::string::npos || query.compare(amp + 1, 3, "rx=") != 0)
        throw bad("expected can://IFACE?tx=ID&rx=ID");
      tx = parse_u32(query.substr(3, amp - 3), url);
      rx = parse_u32(query.substr(amp + 4), url);
    }
    if (rest.empty() || rest.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-") !=
                            std::string::npos)
      throw bad("'" + rest + "' is not an interface name");
    return std::make_unique<CanTransport>(open_socketcan(rest), tx, rx);
  }
  throw LinkError(LinkErrorKind::kUsage,
                  "bad link URL '" + url + "' (expected tcp://HOST:PORT, usb[://VID:PID] or can://IFACE)");
}

}  // namespace rins::host
