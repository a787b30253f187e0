#include "depthcue/usb/gadget_listener.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/usb/ch9.h>
#include <linux/usb/functionfs.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "configfs.h"
#include "linux_aio.h"
#include "depthcue/usb/wire.h"

namespace depthcue::usb {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

std::string errno_text(int e) { return std::strerror(e); }

/// How long an OPEN_SESSION may wait for the previous session's I/O to drain.
constexpr milliseconds kOpenDrainLimit{2000};
/// An endpoint's I/O fails with ESHUTDOWN when the link goes down; the link
/// event (DISABLE, UNBIND) may come a moment later: the same reason either way.
const char kEndpointDown[] = "USB link down: the endpoint was disabled (the host disconnected or deconfigured the device)";

}  // namespace

const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::kDown: return "down";
    case LinkState::kConfigured: return "configured";
  }
  return "?";
}

bool is_gadget_listen(const std::string& spec) {
  return spec == "usb" || (spec.rfind("usb:", 0) == 0 && spec.rfind("usb://", 0) != 0);
}

Status parse_gadget_listen(const std::string& spec, GadgetOptions* out) {
  if (!is_gadget_listen(spec))
    return {StatusCode::kInvalidArgument,
            "listen address '" + spec + "' is not usb or usb:FFS_DIR[?udc=NAME] (usb://... is the host's form)"};
  GadgetOptions o = *out;
  std::string rest = spec.size() > 4 ? spec.substr(4) : "";
  std::string query;
  if (const auto q = rest.find('?'); q != std::string::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (!rest.empty()) {
    if (rest[0] != '/')
      return {StatusCode::kInvalidArgument, "listen address '" + spec + "': the FunctionFS folder '" + rest +
                                                "' must be an absolute path"};
    o.ffs_dir = rest;
  }
  std::stringstream ss(query);
  std::string kv;
  while (std::getline(ss, kv, '&')) {
    if (kv.empty()) continue;
    const auto eq = kv.find('=');
    const std::string key = kv.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : kv.substr(eq + 1);
    if (key == "udc") {
      if (value.empty()) return {StatusCode::kInvalidArgument, "listen address '" + spec + "': udc= needs a value"};
      o.udc = value;
    } else if (key == "gadget") {
      if (value.empty() || value[0] != '/')
        return {StatusCode::kInvalidArgument, "listen address '" + spec + "': gadget= needs an absolute path"};
      o.gadget_dir = value;
    } else {
      return {StatusCode::kInvalidArgument, "listen address '" + spec + "': unknown option '" + key +
                                                "' (known: udc, gadget)"};
    }
  }
  *out = o;
  return Status::ok();
}

// ---------------------------------------------------------------------------
// The engine: ep0 events, AIO completions and the session state, on one thread;
// the streams' calls run on their own threads under the same mutex.

struct Session {
  enum class State {
    kOpen,        ///< reads and writes flow
    kHostClosed,  ///< CLOSE_SESSION: reads drain to end of stream, writes fail
    kClosing,     ///< shut down here: written bytes linger, then the endpoints halt
    kEnded,
  };
  std::uint32_t id = 0;
  State state = State::kOpen;
  std::string reason;  ///< why it ended
};

namespace {

struct IoBuf {
  enum class State { kFree, kFilling, kQueued, kDone };
  std::uint8_t* mem = nullptr;
  std::size_t capacity = 0;
  std::size_t length = 0;  ///< write: bytes queued; read: bytes received (kDone)
  std::size_t offset = 0;  ///< read: bytes consumed
  bool write = false;
  bool zlp = false;
  std::uint32_t session = 0;  ///< the session it was queued for
  State state = State::kFree;
  iocb cb{};
  ~IoBuf() { std::free(mem); }
};

std::unique_ptr<IoBuf> make_buf(std::size_t bytes, bool write, bool zlp) {
  auto b = std::make_unique<IoBuf>();
  void* p = nullptr;
  if (::posix_memalign(&p, 4096, std::max<std::size_t>(bytes, 64)) != 0) return nullptr;
  b->mem = static_cast<std::uint8_t*>(p);
  b->capacity = bytes;
  b->write = write;
  b->zlp = zlp;
  return b;
}

}  // namespace

class GadgetEngine {
 public:
  explicit GadgetEngine(GadgetOptions o) : opt_(std::move(o)) {}
  ~GadgetEngine() {
    close();
    if (wake_ >= 0) ::close(wake_);  // here, not in close(): streams may still call wake()
  }

  Status open();
  void close();

  std::shared_ptr<Session> accept(milliseconds timeout, Status* status);
  void shutdown_listener();

  Status read_some(const std::shared_ptr<Session>& s, void* buf, std::size_t size, milliseconds timeout,
                   std::size_t* got);
  Status write_all(const std::shared_ptr<Session>& s, const protocol::ConstBuffer* buffers, int count,
                   milliseconds timeout);
  bool wait_writable(const std::shared_ptr<Session>& s, milliseconds timeout);
  void shutdown_session(const std::shared_ptr<Session>& s);

  LinkState link_state() const {
    std::lock_guard<std::mutex> lock(mu_);
    return link_;
  }
  GadgetStatistics statistics() const {
    std::lock_guard<std::mutex> lock(mu_);
    GadgetStatistics st = stats_;
    st.max_packet = mps_;
    return st;
  }
  std::string describe() const {
    std::string d = "usb:" + opt_.ffs_dir;
    if (!gadget_dir_.empty()) d += " (gadget " + gadget_dir_ + (bound_udc_.empty() ? "" : ", UDC " + bound_udc_) + ")";
    return d;
  }
  std::string bound_udc() const { return bound_udc_; }

 private:
  void thread_main();
  void read_ep0_events();
  void handle_setup(const usb_ctrlrequest& r);
  void begin_open_locked();
  void maybe_finish_open();
  void linger_locked();
  void link_down_locked(const std::string& why);
  void on_completions();
  void complete_locked(IoBuf* b, long res);
  void end_session_locked(const std::string& reason);
  void cancel_locked(bool reads, bool writes);
  void pump_reads_locked();
  void halt_endpoints_locked();
  void wake() {
    const std::uint64_t one = 1;
    if (::write(wake_, &one, sizeof one) < 0) {
    }
  }
  Status session_writable_locked(const std::shared_ptr<Session>& s) const;
  void stall(bool in) {
    // FunctionFS stalls a pending control request when ep0 is used in the
    // direction opposite to its data stage.
    char b = 0;
    const ssize_t r = in ? ::read(ep0_, &b, 0) : ::write(ep0_, &b, 0);
    (void)r;
  }

  GadgetOptions opt_;
  std::string gadget_dir_, bound_udc_;
  int ep0_ = -1, in_ = -1, out_ = -1, wake_ = -1;
  LinuxAio aio_;
  std::thread thread_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool listener_shut_ = false;
  LinkState link_ = LinkState::kDown;
  std::uint16_t mps_ = 0;
  std::shared_ptr<Session> current_;
  std::shared_ptr<Session> accept_pending_;
  std::uint32_t next_session_id_ = 1;
  std::vector<std::unique_ptr<IoBuf>> rbufs_, wbufs_, zbufs_;
  std::deque<IoBuf*> rq_;  // reads of the current session, queued or done, in submission order
  int reads_in_flight_ = 0, writes_in_flight_ = 0;
  std::size_t write_bytes_in_flight_ = 0;
  bool open_pending_ = false;
  Clock::time_point open_deadline_;
  Clock::time_point linger_deadline_;
  bool linger_cancelled_ = false;
  GadgetStatistics stats_;
};

Status GadgetEngine::open() {
  const GadgetOptions& o = opt_;
  auto bad = [](const std::string& m) { return Status{StatusCode::kInvalidArgument, m}; };
  if (o.read_buffers < 1 || o.read_buffers > 16) return bad("usb read_buffers = " + std::to_string(o.read_buffers) + " is out of range [1, 16]");
  if (o.write_buffers < 1 || o.write_buffers > 32) return bad("usb write_buffers = " + std::to_string(o.write_buffers) + " is out of range [1, 32]");
  if (o.read_buffer_bytes == 0 || o.read_buffer_bytes % 1024 != 0 || o.read_buffer_bytes > (16u << 20))
    return bad("usb read_buffer_bytes = " + std::to_string(o.read_buffer_bytes) + " must be a multiple of 1024 in (0, 16 MiB]");
  if (o.write_buffer_bytes == 0 || o.write_buffer_bytes % 1024 != 0 || o.write_buffer_bytes > (16u << 20))
    return bad("usb write_buffer_bytes = " + std::to_string(o.write_buffer_bytes) + " must be a multiple of 1024 in (0, 16 MiB]");
  if (o.max_write_in_flight < o.write_buffer_bytes)
    return bad("usb max_write_in_flight = " + std::to_string(o.max_write_in_flight) + " is less than one write buffer");
  if (o.linger.count() < 0) return bad("usb linger must not be negative");

  std::vector<std::uint8_t> descs, strs;
  if (Status s = build_ffs_descriptors(o.descriptors, &descs); !s.is_ok()) return s;
  if (Status s = build_ffs_strings(o.descriptors, &strs); !s.is_ok()) return s;

  const std::string ep0 = o.ffs_dir + "/ep0";
  ep0_ = ::open(ep0.c_str(), O_RDWR | O_CLOEXEC);
  if (ep0_ < 0) {
    const int e = errno;
    if (e == ENOENT)
      return {StatusCode::kNotFound, "no FunctionFS at " + o.ffs_dir + " (" + ep0 + " is missing): run "
                                     "device/usb/depthcue-usb-gadget.sh setup first"};
    return {e == EBUSY ? StatusCode::kFailedPrecondition : StatusCode::kIoError, "open " + ep0 + ": " + errno_text(e)};
  }
  if (::write(ep0_, descs.data(), descs.size()) != static_cast<ssize_t>(descs.size())) {
    const int e = errno;
    return {StatusCode::kFailedPrecondition, "writing the USB descriptors to " + ep0 + ": " + errno_text(e) +
                                                 " (is another process serving this function?)"};
  }
  if (::write(ep0_, strs.data(), strs.size()) != static_cast<ssize_t>(strs.size())) {
    const int e = errno;
    return {StatusCode::kFailedPrecondition, "writing the USB strings to " + ep0 + ": " + errno_text(e)};
  }
  const std::string ep1 = o.ffs_dir + "/ep1", ep2 = o.ffs_dir + "/ep2";
  in_ = ::open(ep1.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (in_ < 0) return {StatusCode::kIoError, "open " + ep1 + " (bulk IN): " + errno_text(errno)};
  out_ = ::open(ep2.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (out_ < 0) return {StatusCode::kIoError, "open " + ep2 + " (bulk OUT): " + errno_text(errno)};
  wake_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_ < 0) return {StatusCode::kIoError, "eventfd: " + errno_text(errno)};

  const unsigned slots = static_cast<unsigned>(o.read_buffers + o.write_buffers + 8);
  if (Status s = aio_.init(slots); !s.is_ok()) return s;
  for (int i = 0; i < o.read_buffers; ++i) rbufs_.push_back(make_buf(o.read_buffer_bytes, false, false));
  for (int i = 0; i < o.write_buffers; ++i) wbufs_.push_back(make_buf(o.write_buffer_bytes, true, false));
  for (int i = 0; i < 8; ++i) zbufs_.push_back(make_buf(0, true, true));
  for (auto* v : {&rbufs_, &wbufs_, &zbufs_})
    for (auto& b : *v)
      if (!b) return {StatusCode::kInternal, "out of memory for the USB buffers"};

  thread_ = std::thread([this] { thread_main(); });

  // Bind the gadget to a UDC: the host sees the device from now on.
  if (o.udc != "none") {
    gadget_dir_ = o.gadget_dir.empty() ? find_gadget_of_functionfs(o.ffs_dir) : o.gadget_dir;
    if (gadget_dir_.empty()) {
      if (o.udc != "auto")
        return {StatusCode::kNotFound, "no configfs gadget holds the FunctionFS mounted at " + o.ffs_dir +
                                           ": cannot bind it to UDC " + o.udc};
      // A gadget not made through configfs (g_ffs) binds by itself.
    } else {
      if (!o.serial.empty()) {
        if (Status s = set_gadget_serial(gadget_dir_, o.serial); !s.is_ok()) return s;
      }
      std::string udc;
      if (Status s = bind_gadget(gadget_dir_, o.udc, &udc); !s.is_ok()) return s;
      bound_udc_ = udc;
    }
  }
  return Status::ok();
}

void GadgetEngine::close() {
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (ep0_ < 0 && !thread_.joinable()) return;
    listener_shut_ = true;
    // Bytes already written (a GOODBYE) get the linger time to reach the host.
    cv_.wait_for(lock, opt_.linger, [&] { return writes_in_flight_ == 0 || link_ != LinkState::kConfigured; });
    end_session_locked("the USB listener was closed");
    accept_pending_.reset();
    stop_ = true;
    cv_.notify_all();
  }
  if (wake_ >= 0) wake();
  if (thread_.joinable()) thread_.join();
  // Reap what is still in flight (cancelled above) before the buffers go.
  const auto until = Clock::now() + milliseconds(2000);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (reads_in_flight_ + writes_in_flight_ == 0) break;
    }
    if (Clock::now() > until) break;
    on_completions();
    std::this_thread::sleep_for(milliseconds(2));
  }
  if (!bound_udc_.empty()) (void)unbind_gadget(gadget_dir_);
  // Closing ep0 detaches the gadget (the host sees an unplug).
  for (int* fd : {&in_, &out_, &ep0_})
    if (*fd >= 0) {
      ::close(*fd);
      *fd = -1;
    }
}

