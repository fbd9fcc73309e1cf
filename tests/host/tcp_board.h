// An emulated board for host tests: a LinkServer + FakeHandler behind a TCP listener on 127.0.0.1 (an
// ephemeral port), served by a thread. Fault modes let tests check the host's error paths.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include "../link/fake_handler.h"

namespace rins::host::test {

struct TcpBoard {
  enum class Fault { kNone, kSilent, kCorruptTx, kProtocol2 };
  static const std::vector<std::uint8_t>& key() {
    static const std::vector<std::uint8_t> k(32, 0x5A);
    return k;
  }

  link::test::FakeHandler h;
  link::LinkServer server{h, key().data(), key().size(), 0xB0A4D001u};
  std::mutex m;  // guards h and server against the test thread
  std::atomic<Fault> fault{Fault::kNone};
  std::atomic<bool> stop{false};
  int listen_fd = -1;
  int port = 0;
  std::thread th;

  TcpBoard() {
    listen_fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    ::bind(listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(listen_fd, 4);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    th = std::thread([this] { run(); });
  }
  ~TcpBoard() {
    stop = true;
    th.join();
    ::close(listen_fd);
  }
  void run() {
    std::uint64_t t_us = 0;
    while (!stop) {
      pollfd p{listen_fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const int fd = ::accept(listen_fd, nullptr, nullptr);
      if (fd < 0) continue;
      std::uint8_t buf[4096];
      while (!stop) {
        pollfd q{fd, POLLIN, 0};
        const int r = ::poll(&q, 1, 5);
        std::lock_guard<std::mutex> l(m);
        if (r > 0) {
          const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
          if (n <= 0) break;
          if (fault != Fault::kSilent) server.on_rx(buf, static_cast<std::size_t>(n));
        }
        t_us += 5000;  // one 200 Hz cycle per pass
        server.tick(t_us);
        const std::size_t k = server.take_tx(buf, sizeof buf);
        if (k > 0) {
          if (fault == Fault::kCorruptTx) buf[k / 2] ^= 0x10;
          if (fault == Fault::kProtocol2) {
            // re-frame every outgoing frame as protocol 2 with a valid CRC
            link::FrameDecoder d;
            const std::uint8_t* p2 = buf;
            std::size_t left = k;
            std::vector<std::uint8_t> out;
            for (;;) {
              link::Frame f;
              bool got = false;
              const std::size_t used = d.feed(p2, left, &f, &got);
              p2 += used;
              left -= used;
              if (got) {
                link::FrameHeader hh = f.hdr;
                hh.protocol = 2;
                std::vector<std::uint8_t> fr(link::kMaxFrame);
                fr.resize(link::encode_frame(hh, f.payload, f.hdr.len, fr.data(), fr.size()));
                out.insert(out.end(), fr.begin(), fr.end());
              } else if (left == 0) {
                break;
              }
            }
            if (::send(fd, out.data(), out.size(), MSG_NOSIGNAL) < 0) break;
            continue;
          }
          if (::send(fd, buf, k, MSG_NOSIGNAL) < 0) break;
        }
      }
      ::close(fd);
    }
  }
};

}  // namespace rins::host::test
