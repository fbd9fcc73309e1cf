// The libusb backend against an emulated USB device: umockdev's testbed provides the sysfs device (our
// descriptors: vendor interface, bulk IN 0x81 / OUT 0x01) and this file's ioctl handler plays the
// device behind usbdevfs (SUBMITURB / REAPURB / DISCARDURB), feeding an emulated board (LinkServer +
// fake handler). The real libusb stack runs on top: open, claim, async bulk transfers, timeouts, and
// the device removed mid-transfer. Must run under umockdev-wrapper (ctest does that); without the
// preload library the tests skip with a message.
#include <gtest/gtest.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <sys/ioctl.h>
#include <umockdev.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>

#include "../link/fake_handler.h"
#include "client.h"
#include "usb_transport.h"

using namespace rins;
using namespace rins::host;

namespace {

const Key kKey(32, 0x44);
enum class Mode { kNormal, kSilentBoard, kOutHang, kUnplugged };

struct Device {
  std::mutex m;
  Mode mode = Mode::kNormal;
  link::test::FakeHandler h;
  link::LinkServer server{h, kKey.data(), kKey.size(), 0x05B0};
  std::deque<UMockdevIoctlData*> in_flying;   // IN URBs waiting for data
  std::deque<UMockdevIoctlData*> out_flying;  // OUT URBs never completed (kOutHang)
  std::deque<UMockdevIoctlData*> done;        // completed, waiting to be reaped
  std::deque<UMockdevIoctlData*> discarded;
  int submits_in = 0, submits_out = 0, claims = 0, discards = 0;
  std::size_t bytes_out = 0, bytes_in = 0;
};

void reap_into(UMockdevIoctlClient* client, UMockdevIoctlData* arg, UMockdevIoctlData* urb_data) {
  UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
  umockdev_ioctl_data_set_ptr(ptr, 0, urb_data);
  umockdev_ioctl_client_complete(client, 0, 0);
  umockdev_ioctl_data_unref(ptr);
  umockdev_ioctl_data_unref(urb_data);
}

gboolean handle_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer user) {
  auto* d = static_cast<Device*>(user);
  std::lock_guard<std::mutex> l(d->m);
  const gulong request = umockdev_ioctl_client_get_request(client);
  UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
  const bool gone = d->mode == Mode::kUnplugged;
  switch (request) {
    case USBDEVFS_GET_CAPABILITIES: {
      UMockdevIoctlData* c = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
      *reinterpret_cast<guint32*>(c->data) = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                             USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
      umockdev_ioctl_client_complete(client, 0, 0);
      umockdev_ioctl_data_unref(c);
      return TRUE;
    }
    case USBDEVFS_CLAIMINTERFACE:
    case USBDEVFS_DISCONNECT_CLAIM:  // libusb claims this way with auto-detach of kernel drivers
      ++d->claims;
      [[fallthrough]];
    case USBDEVFS_RELEASEINTERFACE:
    case USBDEVFS_CLEAR_HALT:
    case USBDEVFS_RESET:
    case USBDEVFS_RESETEP:
      if (gone) umockdev_ioctl_client_complete(client, -1, ENODEV);
      else umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    case USBDEVFS_IOCTL:  // driver detach/attach queries: no kernel driver bound
    case USBDEVFS_GETDRIVER:
      umockdev_ioctl_client_complete(client, -1, ENODATA);
      return TRUE;
    case USBDEVFS_SUBMITURB: {
      if (gone) {
        umockdev_ioctl_client_complete(client, -1, ENODEV);
        return TRUE;
      }
      UMockdevIoctlData* urb_data = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
      auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
      if (urb->type != USBDEVFS_URB_TYPE_BULK) {
        umockdev_ioctl_data_unref(urb_data);
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return TRUE;
      }
      if (urb->endpoint == 0x01) {
        ++d->submits_out;
        if (d->mode == Mode::kOutHang) {
          d->out_flying.push_back(urb_data);
        } else {
          UMockdevIoctlData* buf = umockdev_ioctl_data_resolve(urb_data, G_STRUCT_OFFSET(usbdevfs_urb, buffer),
                                                               static_cast<gsize>(urb->buffer_length), nullptr);
          d->server.on_rx(buf->data, static_cast<std::size_t>(urb->buffer_length));
          d->bytes_out += static_cast<std::size_t>(urb->buffer_length);
          umockdev_ioctl_data_unref(buf);
          urb->actual_length = urb->buffer_length;
          urb->status = 0;
          d->done.push_back(urb_data);
        }
      } else if (urb->endpoint == 0x81) {
        ++d->submits_in;
        d->in_flying.push_back(urb_data);
      } else {
        umockdev_ioctl_data_unref(urb_data);
        umockdev_ioctl_client_complete(client, -1, ENOENT);
        return TRUE;
      }
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_REAPURB:
    case USBDEVFS_REAPURBNDELAY: {
      if (!d->discarded.empty()) {
        UMockdevIoctlData* u = d->discarded.front();
        d->discarded.pop_front();
        reinterpret_cast<usbdevfs_urb*>(u->data)->status = -ENOENT;
        reap_into(client, arg, u);
        return TRUE;
      }
      if (gone) {  // the kernel kills every URB of a removed device with -ESHUTDOWN
        std::deque<UMockdevIoctlData*>* qs[] = {&d->in_flying, &d->out_flying};
        for (auto* q : qs) {
          if (!q->empty()) {
            UMockdevIoctlData* u = q->front();
            q->pop_front();
            reinterpret_cast<usbdevfs_urb*>(u->data)->status = -ESHUTDOWN;
            reinterpret_cast<usbdevfs_urb*>(u->data)->actual_length = 0;
            reap_into(client, arg, u);
            return TRUE;
          }
        }
        umockdev_ioctl_client_complete(client, -1, ENODEV);
        return TRUE;
      }
      if (!d->done.empty()) {
        UMockdevIoctlData* u = d->done.front();
        d->done.pop_front();
        reap_into(client, arg, u);
        return TRUE;
      }
      if (d->mode != Mode::kSilentBoard && d->server.tx_pending() > 0 && !d->in_flying.empty()) {
        UMockdevIoctlData* u = d->in_flying.front();
        d->in_flying.pop_front();
        auto* urb = reinterpret_cast<usbdevfs_urb*>(u->data);
        const std::size_t n = d->server.take_tx(static_cast<std::uint8_t*>(urb->buffer),
                                                static_cast<std::size_t>(urb->buffer_length));
        d->bytes_in += n;
        urb->actual_length = static_cast<int>(n);
        urb->status = 0;
        reap_into(client, arg, u);
        return TRUE;
      }
      umockdev_ioctl_client_complete(client, -1, EAGAIN);
      return TRUE;
    }
    case USBDEVFS_DISCARDURB: {
      const auto addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
      std::deque<UMockdevIoctlData*>* qs[] = {&d->in_flying, &d->out_flying};
      for (auto* q : qs) {
        for (auto it = q->begin(); it != q->end(); ++it) {
          if ((*it)->client_addr == addr) {
            ++d->discards;
            d->discarded.push_back(*it);
            q->erase(it);
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
          }
        }
      }
      umockdev_ioctl_client_complete(client, -1, EINVAL);
      return TRUE;
    }
    default:
      return FALSE;
  }
}

class UsbUmockdev : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* pre = std::getenv("LD_PRELOAD");
    if (!pre || !std::strstr(pre, "umockdev-preload"))
      GTEST_SKIP() << "not running under umockdev-wrapper (LD_PRELOAD of libumockdev-preload): run via ctest";
    bed = umockdev_testbed_new();
    handler = umockdev_ioctl_base_new();
    g_signal_connect_after(handler, "handle-ioctl", G_CALLBACK(handle_ioctl), &dev);
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(bed, "/dev/bus/usb/001/002", handler, nullptr));
    // device descriptor: USB 2.0, class per interface, EP0 64 bytes, VID 1209 PID 2a17, bcdDevice 1.00,
    // one configuration with one vendor interface (class ff) and bulk endpoints 0x81 IN / 0x01 OUT (512 B)
    ASSERT_TRUE(umockdev_testbed_add_from_string(bed,
                                                 "P: /devices/usb1/1-1\n"
                                                 "N: bus/usb/001/002\n"
                                                 "E: SUBSYSTEM=usb\n"
                                                 "E: DRIVER=usb\n"
                                                 "E: DEVNAME=/dev/bus/usb/001/002\n"
                                                 "E: DEVTYPE=usb_device\n"
                                                 "E: BUSNUM=001\n"
                                                 "E: DEVNUM=002\n"
                                                 "A: busnum=1\\n\n"
                                                 "A: devnum=2\\n\n"
                                                 "A: bConfigurationValue=1\\n\n"
                                                 "A: speed=480\\n\n"
                                                 "H: descriptors="
                                                 "12010002000000400912172a000101020301"
                                                 "0902200001010080320904000002ff000000"
                                                 "0705810200020007050102000200\n",
                                                 nullptr));
  }
  void TearDown() override {
    for (auto* q : {&dev.in_flying, &dev.out_flying, &dev.done, &dev.discarded})
      for (auto* u : *q) umockdev_ioctl_data_unref(u);
    if (handler) g_object_unref(handler);
    if (bed) g_object_unref(bed);
  }
  LinkClient client(int timeout_ms = 1000, int write_timeout_ms = 1000) {
    return LinkClient(open_usb(kDefaultUsbVid, kDefaultUsbPid, write_timeout_ms), kKey, timeout_ms);
  }
  Device dev;
  UMockdevTestbed* bed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
};