// ---------------------------------------------------------------------------
void GadgetEngine::thread_main() {
  for (;;) {
    pollfd fds[3];
    int n = 0;
    fds[n++] = {wake_, POLLIN, 0};
    fds[n++] = {aio_.event_fd(), POLLIN, 0};
    int timeout = 500;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return;
      if (!open_pending_) fds[n++] = {ep0_, POLLIN, 0};
      const auto now = Clock::now();
      auto until = [&](Clock::time_point t) {
        const auto ms = std::chrono::duration_cast<milliseconds>(t - now).count();
        timeout = std::min<int>(timeout, static_cast<int>(std::max<long long>(ms + 1, 1)));
      };
      if (open_pending_) until(open_deadline_);
      if (current_ && current_->state == Session::State::kClosing) until(linger_deadline_);
    }
    const int r = ::poll(fds, static_cast<nfds_t>(n), timeout);
    if (r < 0 && errno != EINTR) {
      std::this_thread::sleep_for(milliseconds(10));
      continue;
    }
    if (fds[0].revents & POLLIN) {
      std::uint64_t v;
      while (::read(wake_, &v, sizeof v) == static_cast<ssize_t>(sizeof v)) {
      }
    }
    if (fds[1].revents & POLLIN) aio_.clear_event();
    on_completions();  // also after a timeout: cheap, and never misses one
    maybe_finish_open();
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return;
      linger_locked();
    }
    if (n == 3 && (fds[2].revents & (POLLIN | POLLERR | POLLHUP))) read_ep0_events();
  }
}

