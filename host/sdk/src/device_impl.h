// The host SDK's Device behind its facade (depthcue/host/device.h): the state a
// connection, its I/O thread, its subscriptions and its callbacks share. Private to
// host/sdk. The parts, one file each:
//   device.cpp         the facade: Device, Frame and ConnectionState's names
//   connection.cpp     connecting, reconnecting, sending, and the I/O loop that reads
//                      replies, events and frames
//   subscriptions.cpp  subscribing, cancelling, Subscription
//   usb_cameras.cpp    listing and watching depthcue cameras on USB
//
// Thread-safety: DeviceImpl is thread-safe (mu_ guards its state, send_mu_ the stream).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/bounded_queue.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/tcp.h"

#if defined(DEPTHCUE_WITH_USB)
#include "depthcue/usb/host_devices.h"
#include "depthcue/usb/host_uri.h"
#endif

namespace depthcue::host {

using protocol::MessageType;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

inline std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}
inline std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

struct SubscriptionState {
  SubscriptionState(std::uint32_t id, const protocol::SubscribeOptions& o, int depth)
      : client_id(id), options(o), queue(static_cast<std::size_t>(std::max(depth, 1)), OverflowPolicy::kDropOldest) {}
  const std::uint32_t client_id;
  protocol::SubscribeOptions options;
  std::atomic<std::uint32_t> server_id{0};
  std::atomic<bool> active{false};     // subscribed once: restored after a reconnect
  std::atomic<bool> ended{false};
  std::atomic<std::uint64_t> received{0};
  BoundedQueue<Frame> queue;
  FrameCallback callback;
  std::thread delivery;
  std::mutex once_mu;                  // cancel() once
  bool cancelled = false;
  // The picture watch (none for a snapshot): the io thread feeds it frames, the
  // watchdog the time.
  mutable std::mutex watch_mu;
  std::unique_ptr<PictureWatch> watch;  // guarded by watch_mu
  std::string device_stalled;           // guarded by watch_mu: the device's STALLED reason, "" after RESUMED
};

// Where a Device connects: a TCP endpoint, or (in a build with USB) a usb://
// address. Every reconnection opens the same kind of stream.
struct Target {
  bool usb = false;
  protocol::TcpEndpoint tcp;
#if defined(DEPTHCUE_WITH_USB)
  usb::UsbAddress usb_address;
#endif
};

class DeviceImpl : public std::enable_shared_from_this<DeviceImpl> {
 public:
  DeviceImpl(std::string uri, Target target, ConnectOptions o)
      : uri_(std::move(uri)), target_(std::move(target)), opt_(std::move(o)) {}
  ~DeviceImpl() { shutdown(); }

  Status connect_first();
  void shutdown();

  Status call(v1::Request& req, v1::Response* resp, milliseconds timeout);
  Status call(v1::Request& req, v1::Response* resp) { return call(req, resp, opt_.request_timeout); }

  std::shared_ptr<SubscriptionState> add_subscription(const protocol::SubscribeOptions& o, int depth, FrameCallback cb,
                                                      Status* status, bool snapshot = false);
  void cancel_subscription(const std::shared_ptr<SubscriptionState>& s);

  protocol::DeviceInfo info() const {
    std::lock_guard<std::mutex> lock(mu_);
    return info_;
  }
  protocol::Role role() const {
    std::lock_guard<std::mutex> lock(mu_);
    return role_;
  }
  ConnectionState state() const {
    std::lock_guard<std::mutex> lock(mu_);
    return state_;
  }
  std::string last_error() const {
    std::lock_guard<std::mutex> lock(mu_);
    return last_error_;
  }
  std::uint64_t reconnects() const { return reconnects_.load(); }
  void set_event_callback(EventCallback cb) {
    std::lock_guard<std::mutex> lock(mu_);
    event_cb_ = std::move(cb);
  }
  void set_connection_callback(ConnectionCallback cb) {
    std::lock_guard<std::mutex> lock(mu_);
    conn_cb_ = std::move(cb);
  }
  Status set_picture_watch(const PictureWatchOptions& o);
  PictureWatchOptions picture_watch() const {
    std::lock_guard<std::mutex> lock(mu_);
    return watch_opts_;
  }

 private:
  using Done = std::function<void(const v1::Response&)>;
  Status open(std::unique_ptr<protocol::ByteStream>* stream, v1::HelloReply* reply);
  Status open_stream(std::unique_ptr<protocol::ByteStream>* stream);
  void adopt(std::unique_ptr<protocol::ByteStream> stream, const v1::HelloReply& reply);
  void start_usb_monitor();
  void io_main();
  std::string read_loop();  // returns why the connection ended
  void disconnected(const std::string& why, bool give_up);
  Status send(MessageType t, const std::string& msg, std::uint64_t epoch);
  Status send_request(v1::Request& req, Done done, std::uint64_t* id_out);
  void refresh_info_async();
  void restore_subscriptions();
  void deliver(Frame&& f);
  void on_event(const v1::Event& e);
  void post(std::function<void()> fn);
  void watchdog_main();
  /// Hands the picture watch's events to the event callback.
  void raise(std::vector<protocol::Event>& events);

  const std::string uri_;
  const Target target_;
  const ConnectOptions opt_;

  mutable std::mutex mu_;            // state below
  std::condition_variable cv_;       // state changes, shutdown
  ConnectionState state_ = ConnectionState::kReconnecting;
  std::string last_error_;
  protocol::DeviceInfo info_;
  protocol::Role role_ = protocol::Role::kNone;
  std::uint64_t epoch_ = 0;          // connection number; 0 = none
  std::map<std::uint64_t, std::pair<std::uint64_t, Done>> pending_;  // id -> (epoch, done)
  std::uint64_t next_request_id_ = 1;
  std::vector<std::shared_ptr<SubscriptionState>> subs_;
  std::uint32_t next_client_sub_ = 1;
  EventCallback event_cb_;
  ConnectionCallback conn_cb_;
  PictureWatchOptions watch_opts_{opt_.picture_watch};
  bool stop_ = false;
  bool usb_arrived_ = false;         // hotplug: a matching USB device came: retry now

  std::mutex send_mu_;               // the stream pointer and writes
  std::unique_ptr<protocol::ByteStream> stream_;
  std::string usb_port_;             // the USB device behind stream_ (bus-port path), "" if none
  std::uint64_t stream_epoch_ = 0;
  std::atomic<std::int64_t> last_send_ns_{0};
  milliseconds heartbeat_{1000};
  milliseconds idle_{10000};

  std::thread io_thread_;
  std::thread callback_thread_;
  std::thread watchdog_thread_;
  DeviceClockEstimator clock_;       // io thread (and connect_first, before it starts)
  std::atomic<bool> estimate_clock_{opt_.picture_watch.clock == DeviceClock::kEstimated};
  BoundedQueue<std::function<void()>> callbacks_{1024, OverflowPolicy::kDropOldest};
  std::atomic<std::uint64_t> reconnects_{0};
#if defined(DEPTHCUE_WITH_USB)
  std::unique_ptr<usb::UsbDeviceMonitor> usb_monitor_;  // usb:// only; destroyed before the threads end
#endif
};

}  // namespace depthcue::host
