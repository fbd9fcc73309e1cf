#include "usb_transport.h"

#include <libusb.h>

#include <cstdio>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

namespace rins::host {
namespace {

std::string id_text(std::uint16_t vid, std::uint16_t pid) {
  char b[32];
  std::snprintf(b, sizeof b, "usb://%04x:%04x", vid, pid);
  return b;
}

class UsbTransport final : public Transport {
 public:
  UsbTransport(std::uint16_t vid, std::uint16_t pid, int write_timeout_ms)
      : desc_(id_text(vid, pid)), write_timeout_ms_(write_timeout_ms) {
    if (libusb_init(&ctx_) != 0) throw LinkError(LinkErrorKind::kIo, desc_ + ": libusb_init failed");
    try {
      open(vid, pid);
    } catch (...) {
      cleanup();
      throw;
    }
  }
  ~UsbTransport() override { cleanup(); }

  void write(const std::uint8_t* data, std::size_t n) override {
    check_lost();
    std::vector<std::uint8_t> buf(data, data + n);
    std::size_t off = 0;
    while (off < n) {
      Xfer x;
      libusb_transfer* t = libusb_alloc_transfer(0);
      libusb_fill_bulk_transfer(t, h_, ep_out_, buf.data() + off, static_cast<int>(n - off), &on_done, &x,
                                static_cast<unsigned>(write_timeout_ms_));
      const int rc = libusb_submit_transfer(t);
      if (rc != 0) {
        libusb_free_transfer(t);
        if (rc == LIBUSB_ERROR_NO_DEVICE) lost("device removed");
        throw LinkError(LinkErrorKind::kIo, desc_ + ": bulk OUT submit failed (" + libusb_error_name(rc) + ")");
      }
      while (!x.done) pump(100, &x.done);
      const int status = x.status, actual = x.actual;
      libusb_free_transfer(t);
      switch (status) {
        case LIBUSB_TRANSFER_COMPLETED:
          off += static_cast<std::size_t>(actual);
          if (actual == 0) throw LinkError(LinkErrorKind::kIo, desc_ + ": bulk OUT wrote 0 bytes");
          break;
        case LIBUSB_TRANSFER_TIMED_OUT:
          throw LinkError(LinkErrorKind::kTimeout, desc_ + ": bulk OUT timed out after " +
                                                       std::to_string(write_timeout_ms_) + " ms");
        case LIBUSB_TRANSFER_NO_DEVICE:
          lost("device removed during a transfer");
          break;
        case LIBUSB_TRANSFER_STALL:
          libusb_clear_halt(h_, ep_out_);
          throw LinkError(LinkErrorKind::kIo, desc_ + ": bulk OUT endpoint stalled");
        default:
          throw LinkError(LinkErrorKind::kIo, desc_ + ": bulk OUT failed (status " + std::to_string(status) + ")");
      }
    }
  }

  std::size_t read(std::uint8_t* out, std::size_t cap, int timeout_ms) override {
    check_lost();
    if (rx_.empty()) {
      int none = 0;
      // Wait for the always-pending IN transfer; handle_events returns early on any completion.
      const auto deadline = timeout_ms;
      int waited = 0;
      while (rx_.empty() && !in_lost_ && waited < deadline) {
        const int step = deadline - waited < 20 ? deadline - waited : 20;
        pump(step, &none);
        waited += step;
      }
      check_lost();
    }
    std::size_t n = 0;
    while (n < cap && !rx_.empty()) {
      out[n++] = rx_.front();
      rx_.pop_front();
    }
    return n;
  }
  std::string describe() const override { return desc_; }

 private:
  struct Xfer {
    int done = 0;
    int status = 0;
    int actual = 0;
  };
  static void LIBUSB_CALL on_done(libusb_transfer* t) {
    auto* x = static_cast<Xfer*>(t->user_data);
    x->status = t->status;
    x->actual = t->actual_length;
    x->done = 1;
  }
  static void LIBUSB_CALL on_in(libusb_transfer* t) {
    auto* self = static_cast<UsbTransport*>(t->user_data);
    self->in_pending_ = false;
    if (self->closing_) return;
    switch (t->status) {
      case LIBUSB_TRANSFER_COMPLETED:
        self->rx_.insert(self->rx_.end(), t->buffer, t->buffer + t->actual_length);
        self->submit_in();
        break;
      case LIBUSB_TRANSFER_TIMED_OUT:
      case LIBUSB_TRANSFER_CANCELLED:
        self->submit_in();
        break;
      case LIBUSB_TRANSFER_NO_DEVICE:
        self->in_lost_ = true;
        self->lost_reason_ = "device removed during a transfer";
        break;
      case LIBUSB_TRANSFER_STALL:
        libusb_clear_halt(self->h_, self->ep_in_);
        self->submit_in();
        break;
      default:
        self->in_lost_ = true;
        self->lost_reason_ = "bulk IN failed (status " + std::to_string(t->status) + ")";
        break;
    }
  }
  void submit_in() {
    libusb_fill_bulk_transfer(in_, h_, ep_in_, in_buf_.data(), static_cast<int>(in_buf_.size()), &on_in, this, 0);
    const int rc = libusb_submit_transfer(in_);
    if (rc == 0) {
      in_pending_ = true;
    } else {
      in_lost_ = true;
      lost_reason_ = rc == LIBUSB_ERROR_NO_DEVICE ? "device removed" : std::string("bulk IN submit failed (") +
                                                                          libusb_error_name(rc) + ")";
    }
  }
  void pump(int timeout_ms, int* completed) {
    timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
    const int rc = libusb_handle_events_timeout_completed(ctx_, &tv, completed);
    if (rc == LIBUSB_ERROR_NO_DEVICE) lost("device removed");
    if (rc != 0 && rc != LIBUSB_ERROR_INTERRUPTED && rc != LIBUSB_ERROR_TIMEOUT)
      throw LinkError(LinkErrorKind::kIo, desc_ + ": libusb event handling failed (" + libusb_error_name(rc) + ")");
  }
  [[noreturn]] void lost(const std::string& why) {
    in_lost_ = true;
    if (lost_reason_.empty()) lost_reason_ = why;
    throw LinkError(LinkErrorKind::kDeviceLost, desc_ + ": " + lost_reason_);
  }
  void check_lost() {
    if (in_lost_ && rx_.empty()) lost(lost_reason_);
  }