void GadgetEngine::read_ep0_events() {
  usb_functionfs_event ev[8];
  const ssize_t r = ::read(ep0_, ev, sizeof ev);
  if (r < 0) {
    if (errno != EAGAIN && errno != EINTR) std::this_thread::sleep_for(milliseconds(10));
    return;
  }
  const int n = static_cast<int>(r / static_cast<ssize_t>(sizeof ev[0]));
  for (int i = 0; i < n; ++i) {
    switch (ev[i].type) {
      case FUNCTIONFS_BIND:
        break;
      case FUNCTIONFS_UNBIND: {
        std::lock_guard<std::mutex> lock(mu_);
        link_down_locked("the gadget was unbound from its USB device controller");
        break;
      }
      case FUNCTIONFS_ENABLE: {
        usb_endpoint_descriptor d{};
        const int rc = ::ioctl(in_, FUNCTIONFS_ENDPOINT_DESC, &d);
        std::lock_guard<std::mutex> lock(mu_);
        // The endpoint's packet size at the speed the host chose; 64 divides
        // every bulk size, so a ZLP is never missed when it is unknown.
        mps_ = rc == 0 && d.wMaxPacketSize ? static_cast<std::uint16_t>(d.wMaxPacketSize & 0x7ff) : 64;
        if (link_ != LinkState::kConfigured) ++stats_.link_ups;
        link_ = LinkState::kConfigured;
        cv_.notify_all();
        break;
      }
      case FUNCTIONFS_DISABLE: {
        std::lock_guard<std::mutex> lock(mu_);
        link_down_locked("the host disconnected or deconfigured the device");
        break;
      }
      case FUNCTIONFS_SETUP:
        // An OPEN_SESSION is answered later (after the drain); events after it in
        // this batch still count (FunctionFS cancels the request if one comes).
        handle_setup(ev[i].u.setup);
        break;
      case FUNCTIONFS_SUSPEND:
      case FUNCTIONFS_RESUME:
      default:
        break;
    }
  }
}

