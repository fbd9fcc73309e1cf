#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "transport.h"

namespace rins::host {
namespace {

class TcpTransport final : public Transport {
 public:
  TcpTransport(int fd, std::string desc) : fd_(fd), desc_(std::move(desc)) {}
  ~TcpTransport() override { ::close(fd_); }
  void write(const std::uint8_t* data, std::size_t n) override {
    while (n > 0) {
      const ssize_t w = ::send(fd_, data, n, MSG_NOSIGNAL);
      if (w < 0) {
        if (errno == EINTR) continue;
        if (errno == EAGAIN) {
          pollfd p{fd_, POLLOUT, 0};
          if (::poll(&p, 1, 5000) <= 0) throw LinkError(LinkErrorKind::kTimeout, desc_ + ": send timed out");
          continue;
        }
        throw LinkError(LinkErrorKind::kDeviceLost, desc_ + ": connection lost (" + std::strerror(errno) + ")");
      }
      data += w;
      n -= static_cast<std::size_t>(w);
    }
  }
  std::size_t read(std::uint8_t* out, std::size_t cap, int timeout_ms) override {
    pollfd p{fd_, POLLIN, 0};
    int r;
    do r = ::poll(&p, 1, timeout_ms); while (r < 0 && errno == EINTR);
    if (r == 0) return 0;
    if (r < 0) throw LinkError(LinkErrorKind::kIo, desc_ + ": poll failed");
    const ssize_t n = ::recv(fd_, out, cap, 0);
    if (n == 0) throw LinkError(LinkErrorKind::kDeviceLost, desc_ + ": connection closed by the board");
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) return 0;
      throw LinkError(LinkErrorKind::kDeviceLost, desc_ + ": connection lost (" + std::strerror(errno) + ")");
    }
    return static_cast<std::size_t>(n);
  }
  std::string describe() const override { return desc_; }

 private:
  int fd_;
  std::string desc_;
};

}  // namespace

std::unique_ptr<Transport> open_tcp(const std::string& host, int port, int connect_timeout_ms) {
  const std::string desc = "tcp://" + host + ":" + std::to_string(port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw LinkError(LinkErrorKind::kNoDevice, desc + ": cannot resolve host");
  std::string last = "no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      rc = ::poll(&p, 1, connect_timeout_ms);
      if (rc == 0) {
        ::close(fd);
        last = "connect timed out";
        continue;
      }
      int err = 0;
      socklen_t len = sizeof err;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      rc = err == 0 ? 0 : -1;
      errno = err;
    }
    if (rc == 0) {
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::freeaddrinfo(res);
      return std::make_unique<TcpTransport>(fd, desc);
    }
    last = std::strerror(errno);
    ::close(fd);
  }
  ::freeaddrinfo(res);
  throw LinkError(LinkErrorKind::kNoDevice, desc + ": no board there (" + last + ")");
}

}  // namespace rins::host
