// Listing and watching depthcue cameras on USB (depthcue/host/device.h); without
// libusb in the build, both answer kUnavailable.
#include "device_impl.h"

namespace depthcue::host {

// ===========================================================================
// USB discovery and hotplug

const char* to_string(UsbCameraEventKind k) { return k == UsbCameraEventKind::kArrived ? "arrived" : "left"; }

#if defined(DEPTHCUE_WITH_USB)
namespace {
UsbCamera to_camera(const usb::UsbDeviceInfo& d) {
  UsbCamera c;
  c.uri = d.uri();
  c.vendor_id = d.vendor_id;
  c.product_id = d.product_id;
  c.serial = d.serial;
  c.manufacturer = d.manufacturer;
  c.product = d.product;
  c.port_path = d.port_path;
  c.speed = d.speed;
  c.accessible = d.accessible;
  c.open_error = d.open_error;
  c.description = d.describe();
  return c;
}
}  // namespace

class UsbCameraWatcherImpl {
 public:
  std::unique_ptr<usb::UsbDeviceMonitor> monitor;
};

Status list_usb_cameras(std::vector<UsbCamera>* out) {
  out->clear();
  std::vector<usb::UsbDeviceInfo> found;
  Status s = usb::list_usb_devices(&found);
  if (!s.is_ok()) return s;
  for (const auto& d : found) out->push_back(to_camera(d));
  return Status::ok();
}

std::unique_ptr<UsbCameraWatcher> UsbCameraWatcher::start(UsbCameraCallback callback, bool report_present,
                                                          Status* status) {
  Status local;
  Status& st = status ? *status : local;
  if (!callback) {
    st = {StatusCode::kInvalidArgument, "UsbCameraWatcher::start: the callback is empty"};
    return nullptr;
  }
  auto impl = std::make_unique<UsbCameraWatcherImpl>();
  impl->monitor = usb::UsbDeviceMonitor::start(
      [cb = std::move(callback)](const usb::UsbDeviceEvent& e) {
        cb(e.kind == usb::UsbDeviceEventKind::kArrived ? UsbCameraEventKind::kArrived : UsbCameraEventKind::kLeft,
           to_camera(e.device));
      },
      report_present, &st);
  if (!impl->monitor) return nullptr;
  return std::unique_ptr<UsbCameraWatcher>(new UsbCameraWatcher(std::move(impl)));
}
#else
class UsbCameraWatcherImpl {};

Status list_usb_cameras(std::vector<UsbCamera>* out) {
  out->clear();
  return {StatusCode::kUnavailable, "this SDK was built without USB support (libusb-1.0)"};
}

std::unique_ptr<UsbCameraWatcher> UsbCameraWatcher::start(UsbCameraCallback, bool, Status* status) {
  if (status) *status = {StatusCode::kUnavailable, "this SDK was built without USB support (libusb-1.0)"};
  return nullptr;
}
#endif

UsbCameraWatcher::UsbCameraWatcher(std::unique_ptr<UsbCameraWatcherImpl> impl) : impl_(std::move(impl)) {}
UsbCameraWatcher::~UsbCameraWatcher() = default;

}  // namespace depthcue::host