void GadgetEngine::handle_setup(const usb_ctrlrequest& r) {
  const bool in = (r.bRequestType & USB_DIR_IN) != 0;
  const bool vendor_interface = (r.bRequestType & USB_TYPE_MASK) == USB_TYPE_VENDOR &&
                                (r.bRequestType & USB_RECIP_MASK) == USB_RECIP_INTERFACE;
  if (vendor_interface && r.bRequest == kRequestOpenSession && in && r.wLength >= kOpenReplyBytes) {
    std::lock_guard<std::mutex> lock(mu_);
    begin_open_locked();
    return;
  }
  if (vendor_interface && r.bRequest == kRequestCloseSession && !in) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (current_ && (current_->id & 0xffffu) == r.wValue && current_->state == Session::State::kOpen) {
        current_->state = Session::State::kHostClosed;
        cancel_locked(true, true);
        cv_.notify_all();
      }
    }
    char b = 0;
    if (::read(ep0_, &b, 0) < 0) {  // the status stage
    }
    return;
  }
  stall(in);
}

void GadgetEngine::begin_open_locked() {
  end_session_locked("replaced by a new session from the USB host");
  cancel_locked(true, true);
  open_pending_ = true;
  open_deadline_ = Clock::now() + kOpenDrainLimit;
}

