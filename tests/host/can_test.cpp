// The CAN path through the Transport interface: LinkClient -> CanTransport -> ISO-TP -> loopback bus ->
// ISO-TP -> LinkServer (board thread). And a real SocketCAN/vcan test where the kernel has AF_CAN.
#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <thread>

#include "../link/fake_handler.h"
#include "can_transport.h"
#include "client.h"
#include "link/sha256.h"

using namespace rins;
using namespace rins::host;

namespace {
const Key kKey(32, 0x33);

// Board side: ISO-TP endpoint + LinkServer, pumped by a thread.
struct CanBoard {
  link::test::FakeHandler h;
  link::LinkServer server{h, kKey.data(), kKey.size(), 42};
  std::unique_ptr<CanBus> bus;
  link::IsoTp tp{CanTransport::kBoardToHostId, CanTransport::kHostToBoardId};
  std::atomic<bool> stop{false};
  std::thread th;
  explicit CanBoard(std::unique_ptr<CanBus> b) : bus(std::move(b)) {
    th = std::thread([this] {
      std::vector<std::uint8_t> msg(link::IsoTp::kMaxMessage);
      std::uint64_t t_us = 0;
      while (!stop) {
        link::CanFrame f;
        if (bus->receive(&f, 1)) tp.on_frame(f, monotonic_us());
        std::size_t n = 0;
        while (tp.take_rx(msg.data(), msg.size(), &n)) server.on_rx(msg.data(), n);
        server.tick(t_us += 1000);
        if (!tp.tx_busy() && server.tx_pending() > 0) {
          const std::size_t k = server.take_tx(msg.data(), 1100);  // about one link frame per message
          tp.send(msg.data(), k, monotonic_us());
        }
        while (tp.poll_tx(&f, monotonic_us())) bus->send(f);
      }
    });
  }
  ~CanBoard() {
    stop = true;
    th.join();
  }
};
}  // namespace

TEST(CanLink, LoopbackIsoTpCarriesTheWholeProtocol) {
  auto [host_bus, board_bus] = make_loopback_can_pair();
  CanBoard board(std::move(board_bus));
  for (int i = 0; i < link::kNumParams; ++i) board.h.results.params[i] = {i * 0.5, 0.1};
  LinkClient c(std::make_unique<CanTransport>(std::move(host_bus)), kKey, 2000);
  EXPECT_EQ(c.status().board_id, 42u);
  const link::Results r = c.results();  // 610-byte payload: 88 CAN frames
  for (int i = 0; i < link::kNumParams; ++i) EXPECT_EQ(r.params[i].value, i * 0.5);
  c.write_params({{5, 3.5}});
  EXPECT_EQ(c.read_params().value[5], 3.5);
  // firmware update across CAN, 2 KB
  std::vector<std::uint8_t> body(2048);
  std::mt19937 rng(4);
  for (auto& b : body) b = static_cast<std::uint8_t>(rng());
  link::ImageHeader h;
  h.image_bytes = 2048;
  h.target_id = 7;
  link::Sha256::hash(body.data(), body.size(), h.digest);
  std::vector<std::uint8_t> file(link::kImageFileHeaderBytes);
  link::encode_image_file_header(h, file.data());
  file.insert(file.end(), body.begin(), body.end());
  const std::vector<std::uint8_t> tag = image_tag(kKey, h, body.data());
  file.insert(file.end(), tag.begin(), tag.end());
  c.flash(file);
  EXPECT_EQ(board.h.commits, 1);
  EXPECT_EQ(board.h.flash, body);
  EXPECT_EQ(c.decoder_stats().crc_errors, 0u);
}

TEST(CanLink, SilentBoardTimesOut) {
  auto [host_bus, board_bus] = make_loopback_can_pair();
  LinkClient c(std::make_unique<CanTransport>(std::move(host_bus)), kKey, 300);
  // a single-frame request needs no flow control; the answer never comes
  try {
    c.status();
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_EQ(e.kind, LinkErrorKind::kTimeout);
  }
  // a multi-frame request waits for flow control that never comes (N_Bs = 1 s)
  try {
    c.write_params({{0, 1.0}});
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_EQ(e.kind, LinkErrorKind::kTimeout);
  }
}

TEST(CanLink, SocketCanVcan) {
  if (!socketcan_available())
    GTEST_SKIP() << "this kernel has no AF_CAN (SocketCAN) support: the vcan test runs only where it exists "
                    "(modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0)";
  std::unique_ptr<CanBus> host_bus, board_bus;
  try {
    host_bus = open_socketcan("vcan0");
    board_bus = open_socketcan("vcan0");
  } catch (const LinkError& e) {
    GTEST_SKIP() << "AF_CAN exists but " << e.what() << " (create it: ip link add dev vcan0 type vcan)";
  }
  CanBoard board(std::move(board_bus));
  LinkClient c(std::make_unique<CanTransport>(std::move(host_bus)), kKey, 2000);
  EXPECT_EQ(c.status().board_id, 42u);
  c.write_params({{2, -1.25}});
  EXPECT_EQ(c.read_params().value[2], -1.25);
}

TEST(CanLink, OpenWithoutSocketCanIsOneClearError) {
  if (socketcan_available()) GTEST_SKIP() << "AF_CAN present; covered by SocketCanVcan";
  try {
    open_transport("can://vcan0");
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_EQ(e.kind, LinkErrorKind::kNoDevice);
    EXPECT_NE(std::string(e.what()).find("no SocketCAN"), std::string::npos) << e.what();
  }
}
