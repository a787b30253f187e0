#include "usb_context.h"

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <tuple>
#include <vector>

#include "depthcue/usb/wire.h"

namespace depthcue::usb {
namespace {

std::mutex g_mu;
std::weak_ptr<UsbContext> g_ctx;

const char* speed_name(int s) {
  switch (s) {
    case LIBUSB_SPEED_LOW: return "low";
    case LIBUSB_SPEED_FULL: return "full";
    case LIBUSB_SPEED_HIGH: return "high";
    case LIBUSB_SPEED_SUPER: return "super";
    case LIBUSB_SPEED_SUPER_PLUS: return "super+";
    default: return "unknown";
  }
}

bool is_depthcue(const libusb_interface_descriptor& d) {
  return d.bInterfaceClass == kInterfaceClass && d.bInterfaceSubClass == kInterfaceSubClass &&
         d.bInterfaceProtocol == kInterfaceProtocol;
}

}  // namespace

std::string libusb_text(int error) {
  return std::string(libusb_error_name(error)) + " (" + libusb_strerror(static_cast<libusb_error>(error)) + ")";
}

std::shared_ptr<UsbContext> UsbContext::get(Status* status) {
  std::lock_guard<std::mutex> lock(g_mu);
  if (auto c = g_ctx.lock()) return c;
  std::shared_ptr<UsbContext> c(new UsbContext());
  const int r = libusb_init(&c->ctx_);
  if (r != 0) {
    c->ctx_ = nullptr;
    *status = {StatusCode::kUnavailable, "libusb_init: " + libusb_text(r)};
    return nullptr;
  }
  UsbContext* self = c.get();
  c->events_ = std::thread([self] {
    while (!self->stop_.load()) {
      timeval tv{0, 200000};
      libusb_handle_events_timeout_completed(self->ctx_, &tv, nullptr);
    }
  });
  g_ctx = c;
  return c;
}

UsbContext::~UsbContext() {
  stop_.store(true);
  if (ctx_) libusb_interrupt_event_handler(ctx_);
  if (events_.joinable()) events_.join();
  if (ctx_) libusb_exit(ctx_);
}

bool describe_depthcue_device(libusb_device* dev, UsbDeviceInfo* out) {
  libusb_device_descriptor dd{};
  if (libusb_get_device_descriptor(dev, &dd) != 0) return false;
  libusb_config_descriptor* cfg = nullptr;
  if (libusb_get_active_config_descriptor(dev, &cfg) != 0 || !cfg) {
    cfg = nullptr;
    if (dd.bNumConfigurations == 0 || libusb_get_config_descriptor(dev, 0, &cfg) != 0 || !cfg) return false;
  }
  bool found = false;
  UsbDeviceInfo info;
  for (int i = 0; i < cfg->bNumInterfaces && !found; ++i) {
    const libusb_interface& itf = cfg->interface[i];
    for (int a = 0; a < itf.num_altsetting && !found; ++a) {
      const libusb_interface_descriptor& d = itf.altsetting[a];
      if (!is_depthcue(d)) continue;
      for (int e = 0; e < d.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = d.endpoint[e];
        if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        if (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) {
          if (!info.endpoint_in) {
            info.endpoint_in = ep.bEndpointAddress;
            info.max_packet = ep.wMaxPacketSize;
          }
        } else if (!info.endpoint_out) {
          info.endpoint_out = ep.bEndpointAddress;
        }
      }
      if (info.endpoint_in && info.endpoint_out) {
        info.interface_number = d.bInterfaceNumber;
        found = true;
      }
    }
  }
  libusb_free_config_descriptor(cfg);
  if (!found) return false;
  info.vendor_id = dd.idVendor;
  info.product_id = dd.idProduct;
  info.bus = libusb_get_bus_number(dev);
  info.address = libusb_get_device_address(dev);
  std::uint8_t ports[8];
  const int np = libusb_get_port_numbers(dev, ports, 8);
  info.port_path = std::to_string(info.bus);
  for (int i = 0; i < np; ++i) info.port_path += (i == 0 ? "-" : ".") + std::to_string(ports[i]);
  info.speed = speed_name(libusb_get_device_speed(dev));
  *out = info;
  return true;
}

void read_device_strings(libusb_device* dev, UsbDeviceInfo* out) {
  libusb_device_descriptor dd{};
  if (libusb_get_device_descriptor(dev, &dd) != 0) return;
  libusb_device_handle* h = nullptr;
  const int r = libusb_open(dev, &h);
  if (r != 0) {
    out->accessible = false;
    out->open_error = "cannot open bus " + std::to_string(out->bus) + " device " + std::to_string(out->address) +
                      ": " + libusb_text(r) +
                      (r == LIBUSB_ERROR_ACCESS ? " (no permission: install host/usb/70-depthcue.rules)" : "");
    return;
  }
  auto str = [&](std::uint8_t index, std::string* s) {
    if (!index) return;
    unsigned char buf[256];
    const int n = libusb_get_string_descriptor_ascii(h, index, buf, sizeof buf);
    if (n > 0) s->assign(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n));
  };
  str(dd.iSerialNumber, &out->serial);
  str(dd.iManufacturer, &out->manufacturer);
  str(dd.iProduct, &out->product);
  libusb_close(h);
}

std::string UsbDeviceInfo::uri() const {
  UsbAddress a;
  if (!serial.empty()) {
    a.kind = UsbAddress::Kind::kSerial;
    a.serial = serial;
  } else {
    a.kind = UsbAddress::Kind::kVidPid;
    a.vendor_id = vendor_id;
    a.product_id = product_id;
  }
  return a.uri();
}

bool UsbDeviceInfo::matches(const UsbAddress& a) const {
  if (a.kind == UsbAddress::Kind::kSerial) return !serial.empty() && serial == a.serial;
  return vendor_id == a.vendor_id && product_id == a.product_id;
}

std::string UsbDeviceInfo::describe() const {
  char b[32];
  std::snprintf(b, sizeof b, "%04x:%04x", vendor_id, product_id);
  std::string d = b;
  if (!serial.empty()) d += " serial " + serial;
  if (!product.empty()) d += " '" + product + "'";
  d += " bus " + std::to_string(bus) + " port " + port_path + " " + speed + " speed";
  if (!accessible) d += " (" + open_error + ")";
  return d;
}

Status list_usb_devices(std::vector<UsbDeviceInfo>* out) {
  out->clear();
  Status s;
  auto ctx = UsbContext::get(&s);
  if (!ctx) return s;
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx->ctx(), &list);
  if (n < 0) return {StatusCode::kInternal, "libusb_get_device_list: " + libusb_text(static_cast<int>(n))};
  for (ssize_t i = 0; i < n; ++i) {
    UsbDeviceInfo info;
    if (!describe_depthcue_device(list[i], &info)) continue;
    read_device_strings(list[i], &info);
    out->push_back(info);
  }
  libusb_free_device_list(list, 1);
  std::sort(out->begin(), out->end(), [](const UsbDeviceInfo& a, const UsbDeviceInfo& b) {
    return std::tie(a.bus, a.port_path, a.address) < std::tie(b.bus, b.port_path, b.address);
  });
  return Status::ok();
}

const char* to_string(UsbDeviceEventKind k) {
  return k == UsbDeviceEventKind::kArrived ? "arrived" : "left";
}

}  // namespace depthcue::usb