void GadgetEngine::maybe_finish_open() {
  std::uint8_t reply[kOpenReplyBytes];
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!open_pending_) return;
    if (reads_in_flight_ + writes_in_flight_ > 0) {
      if (Clock::now() < open_deadline_) return;
      // The old session's I/O did not drain: refuse this OPEN (the host retries).
      open_pending_ = false;
      stall(true);
      return;
    }
    open_pending_ = false;
    for (auto& b : rbufs_) b->state = IoBuf::State::kFree;
    rq_.clear();
    // Nothing of an earlier session may reach the new one: flush the FIFOs and
    // clear halts (the host cleared its side before asking).
    ::ioctl(in_, FUNCTIONFS_FIFO_FLUSH);
    ::ioctl(out_, FUNCTIONFS_FIFO_FLUSH);
    ::ioctl(in_, FUNCTIONFS_CLEAR_HALT);
    ::ioctl(out_, FUNCTIONFS_CLEAR_HALT);
    auto s = std::make_shared<Session>();
    s->id = next_session_id_++;
    if (next_session_id_ == 0) next_session_id_ = 1;
    // The session's first bytes on IN: its marker (wire.h), queued before any
    // byte of it, so the host can drop what an earlier session left in the pipe.
    IoBuf* m = nullptr;
    for (auto& w : wbufs_)
      if (!m && w->state == IoBuf::State::kFree) m = w.get();
    if (!m || link_ != LinkState::kConfigured) {
      stall(true);  // cannot start it now: the host asks again
      return;
    }
    encode_session_marker(s->id, m->mem);
    if (aio_.submit(&m->cb, in_, true, m->mem, kSessionMarkerBytes, reinterpret_cast<std::uint64_t>(m)) != 0) {
      stall(true);
      return;
    }
    m->state = IoBuf::State::kQueued;
    m->session = s->id;
    m->length = kSessionMarkerBytes;
    ++writes_in_flight_;
    write_bytes_in_flight_ += kSessionMarkerBytes;
    current_ = s;
    accept_pending_ = listener_shut_ ? nullptr : s;
    linger_cancelled_ = false;
    ++stats_.sessions;
    pump_reads_locked();
    encode_open_reply(OpenReply{kWireVersion, s->id}, reply);
    cv_.notify_all();
  }
  if (::write(ep0_, reply, sizeof reply) != static_cast<ssize_t>(sizeof reply)) {
    // The host gave up on the request (or the link went down): it will ask again.
    std::lock_guard<std::mutex> lock(mu_);
    end_session_locked("the USB host abandoned the session request");
  }
}

void GadgetEngine::linger_locked() {
  if (!current_ || current_->state != Session::State::kClosing) return;
  if (writes_in_flight_ == 0 && reads_in_flight_ == 0) {
    halt_endpoints_locked();
    end_session_locked("the USB session was shut down");
    return;
  }
  if (!linger_cancelled_ && Clock::now() >= linger_deadline_) {
    linger_cancelled_ = true;
    cancel_locked(true, true);
  }
}

void GadgetEngine::halt_endpoints_locked() {
  if (link_ != LinkState::kConfigured) return;
  // FunctionFS halts an endpoint on I/O in the wrong direction; the host's
  // transfers then STALL, its end of the stream.
  char b = 0;
  if (::read(in_, &b, 1) < 0) {
  }
  if (::write(out_, &b, 1) < 0) {
  }
}

void GadgetEngine::link_down_locked(const std::string& why) {
  if (link_ == LinkState::kConfigured) ++stats_.link_downs;
  link_ = LinkState::kDown;
  mps_ = 0;
  end_session_locked("USB link down: " + why);
  cancel_locked(true, true);
  cv_.notify_all();
}

void GadgetEngine::end_session_locked(const std::string& reason) {
  if (!current_) return;
  current_->state = Session::State::kEnded;
  current_->reason = reason;
  if (accept_pending_ == current_) accept_pending_.reset();
  current_.reset();
  cancel_locked(true, true);
  for (IoBuf* b : rq_)
    if (b->state == IoBuf::State::kDone) b->state = IoBuf::State::kFree;
  rq_.clear();
  cv_.notify_all();
}

