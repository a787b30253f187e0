// depthcue host SDK: attached depthcue USB devices, now and as they come and go
// (docs/USB.md, "Discovery and hotplug").
//
// A depthcue device is any USB device with a depthcue interface (vendor class,
// subclass 0xdc, protocol 0x01: wire.h), whatever its VID:PID.
//
// Hotplug needs libusb's hotplug support (Linux: udev running, as on every
// desktop and most embedded systems; without udevd no arrival is ever seen).
//
// Thread-safety: list_usb_devices is thread-safe. UsbDeviceMonitor is
// thread-safe; its callback runs on the monitor's own thread, one event at a
// time, in the order the events happened, and may call anything except the
// monitor's destructor.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/status.h"
#include "depthcue/usb/host_uri.h"

namespace depthcue::usb {

struct UsbDeviceInfo {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;        ///< iSerialNumber ("" if none or the device could not be opened)
  std::string manufacturer;  ///< iManufacturer
  std::string product;       ///< iProduct
  int bus = 0;
  int address = 0;
  std::string port_path;     ///< "1-1.2": bus, then the hub ports
  std::string speed;         ///< "full", "high", "super", "super+", "low" or "unknown"
  int interface_number = -1;
  std::uint8_t endpoint_in = 0, endpoint_out = 0;  ///< bulk endpoint addresses
  std::uint16_t max_packet = 0;                    ///< of the IN endpoint
  bool accessible = true;   ///< false: opening it failed (permissions: docs/USB.md)
  std::string open_error;   ///< why, when not accessible

  /// usb://serial/SERIAL when the serial is known, else usb://VID:PID.
  std::string uri() const;
  bool matches(const UsbAddress& a) const;
  /// "1209:0001 serial SIM-0042 'depthcue' bus 1 port 1-1 high speed"
  std::string describe() const;
};

/// Every attached depthcue device, in a stable order (bus, then port path).
Status list_usb_devices(std::vector<UsbDeviceInfo>* out);

enum class UsbDeviceEventKind { kArrived, kLeft };
const char* to_string(UsbDeviceEventKind k);

struct UsbDeviceEvent {
  UsbDeviceEventKind kind = UsbDeviceEventKind::kArrived;
  UsbDeviceInfo device;  ///< for kLeft: as it was when it arrived
};

class UsbMonitorImpl;

/// Reports depthcue devices as they are plugged in and out.
class UsbDeviceMonitor {
 public:
  using Callback = std::function<void(const UsbDeviceEvent&)>;
  /// Starts watching. With `report_present`, devices attached now come first as
  /// kArrived. Null with *status: kUnavailable when this libusb has no hotplug
  /// support, kInternal for a libusb failure.
  static std::unique_ptr<UsbDeviceMonitor> start(Callback callback, bool report_present, Status* status);
  /// Stops watching; no callback runs after it returns.
  ~UsbDeviceMonitor();
  UsbDeviceMonitor(const UsbDeviceMonitor&) = delete;
  UsbDeviceMonitor& operator=(const UsbDeviceMonitor&) = delete;
  /// The depthcue devices attached now, as the monitor saw them arrive.
  std::vector<UsbDeviceInfo> present() const;

 private:
  explicit UsbDeviceMonitor(std::unique_ptr<UsbMonitorImpl> impl);
  std::unique_ptr<UsbMonitorImpl> impl_;
};

}  // namespace depthcue::usb
