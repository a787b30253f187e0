// The host side of the end-to-end USB VM test (vm_depthcued_usb.sh): talks to
// depthcued over USB through the host SDK (depthcue::host::Device), like an
// integrator's program.
//
//   depthcue_usb_sdk_client URI stream N WxH
//       N enhanced frames of WxH arrive (raw RGB8), numbered in order
//   depthcue_usb_sdk_client URI resume N GADGET_DIR UDC
//       N frames; then the gadget is unplugged (its UDC file cleared) mid-stream
//       and plugged in again: the SDK reports the loss and the return
//       (connection callback), reconnects by itself and the same subscription
//       delivers N more frames; the SDK's USB discovery lists the camera first,
//       and its UsbCameraWatcher reports it leaving and arriving again
//   depthcue_usb_sdk_client URI hold SECONDS READY_FILE
//       connects, writes READY_FILE, stays connected SECONDS (a first host process)
// Exit 0 on success; 1 with one line saying what was wrong.
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/host/device.h"

using namespace depthcue;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

int fail(const std::string& what) {
  std::printf("client: FAILED: %s\n", what.c_str());
  std::fflush(stdout);
  return 1;
}

bool write_udc(const std::string& gadget_dir, const std::string& name) {
  const std::string path = gadget_dir + "/UDC";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const std::string text = name + "\n";
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

// Receives n frames of w x h from `sub`; the capture sequence only grows.
int receive(host::Subscription& sub, int n, int w, int h, std::uint64_t* last_seq, const char* phase) {
  const auto t0 = Clock::now();
  double transport_ms = 0;
  for (int i = 0; i < n; ++i) {
    host::Frame f;
    if (!sub.next(&f, milliseconds(60000))) return fail(std::string(phase) + ": frame " + std::to_string(i) + " did not come");
    if (f.meta.width_px != w || f.meta.height_px != h)
      return fail(std::string(phase) + ": frame is " + std::to_string(f.meta.width_px) + "x" +
                  std::to_string(f.meta.height_px) + ", expected " + std::to_string(w) + "x" + std::to_string(h));
    if (f.meta.stream != protocol::StreamKind::kEnhanced || f.payload.size() != f.meta.payload_bytes ||
        f.payload.size() < static_cast<std::size_t>(w) * h * 3)
      return fail(std::string(phase) + ": not a whole enhanced RGB frame (" + std::to_string(f.payload.size()) + " bytes)");
    if (*last_seq != 0 && f.meta.capture_sequence <= *last_seq)
      return fail(std::string(phase) + ": capture sequence went from " + std::to_string(*last_seq) + " to " +
                  std::to_string(f.meta.capture_sequence));
    *last_seq = f.meta.capture_sequence;
    transport_ms += f.transport_ms();
  }
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("client: %s: %d enhanced %dx%d frames over USB, %.1f frames/s, transport %.1f ms mean, last capture %llu\n",
              phase, n, w, h, n / s, transport_ms / n, static_cast<unsigned long long>(*last_seq));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s URI stream N WxH | URI resume N GADGET_DIR UDC | URI hold SECONDS READY_FILE\n",
                 argv[0]);
    return 2;
  }
  const std::string uri = argv[1], cmd = argv[2];
  host::ConnectOptions o;
  o.client_name = "usb-e2e";
  o.connect_timeout = milliseconds(10000);
  o.request_timeout = milliseconds(30000);
  // The credentials the script provisioned (a USB function needs them, as any listener but loopback does).
  if (const char* c = std::getenv("DEPTHCUE_CREDENTIALS"); c && *c) o.credentials_file = c;

  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::pair<host::ConnectionState, std::string>> changes;
  std::int64_t connected_at_ns = 0;  // when the SDK last said kConnected (system clock)
  Status s;
  auto dev = host::Device::connect(uri, o, &s);
  if (!dev) return fail("connect " + uri + ": " + s.to_string());
  dev->set_connection_callback([&](host::ConnectionState st, const std::string& why) {
    std::lock_guard<std::mutex> lock(mu);
    changes.emplace_back(st, why);
    if (st == host::ConnectionState::kConnected)
      connected_at_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::system_clock::now().time_since_epoch()).count();
    cv.notify_all();
  });
  const protocol::DeviceInfo info = dev->info();
  std::printf("client: connected to %s, serial %s, model %s\n", uri.c_str(), info.identity.serial.c_str(),
              info.identity.model.c_str());

  if (cmd == "hold" && argc == 5) {
    std::ofstream(argv[4]) << "connected\n";
    std::this_thread::sleep_for(std::chrono::duration<double>(std::atof(argv[3])));
    return 0;
  }

  protocol::SubscribeOptions so;
  so.stream = protocol::StreamKind::kEnhanced;
  so.codec = protocol::Codec::kRaw;
  so.queue_depth = 4;
  auto sub = dev->subscribe(so, &s, 8);
  if (!sub) return fail("subscribe: " + s.to_string());
  const int n = std::atoi(argv[3]);
  std::uint64_t last = 0;

  if (cmd == "stream" && argc == 5) {
    int w = 0, h = 0;
    if (std::sscanf(argv[4], "%dx%d", &w, &h) != 2) return fail(std::string("bad size ") + argv[4]);
    return receive(*sub, n, w, h, &last, "stream");
  }
  if (cmd == "resume" && argc == 6) {
    const std::string gadget = argv[4], udc = argv[5];
    // Discovery: the camera is listed under the address it was reached by.
    std::vector<host::UsbCamera> cams;
    if (Status ls = host::list_usb_cameras(&cams); !ls.is_ok()) return fail("list_usb_cameras: " + ls.to_string());
    bool listed = false;
    for (const auto& c : cams) {
      std::printf("client: attached: %s  %s\n", c.uri.c_str(), c.description.c_str());
      listed = listed || c.uri == uri;
    }
    if (!listed) return fail(uri + " is not among the attached USB cameras");
    // Hotplug as SDK events.
    std::vector<std::pair<host::UsbCameraEventKind, std::string>> usb_events;
    Status ws;
    auto watcher = host::UsbCameraWatcher::start(
        [&](host::UsbCameraEventKind k, const host::UsbCamera& c) {
          std::lock_guard<std::mutex> lock(mu);
          usb_events.emplace_back(k, c.uri);
          cv.notify_all();
        },
        true, &ws);
    if (!watcher) return fail("UsbCameraWatcher: " + ws.to_string());
    host::Frame first;
    if (!sub->next(&first, milliseconds(60000))) return fail("no first frame");
    const int w = first.meta.width_px, h = first.meta.height_px;
    last = first.meta.capture_sequence;
    if (int rc = receive(*sub, n, w, h, &last, "before the unplug")) return rc;
    // Unplug mid-stream.
    if (!write_udc(gadget, "")) return fail("clearing " + gadget + "/UDC");
    std::printf("client: unplugged (cleared %s/UDC)\n", gadget.c_str());
    {
      std::unique_lock<std::mutex> lock(mu);
      if (!cv.wait_for(lock, milliseconds(20000), [&] {
            for (auto& c : changes)
              if (c.first == host::ConnectionState::kReconnecting) return true;
            return false;
          }))
        return fail("the SDK did not report the loss");
      for (auto& c : changes)
        if (c.first == host::ConnectionState::kReconnecting) std::printf("client: SDK: reconnecting: %s\n", c.second.c_str());
    }
    std::this_thread::sleep_for(milliseconds(1500));  // unplugged for a while: retries fail meanwhile
    if (dev->state() == host::ConnectionState::kConnected) return fail("connected while unplugged");
    if (!write_udc(gadget, udc)) return fail("writing " + udc + " to " + gadget + "/UDC");
    std::printf("client: plugged in again (%s)\n", udc.c_str());
    const auto replugged_at = Clock::now();
    {
      std::unique_lock<std::mutex> lock(mu);
      if (!cv.wait_for(lock, milliseconds(30000), [&] {
            return !changes.empty() && changes.back().first == host::ConnectionState::kConnected;
          }))
        return fail("the SDK did not reconnect (state " + std::string(host::to_string(dev->state())) + ", last error " +
                    dev->last_error() + ")");
    }
    std::printf("client: SDK: connected again after %llu reconnect(s), %.2f s after the replug\n",
                static_cast<unsigned long long>(dev->reconnects()),
                std::chrono::duration<double>(Clock::now() - replugged_at).count());
    {
      // The watcher saw the camera leave, then arrive.
      std::unique_lock<std::mutex> lock(mu);
      auto left_then_arrived = [&] {
        bool left = false;
        for (auto& e : usb_events) {
          if (e.second != uri) continue;
          if (e.first == host::UsbCameraEventKind::kLeft) left = true;
          if (e.first == host::UsbCameraEventKind::kArrived && left) return true;
        }
        return false;
      };
      if (!cv.wait_for(lock, milliseconds(10000), left_then_arrived)) {
        std::string seen;
        for (auto& e : usb_events) seen += std::string(" ") + host::to_string(e.first) + " " + e.second;
        return fail("the UsbCameraWatcher did not report " + uri + " leaving and arriving (saw:" + seen + ")");
      }
      for (auto& e : usb_events) std::printf("client: watcher: %s %s\n", host::to_string(e.first), e.second.c_str());
    }
    if (dev->reconnects() != 1) return fail("expected 1 reconnect, got " + std::to_string(dev->reconnects()));
    // The same subscription resumes by itself: frames received after the
    // reconnection (those queued here before the unplug do not count).
    std::int64_t since = 0;
    {
      std::lock_guard<std::mutex> lock(mu);
      since = connected_at_ns;
    }
    int stale = 0;
    for (;;) {
      host::Frame f;
      if (!sub->next(&f, milliseconds(60000))) return fail("no frame after the replug");
      if (f.receive_time_unix_ns < since) {
        ++stale;
        last = f.meta.capture_sequence;
        continue;
      }
      if (f.meta.capture_sequence <= last) return fail("capture sequence went backwards after the replug");
      last = f.meta.capture_sequence;
      break;
    }
    std::printf("client: first frame after the replug: capture %llu (%d queued before the unplug skipped)\n",
                static_cast<unsigned long long>(last), stale);
    if (int rc = receive(*sub, n, w, h, &last, "after the replug")) return rc;
    if (sub->ended()) return fail("the subscription ended");
    return 0;
  }
  std::fprintf(stderr, "%s: unknown command or arguments\n", argv[0]);
  return 2;
}
