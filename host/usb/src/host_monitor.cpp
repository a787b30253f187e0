#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "usb_context.h"
#include "depthcue/usb/host_devices.h"

namespace depthcue::usb {
namespace {

using std::chrono::milliseconds;

// What libusb's hotplug callback reaches. libusb may still be inside the
// callback while it is deregistered, so this outlives the monitor: the shared
// context keeps it until libusb exits.
struct Trampoline {
  std::mutex mu;
  UsbMonitorImpl* impl = nullptr;
};

}  // namespace

class UsbMonitorImpl {
 public:
  UsbDeviceMonitor::Callback callback;
  std::shared_ptr<UsbContext> ctx;
  std::shared_ptr<Trampoline> tramp;
  libusb_hotplug_callback_handle handle = 0;
  bool registered = false;
  std::thread worker;
  mutable std::mutex mu;
  std::condition_variable cv;
  std::deque<std::pair<libusb_hotplug_event, libusb_device*>> queue;  // each holds a reference
  std::map<libusb_device*, UsbDeviceInfo> present;                     // each holds a reference
  bool stop = false;

  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device* dev, libusb_hotplug_event ev, void* user) {
    auto* t = static_cast<Trampoline*>(user);
    std::lock_guard<std::mutex> l(t->mu);
    if (!t->impl) return 0;
    UsbMonitorImpl* self = t->impl;
    std::lock_guard<std::mutex> lock(self->mu);
    self->queue.emplace_back(ev, libusb_ref_device(dev));
    self->cv.notify_all();
    return 0;  // stay registered
  }

  void run() {
    for (;;) {
      std::pair<libusb_hotplug_event, libusb_device*> item;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || !queue.empty(); });
        if (stop) return;
        item = queue.front();
        queue.pop_front();
      }
      libusb_device* dev = item.second;
      if (item.first == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) {
        UsbDeviceInfo info;
        if (!describe_depthcue_device(dev, &info)) {
          libusb_unref_device(dev);
          continue;
        }
        // udev may still be setting the node's permissions: a few tries.
        for (int i = 0; i < 10; ++i) {
          UsbDeviceInfo tried = info;
          read_device_strings(dev, &tried);
          if (tried.accessible || i == 9) {
            info = tried;
            break;
          }
          std::this_thread::sleep_for(milliseconds(50));
        }
        bool fresh = false;
        {
          std::lock_guard<std::mutex> lock(mu);
          fresh = present.emplace(dev, info).second;
        }
        if (!fresh) libusb_unref_device(dev);
        else if (callback) callback({UsbDeviceEventKind::kArrived, info});
      } else {
        UsbDeviceInfo info;
        bool known = false;
        {
          std::lock_guard<std::mutex> lock(mu);
          auto it = present.find(dev);
          if (it != present.end()) {
            info = it->second;
            libusb_unref_device(it->first);
            present.erase(it);
            known = true;
          }
        }
        libusb_unref_device(dev);
        if (known && callback) callback({UsbDeviceEventKind::kLeft, info});
      }
    }
  }

  ~UsbMonitorImpl() {
    {
      std::lock_guard<std::mutex> l(tramp->mu);
      tramp->impl = nullptr;
    }
    if (registered) libusb_hotplug_deregister_callback(ctx->ctx(), handle);
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
      cv.notify_all();
    }
    if (worker.joinable()) worker.join();
    for (auto& q : queue) libusb_unref_device(q.second);
    for (auto& p : present) libusb_unref_device(p.first);
    ctx->keep_until_exit(tramp);
  }
};

std::unique_ptr<UsbDeviceMonitor> UsbDeviceMonitor::start(Callback callback, bool report_present, Status* status) {
  if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    *status = {StatusCode::kUnavailable, "this libusb has no hotplug support"};
    return nullptr;
  }
  Status s;
  auto ctx = UsbContext::get(&s);
  if (!ctx) {
    *status = s;
    return nullptr;
  }
  auto impl = std::make_unique<UsbMonitorImpl>();
  impl->callback = std::move(callback);
  impl->ctx = ctx;
  impl->tramp = std::make_shared<Trampoline>();
  impl->tramp->impl = impl.get();
  impl->worker = std::thread([p = impl.get()] { p->run(); });
  const int flags = report_present ? LIBUSB_HOTPLUG_ENUMERATE : 0;
  const int r = libusb_hotplug_register_callback(
      ctx->ctx(), LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, flags,
      LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, &UsbMonitorImpl::on_hotplug,
      impl->tramp.get(), &impl->handle);
  if (r != 0) {
    *status = {StatusCode::kInternal, "libusb_hotplug_register_callback: " + libusb_text(r)};
    return nullptr;
  }
  impl->registered = true;
  *status = Status::ok();
  return std::unique_ptr<UsbDeviceMonitor>(new UsbDeviceMonitor(std::move(impl)));
}

UsbDeviceMonitor::UsbDeviceMonitor(std::unique_ptr<UsbMonitorImpl> impl) : impl_(std::move(impl)) {}
UsbDeviceMonitor::~UsbDeviceMonitor() = default;

std::vector<UsbDeviceInfo> UsbDeviceMonitor::present() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<UsbDeviceInfo> out;
  for (auto& p : impl_->present) out.push_back(p.second);
  return out;
}

}  // namespace depthcue::usb