LinkErrorKind kind_of(const std::function<void()>& f, std::string* msg = nullptr) {
  try {
    f();
  } catch (const LinkError& e) {
    if (msg) *msg = e.what();
    return e.kind;
  }
  ADD_FAILURE() << "no LinkError thrown";
  return LinkErrorKind::kIo;
}

}  // namespace

TEST_F(UsbUmockdev, OpenClaimAndTransfers) {
  for (int i = 0; i < link::kNumParams; ++i) dev.h.results.params[i] = {i * 1.5, 0.25};
  LinkClient c = client();
  EXPECT_EQ(c.status().board_id, 0x05B0u);
  const link::Results r = c.results();
  for (int i = 0; i < link::kNumParams; ++i) EXPECT_EQ(r.params[i].value, i * 1.5);
  c.write_params({{7, 70.0}});
  EXPECT_EQ(c.read_params().value[7], 70.0);
  std::lock_guard<std::mutex> l(dev.m);
  EXPECT_EQ(dev.claims, 1);
  EXPECT_EQ(dev.submits_out, 5);  // status, results, auth info, param write, param read
  EXPECT_GE(dev.submits_in, 5);   // one IN URB per answer, resubmitted
  EXPECT_GT(dev.bytes_in, 610u);
  EXPECT_EQ(dev.h.param_writes, 1);
}