void GadgetEngine::cancel_locked(bool reads, bool writes) {
  if (reads)
    for (auto& b : rbufs_)
      if (b->state == IoBuf::State::kQueued) (void)aio_.cancel(&b->cb);
  if (writes) {
    for (auto* v : {&wbufs_, &zbufs_})
      for (auto& b : *v)
        if (b->state == IoBuf::State::kQueued) (void)aio_.cancel(&b->cb);
  }
}

void GadgetEngine::on_completions() {
  io_event ev[32];
  for (;;) {
    const int n = aio_.reap(ev, 32);
    if (n <= 0) return;
    std::lock_guard<std::mutex> lock(mu_);
    for (int i = 0; i < n; ++i) complete_locked(reinterpret_cast<IoBuf*>(ev[i].data), static_cast<long>(ev[i].res));
    pump_reads_locked();
    cv_.notify_all();
  }
}

void GadgetEngine::complete_locked(IoBuf* b, long res) {
  const bool mine = current_ && current_->id == b->session;
  const bool live = mine && current_->state != Session::State::kEnded;
  if (b->write) {
    --writes_in_flight_;
    write_bytes_in_flight_ -= b->length;
    b->state = IoBuf::State::kFree;
    if (res >= 0 && static_cast<std::size_t>(res) == b->length) {
      stats_.bytes_in += static_cast<std::uint64_t>(res);
      if (b->zlp) ++stats_.zero_length_packets;
    } else if (live && current_->state == Session::State::kOpen && res != -ECONNRESET) {
      // -EAGAIN: FunctionFS found the endpoint disabled when the I/O was
      // submitted (O_NONBLOCK), i.e. the link is going down as well.
      end_session_locked(res == -ESHUTDOWN || res == -EAGAIN ? kEndpointDown
                         : res < 0        ? "USB write failed: " + errno_text(static_cast<int>(-res))
                                          : "USB write short: " + std::to_string(res) + " of " + std::to_string(b->length));
    }
    return;
  }
  --reads_in_flight_;
  if (res >= 0 && live) {
    b->length = static_cast<std::size_t>(res);
    b->offset = 0;
    b->state = IoBuf::State::kDone;  // a zero-length packet: recycled by pump_reads_locked
    stats_.bytes_out += static_cast<std::uint64_t>(res);
    return;
  }
  b->state = IoBuf::State::kFree;
  rq_.erase(std::remove(rq_.begin(), rq_.end(), b), rq_.end());
  if (live && current_->state == Session::State::kOpen && res != -ECONNRESET)
    end_session_locked(res == -ESHUTDOWN || res == -EAGAIN ? kEndpointDown
                                                           : "USB read failed: " + errno_text(static_cast<int>(-res)));
}

void GadgetEngine::pump_reads_locked() {
  while (!rq_.empty() && rq_.front()->state == IoBuf::State::kDone && rq_.front()->offset >= rq_.front()->length) {
    rq_.front()->state = IoBuf::State::kFree;
    rq_.pop_front();
  }
  if (!current_ || current_->state != Session::State::kOpen || link_ != LinkState::kConfigured) return;
  for (auto& b : rbufs_) {
    if (b->state != IoBuf::State::kFree) continue;
    const int rc = aio_.submit(&b->cb, out_, false, b->mem, b->capacity, reinterpret_cast<std::uint64_t>(b.get()));
    if (rc != 0) return;  // the endpoint is going down (EAGAIN): the link event follows
    b->state = IoBuf::State::kQueued;
    b->session = current_->id;
    b->length = b->offset = 0;
    ++reads_in_flight_;
    rq_.push_back(b.get());
  }
}

// ---------------------------------------------------------------------------
std::shared_ptr<Session> GadgetEngine::accept(milliseconds timeout, Status* status) {
  std::unique_lock<std::mutex> lock(mu_);
  const bool got = cv_.wait_for(lock, timeout, [&] { return listener_shut_ || accept_pending_ != nullptr; });
  if (listener_shut_) {
    *status = {StatusCode::kAborted, "the USB listener at " + opt_.ffs_dir + " was shut down"};
    return nullptr;
  }
  if (!got) {
    *status = {StatusCode::kTimeout, "no USB host opened a session within " + std::to_string(timeout.count()) + " ms"};
    return nullptr;
  }
  std::shared_ptr<Session> s = std::move(accept_pending_);
  accept_pending_.reset();
  *status = Status::ok();
  return s;
}

void GadgetEngine::shutdown_listener() {
  std::lock_guard<std::mutex> lock(mu_);
  listener_shut_ = true;
  accept_pending_.reset();
  cv_.notify_all();
}