  void open(std::uint16_t vid, std::uint16_t pid) {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx_, &list);
    libusb_device* found = nullptr;
    for (ssize_t i = 0; i < n; ++i) {
      libusb_device_descriptor d{};
      if (libusb_get_device_descriptor(list[i], &d) == 0 && d.idVendor == vid && d.idProduct == pid) {
        found = list[i];
        break;
      }
    }
    if (!found) {
      if (list) libusb_free_device_list(list, 1);
      throw LinkError(LinkErrorKind::kNoDevice, desc_ + ": no USB device with this VID:PID is connected");
    }
    const int orc = libusb_open(found, &h_);
    // Find the vendor interface with one bulk IN and one bulk OUT endpoint.
    libusb_config_descriptor* cfg = nullptr;
    int iface = -1;
    if (orc == 0 && libusb_get_active_config_descriptor(found, &cfg) == 0) {
      for (int i = 0; i < cfg->bNumInterfaces && iface < 0; ++i) {
        const libusb_interface& itf = cfg->interface[i];
        if (itf.num_altsetting < 1) continue;
        const libusb_interface_descriptor& alt = itf.altsetting[0];
        if (alt.bInterfaceClass != LIBUSB_CLASS_VENDOR_SPEC) continue;
        std::uint8_t in = 0, out = 0;
        for (int e = 0; e < alt.bNumEndpoints; ++e) {
          const libusb_endpoint_descriptor& ep = alt.endpoint[e];
          if ((ep.bmAttributes & 3) != LIBUSB_TRANSFER_TYPE_BULK) continue;
          if (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) in = ep.bEndpointAddress;
          else out = ep.bEndpointAddress;
        }
        if (in && out) {
          iface = alt.bInterfaceNumber;
          ep_in_ = in;
          ep_out_ = out;
        }
      }
      libusb_free_config_descriptor(cfg);
    }
    libusb_free_device_list(list, 1);
    if (orc != 0)
      throw LinkError(orc == LIBUSB_ERROR_ACCESS ? LinkErrorKind::kIo : LinkErrorKind::kNoDevice,
                      desc_ + ": cannot open the device (" + libusb_error_name(orc) + ")");
    if (iface < 0)
      throw LinkError(LinkErrorKind::kNoDevice, desc_ + ": device has no vendor interface with bulk IN/OUT");
    libusb_set_auto_detach_kernel_driver(h_, 1);
    const int crc = libusb_claim_interface(h_, iface);
    if (crc != 0)
      throw LinkError(crc == LIBUSB_ERROR_BUSY ? LinkErrorKind::kIo : LinkErrorKind::kNoDevice,
                      desc_ + ": cannot claim interface " + std::to_string(iface) + " (" + libusb_error_name(crc) +
                          (crc == LIBUSB_ERROR_BUSY ? ", in use by another program)" : ")"));
    iface_ = iface;
    in_ = libusb_alloc_transfer(0);
    in_buf_.resize(4096);
    submit_in();
    if (in_lost_) throw LinkError(LinkErrorKind::kNoDevice, desc_ + ": " + lost_reason_);
  }

  void cleanup() {
    closing_ = true;
    if (in_ && in_pending_) {
      libusb_cancel_transfer(in_);
      for (int i = 0; i < 50 && in_pending_; ++i) {
        timeval tv{0, 10000};
        libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
      }
    }
    if (in_ && !in_pending_) libusb_free_transfer(in_);
    in_ = nullptr;
    if (h_) {
      if (iface_ >= 0) libusb_release_interface(h_, iface_);
      libusb_close(h_);
      h_ = nullptr;
    }
    if (ctx_) libusb_exit(ctx_);
    ctx_ = nullptr;
  }

  libusb_context* ctx_ = nullptr;
  libusb_device_handle* h_ = nullptr;
  int iface_ = -1;
  std::uint8_t ep_in_ = 0, ep_out_ = 0;
  libusb_transfer* in_ = nullptr;
  std::vector<std::uint8_t> in_buf_;
  bool in_pending_ = false, in_lost_ = false, closing_ = false;
  std::string lost_reason_;
  std::deque<std::uint8_t> rx_;
  std::string desc_;
  int write_timeout_ms_;
};

}  // namespace

std::unique_ptr<Transport> open_usb(std::uint16_t vid, std::uint16_t pid, int write_timeout_ms) {
  return std::make_unique<UsbTransport>(vid, pid, write_timeout_ms);
}

}  // namespace rins::host
