// The process's libusb context and its event thread, shared by every stream and
// monitor (reference counted: the last user stops the thread and exits libusb),
// and the description of a libusb device as a UsbDeviceInfo.
#pragma once

#include <libusb.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>
#include <string>
#include <thread>

#include "depthcue/status.h"
#include "depthcue/usb/host_devices.h"

namespace depthcue::usb {

class UsbContext {
 public:
  /// The shared context (made on first use). Null with *status when libusb
  /// cannot start (kUnavailable).
  static std::shared_ptr<UsbContext> get(Status* status);
  ~UsbContext();
  libusb_context* ctx() const { return ctx_; }
  /// Keeps `p` alive until libusb has exited (what a libusb callback may still
  /// touch after its owner is gone).
  void keep_until_exit(std::shared_ptr<void> p) {
    std::lock_guard<std::mutex> lock(keep_mu_);
    keep_.push_back(std::move(p));
  }

 private:
  UsbContext() = default;
  libusb_context* ctx_ = nullptr;
  std::thread events_;
  std::atomic<bool> stop_{false};
  std::mutex keep_mu_;
  std::vector<std::shared_ptr<void>> keep_;
};

/// Fills `out` from the descriptors (no I/O) when `dev` has a depthcue
/// interface; false otherwise.
bool describe_depthcue_device(libusb_device* dev, UsbDeviceInfo* out);
/// Opens `dev` to read its strings (manufacturer, product, serial); on failure
/// sets accessible = false and open_error.
void read_device_strings(libusb_device* dev, UsbDeviceInfo* out);
std::string libusb_text(int error);  ///< "LIBUSB_ERROR_BUSY (Resource busy)"

}  // namespace depthcue::usb