Status GadgetEngine::read_some(const std::shared_ptr<Session>& s, void* buf, std::size_t size, milliseconds timeout,
                               std::size_t* got) {
  *got = 0;
  const auto deadline = Clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    if (s->state == Session::State::kEnded) return {StatusCode::kIoError, "USB session " + std::to_string(s->id) + ": " + s->reason};
    if (s->state == Session::State::kClosing) return {StatusCode::kIoError, "USB session " + std::to_string(s->id) + " was shut down"};
    pump_reads_locked();
    if (!rq_.empty() && rq_.front()->state == IoBuf::State::kDone) {
      IoBuf* b = rq_.front();
      const std::size_t n = std::min(size, b->length - b->offset);
      std::memcpy(buf, b->mem + b->offset, n);
      b->offset += n;
      *got = n;
      pump_reads_locked();
      return Status::ok();
    }
    if (s->state == Session::State::kHostClosed && reads_in_flight_ == 0 && rq_.empty()) return Status::ok();  // end of stream
    if (size == 0) return Status::ok();
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && Clock::now() >= deadline) {
      // one last look before giving up
      if (!rq_.empty() && rq_.front()->state == IoBuf::State::kDone && s->state == Session::State::kOpen) continue;
      return {StatusCode::kTimeout, "nothing from the USB host for " + std::to_string(timeout.count()) + " ms"};
    }
  }
}

Status GadgetEngine::session_writable_locked(const std::shared_ptr<Session>& s) const {
  const std::string name = "USB session " + std::to_string(s->id);
  switch (s->state) {
    case Session::State::kOpen: return Status::ok();
    case Session::State::kHostClosed: return {StatusCode::kIoError, name + ": the host closed it"};
    case Session::State::kClosing: return {StatusCode::kIoError, name + " was shut down"};
    case Session::State::kEnded: return {StatusCode::kIoError, name + ": " + s->reason};
  }
  return {StatusCode::kIoError, name + " is not open"};
}

Status GadgetEngine::write_all(const std::shared_ptr<Session>& s, const protocol::ConstBuffer* buffers, int count,
                               milliseconds timeout) {
  int bi = 0;
  std::size_t boff = 0;
  auto skip_empty = [&] {
    while (bi < count && boff >= buffers[bi].size) {
      ++bi;
      boff = 0;
    }
  };
  skip_empty();
  if (bi >= count) return Status::ok();
  std::unique_lock<std::mutex> lock(mu_);
  auto deadline = Clock::now() + timeout;
  std::size_t last_length = 0;
  auto wait_for = [&](auto ready) -> Status {
    while (!ready()) {
      if (Status st = session_writable_locked(s); !st.is_ok()) return st;
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && !ready()) {
        if (Status st = session_writable_locked(s); !st.is_ok()) return st;
        return {StatusCode::kTimeout, "the USB host accepted no data for " + std::to_string(timeout.count()) + " ms"};
      }
    }
    return session_writable_locked(s);
  };
  auto free_of = [](std::vector<std::unique_ptr<IoBuf>>& v) -> IoBuf* {
    for (auto& b : v)
      if (b->state == IoBuf::State::kFree) return b.get();
    return nullptr;
  };
  while (bi < count) {
    IoBuf* b = nullptr;
    Status st = wait_for([&] {
      if (s->state != Session::State::kOpen) return true;
      if (writes_in_flight_ > 0 && write_bytes_in_flight_ + opt_.write_buffer_bytes > opt_.max_write_in_flight) return false;
      b = free_of(wbufs_);
      return b != nullptr;
    });
    if (!st.is_ok()) return st;
    b->state = IoBuf::State::kFilling;
    lock.unlock();
    std::size_t len = 0;
    while (bi < count && len < b->capacity) {
      const std::size_t n = std::min(b->capacity - len, buffers[bi].size - boff);
      std::memcpy(b->mem + len, static_cast<const std::uint8_t*>(buffers[bi].data) + boff, n);
      len += n;
      boff += n;
      skip_empty();
    }
    lock.lock();
    if (Status w = session_writable_locked(s); !w.is_ok()) {
      b->state = IoBuf::State::kFree;
      return w;
    }
    const int rc = aio_.submit(&b->cb, in_, true, b->mem, len, reinterpret_cast<std::uint64_t>(b));
    if (rc != 0) {
      b->state = IoBuf::State::kFree;
      end_session_locked("USB write could not be queued: " + errno_text(-rc));
      return {StatusCode::kIoError, "USB session " + std::to_string(s->id) + ": " + s->reason};
    }
    b->state = IoBuf::State::kQueued;
    b->session = s->id;
    b->length = len;
    ++writes_in_flight_;
    write_bytes_in_flight_ += len;
    last_length = len;
    deadline = Clock::now() + timeout;  // progress: the timeout restarts
  }
  // A transfer that ends on a packet boundary needs a zero-length packet, or the
  // host's read waits for more (docs/USB.md, "Zero-length packets").
  const std::size_t mps = mps_ ? mps_ : 64;
  if (last_length % mps == 0) {
    IoBuf* z = nullptr;
    Status st = wait_for([&] {
      if (s->state != Session::State::kOpen) return true;
      z = free_of(zbufs_);
      return z != nullptr;
    });
    if (!st.is_ok()) return st;
    const int rc = aio_.submit(&z->cb, in_, true, z->mem, 0, reinterpret_cast<std::uint64_t>(z));
    if (rc != 0) {
      end_session_locked("USB zero-length packet could not be queued: " + errno_text(-rc));
      return {StatusCode::kIoError, "USB session " + std::to_string(s->id) + ": " + s->reason};
    }
    z->state = IoBuf::State::kQueued;
    z->session = s->id;
    z->length = 0;
    ++writes_in_flight_;
  }
  return Status::ok();
}