TEST_F(UsbUmockdev, WrongVidPidIsNoDevice) {
  std::string msg;
  EXPECT_EQ(kind_of([&] { open_usb(0x1234, 0x5678); }, &msg), LinkErrorKind::kNoDevice);
  EXPECT_NE(msg.find("usb://1234:5678"), std::string::npos) << msg;
}

TEST_F(UsbUmockdev, SilentBoardIsReadTimeout) {
  dev.mode = Mode::kSilentBoard;
  LinkClient c = client(300);
  std::string msg;
  EXPECT_EQ(kind_of([&] { c.status(); }, &msg), LinkErrorKind::kTimeout);
  EXPECT_NE(msg.find("no answer"), std::string::npos) << msg;
}

TEST_F(UsbUmockdev, OutTransferTimesOutAndIsDiscarded) {
  dev.mode = Mode::kOutHang;
  LinkClient c = client(2000, 200);
  std::string msg;
  EXPECT_EQ(kind_of([&] { c.status(); }, &msg), LinkErrorKind::kTimeout);
  EXPECT_NE(msg.find("bulk OUT timed out"), std::string::npos) << msg;
  std::lock_guard<std::mutex> l(dev.m);
  EXPECT_EQ(dev.discards, 1);  // libusb cancelled the timed-out URB
}

TEST_F(UsbUmockdev, DeviceRemovedMidTransfer) {
  LinkClient c = client(1000);
  EXPECT_EQ(c.status().board_id, 0x05B0u);
  {
    std::lock_guard<std::mutex> l(dev.m);
    dev.mode = Mode::kUnplugged;  // the pending IN URB dies with -ESHUTDOWN, new ioctls fail ENODEV
  }
  umockdev_testbed_remove_device(bed, "/sys/devices/usb1/1-1");
  std::string msg;
  EXPECT_EQ(kind_of([&] { c.status(); }, &msg), LinkErrorKind::kDeviceLost);
  EXPECT_NE(msg.find("removed"), std::string::npos) << msg;
}
