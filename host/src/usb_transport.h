// USB link: vendor-specific interface (class 0xFF) with one bulk IN and one bulk OUT endpoint, through
// libusb's asynchronous API. An IN transfer is always in flight; write() submits an OUT transfer with
// a timeout. Timeouts, stalls and device removal (LIBUSB_TRANSFER_NO_DEVICE, LIBUSB_ERROR_NO_DEVICE)
// become LinkErrors with one clear line.
#pragma once

#include <cstdint>
#include <memory>

#include "transport.h"

namespace rins::host {

constexpr std::uint16_t kDefaultUsbVid = 0x1209;  // pid.codes
constexpr std::uint16_t kDefaultUsbPid = 0x2A17;  // rins navigation board (development id)

std::unique_ptr<Transport> open_usb(std::uint16_t vid, std::uint16_t pid, int write_timeout_ms = 1000);

}  // namespace rins::host