bool GadgetEngine::wait_writable(const std::shared_ptr<Session>& s, milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] {
    return s->state != Session::State::kOpen || write_bytes_in_flight_ < opt_.writable_below;
  });
}

void GadgetEngine::shutdown_session(const std::shared_ptr<Session>& s) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (current_ != s) return;
    if (s->state == Session::State::kHostClosed) {
      end_session_locked("the USB session was closed by the host");
      return;
    }
    if (s->state != Session::State::kOpen) return;
    s->state = Session::State::kClosing;
    linger_deadline_ = Clock::now() + opt_.linger;
    linger_cancelled_ = false;
    cancel_locked(true, false);
    cv_.notify_all();
  }
  wake();
}

// ---------------------------------------------------------------------------
namespace {

class GadgetStream final : public protocol::ByteStream {
 public:
  GadgetStream(std::shared_ptr<GadgetEngine> engine, std::shared_ptr<Session> session, std::string where)
      : engine_(std::move(engine)), session_(std::move(session)),
        peer_("usb session " + std::to_string(session_->id) + (where.empty() ? "" : " (" + where + ")")) {}
  ~GadgetStream() override { engine_->shutdown_session(session_); }
  Status read_some(void* buf, std::size_t size, milliseconds timeout, std::size_t* got) override {
    return engine_->read_some(session_, buf, size, timeout, got);
  }
  Status write_all(const protocol::ConstBuffer* buffers, int count, milliseconds timeout) override {
    return engine_->write_all(session_, buffers, count, timeout);
  }
  bool wait_writable(milliseconds timeout) override { return engine_->wait_writable(session_, timeout); }
  void shutdown() override { engine_->shutdown_session(session_); }
  std::string peer() const override { return peer_; }

 private:
  std::shared_ptr<GadgetEngine> engine_;
  std::shared_ptr<Session> session_;
  std::string peer_;
};

}  // namespace

std::unique_ptr<GadgetListener> GadgetListener::open(const GadgetOptions& options, Status* status) {
  auto engine = std::make_shared<GadgetEngine>(options);
  Status s = engine->open();
  if (!s.is_ok()) {
    engine->close();
    *status = s;
    return nullptr;
  }
  *status = Status::ok();
  return std::unique_ptr<GadgetListener>(new GadgetListener(std::move(engine)));
}

GadgetListener::~GadgetListener() { engine_->close(); }

std::unique_ptr<protocol::ByteStream> GadgetListener::accept(milliseconds timeout, Status* status) {
  auto s = engine_->accept(timeout, status);
  if (!s) return nullptr;
  // Short, for the service's log lines and statistics: "usb session 3 (UDC dummy_udc.0)".
  const std::string udc = engine_->bound_udc();
  return std::make_unique<GadgetStream>(engine_, std::move(s), udc.empty() ? std::string() : "UDC " + udc);
}

void GadgetListener::shutdown() { engine_->shutdown_listener(); }
LinkState GadgetListener::link_state() const { return engine_->link_state(); }
GadgetStatistics GadgetListener::statistics() const { return engine_->statistics(); }
std::string GadgetListener::describe() const { return engine_->describe(); }
std::string GadgetListener::bound_udc() const { return engine_->bound_udc(); }

}  // namespace depthcue::usb
