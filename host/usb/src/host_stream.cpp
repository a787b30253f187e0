#include "depthcue/usb/host_stream.h"

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <tuple>
#include <vector>

#include "usb_context.h"
#include "depthcue/usb/wire.h"

namespace depthcue::usb {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

unsigned int ms_left(Clock::time_point deadline, milliseconds cap) {
  const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
  const auto t = std::max(milliseconds(1), std::min(left, cap));
  return static_cast<unsigned int>(t.count());
}

}  // namespace

struct Xfer {
  enum class State { kIdle, kQueued, kDone };
  libusb_transfer* t = nullptr;
  std::vector<unsigned char> buf;
  std::size_t length = 0;  ///< IN: bytes received; OUT: bytes queued
  std::size_t offset = 0;  ///< IN: bytes consumed
  State state = State::kIdle;
  bool terminal = false;   ///< IN: the stream ends after this transfer's bytes
  UsbHostStreamImpl* owner = nullptr;
};

class UsbHostStreamImpl {
 public:
  enum class End { kNone, kEof, kError };

  ~UsbHostStreamImpl() { close(); }

  Status read_some(void* buf, std::size_t size, milliseconds timeout, std::size_t* got);
  Status write_all(const protocol::ConstBuffer* buffers, int count, milliseconds timeout);
  bool wait_writable(milliseconds timeout);
  void shutdown();
  void close();
  void pump_locked();
  Status submit_out_locked(Xfer* x, std::size_t len);
  void end_locked(End e, const std::string& why) {
    if (end_ != End::kNone) return;
    end_ = e;
    end_reason_ = why;
  }
  /// After a bus error: if the device is gone (within a moment: the hub reports
  /// it a little after the failed transfer), say it was unplugged.
  void refine_end_reason(std::unique_lock<std::mutex>& lock) {
    if (!check_presence_) return;
    check_presence_ = false;
    lock.unlock();
    bool gone = false;
    for (int i = 0; i < 25 && !gone; ++i) {
      int cfg = 0;
      gone = libusb_get_configuration(h_, &cfg) == LIBUSB_ERROR_NO_DEVICE;
      if (!gone) std::this_thread::sleep_for(milliseconds(20));
    }
    lock.lock();
    if (gone) end_reason_ = "the USB device was unplugged";
  }
  Status write_error_locked() const {
    if (shut_) return {StatusCode::kIoError, "the USB stream to " + name_ + " was shut down"};
    if (out_ended_ && end_ == End::kNone) return {StatusCode::kIoError, name_ + ": the device ended the session"};
    return {StatusCode::kIoError, name_ + ": " + end_reason_};
  }
  bool writable_locked() const { return !shut_ && end_ == End::kNone && !out_ended_; }

  static void LIBUSB_CALL on_in(libusb_transfer* t);
  static void LIBUSB_CALL on_out(libusb_transfer* t);

  std::shared_ptr<UsbContext> ctx_;
  libusb_device_handle* h_ = nullptr;
  UsbDeviceInfo info_;
  UsbHostOptions opt_;
  std::uint32_t session_ = 0;
  std::uint16_t mps_out_ = 512;
  std::string name_;  // the device's uri, for messages
  std::string peer_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Xfer>> ins_, outs_;
  std::unique_ptr<Xfer> zlp_;
  std::deque<Xfer*> rq_;  // IN transfers queued or done, in submission order
  int in_flight_in_ = 0, in_flight_out_ = 0;
  std::size_t out_bytes_in_flight_ = 0;
  End end_ = End::kNone;
  std::string end_reason_;
  bool out_ended_ = false;  // the OUT endpoint stalled: the device ended the session
  bool shut_ = false;
  bool closed_ = false;
  bool zero_flag_ok_ = true;
  bool check_presence_ = false;
  UsbHostStatistics stats_;
};

void LIBUSB_CALL UsbHostStreamImpl::on_in(libusb_transfer* t) {
  Xfer* x = static_cast<Xfer*>(t->user_data);
  UsbHostStreamImpl* self = x->owner;
  std::lock_guard<std::mutex> lock(self->mu_);
  --self->in_flight_in_;
  switch (t->status) {
    case LIBUSB_TRANSFER_COMPLETED:
      x->length = static_cast<std::size_t>(t->actual_length);
      x->offset = 0;
      x->state = Xfer::State::kDone;
      self->stats_.bytes_in += x->length;
      ++self->stats_.in_transfers;
      if (x->length == 0) ++self->stats_.zero_length_in;
      break;
    case LIBUSB_TRANSFER_CANCELLED:
      x->state = Xfer::State::kIdle;
      self->rq_.erase(std::remove(self->rq_.begin(), self->rq_.end(), x), self->rq_.end());
      break;
    default: {
      // A STALL is the device's end of the session (wire.h); anything else ends it too.
      x->length = static_cast<std::size_t>(std::max(0, t->actual_length));
      x->offset = 0;
      x->state = Xfer::State::kDone;
      x->terminal = true;
      self->stats_.bytes_in += x->length;
      if (t->status == LIBUSB_TRANSFER_STALL)
        self->end_locked(End::kEof, "the device ended the session");
      else if (t->status == LIBUSB_TRANSFER_NO_DEVICE)
        self->end_locked(End::kError, "the USB device was unplugged");
      else {
        self->end_locked(End::kError, std::string("USB IN transfer failed: ") +
                                          libusb_error_name(t->status == LIBUSB_TRANSFER_OVERFLOW ? LIBUSB_ERROR_OVERFLOW
                                                                                                 : LIBUSB_ERROR_IO));
        self->check_presence_ = true;  // an unplug often shows first as a bus error
      }
      break;
    }
  }
  self->pump_locked();
  self->cv_.notify_all();
}

void LIBUSB_CALL UsbHostStreamImpl::on_out(libusb_transfer* t) {
  Xfer* x = static_cast<Xfer*>(t->user_data);
  UsbHostStreamImpl* self = x->owner;
  std::lock_guard<std::mutex> lock(self->mu_);
  --self->in_flight_out_;
  self->out_bytes_in_flight_ -= x->length;
  x->state = Xfer::State::kIdle;
  switch (t->status) {
    case LIBUSB_TRANSFER_COMPLETED:
      self->stats_.bytes_out += static_cast<std::uint64_t>(t->actual_length);
      ++self->stats_.out_transfers;
      break;
    case LIBUSB_TRANSFER_CANCELLED:
      break;
    case LIBUSB_TRANSFER_STALL:
      // The device halted OUT as it ended the session; its IN halt (the reader's
      // end of stream) comes with it.
      self->out_ended_ = true;
      break;
    case LIBUSB_TRANSFER_NO_DEVICE:
      self->end_locked(End::kError, "the USB device was unplugged");
      break;
    default:
      self->end_locked(End::kError, "USB OUT transfer failed");
      self->check_presence_ = true;
      break;
  }
  self->cv_.notify_all();
}

void UsbHostStreamImpl::pump_locked() {
  while (!rq_.empty() && rq_.front()->state == Xfer::State::kDone && !rq_.front()->terminal &&
         rq_.front()->offset >= rq_.front()->length) {
    rq_.front()->state = Xfer::State::kIdle;
    rq_.pop_front();
  }
  if (shut_ || end_ != End::kNone || closed_) return;
  for (auto& x : ins_) {
    if (x->state != Xfer::State::kIdle) continue;
    libusb_fill_bulk_transfer(x->t, h_, info_.endpoint_in, x->buf.data(), static_cast<int>(x->buf.size()), on_in,
                              x.get(), 0);
    const int r = libusb_submit_transfer(x->t);
    if (r != 0) {
      end_locked(End::kError, r == LIBUSB_ERROR_NO_DEVICE ? "the USB device was unplugged"
                                                          : "USB IN transfer could not be queued: " + libusb_text(r));
      cv_.notify_all();
      return;
    }
    x->state = Xfer::State::kQueued;
    x->terminal = false;
    x->length = x->offset = 0;
    ++in_flight_in_;
    rq_.push_back(x.get());
  }
}

Status UsbHostStreamImpl::read_some(void* buf, std::size_t size, milliseconds timeout, std::size_t* got) {
  *got = 0;
  const auto deadline = Clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    if (shut_) return {StatusCode::kIoError, "the USB stream to " + name_ + " was shut down"};
    pump_locked();
    Xfer* x = rq_.empty() ? nullptr : rq_.front();
    if (x && x->state == Xfer::State::kDone) {
      if (x->offset < x->length) {
        const std::size_t n = std::min(size, x->length - x->offset);
        std::memcpy(buf, x->buf.data() + x->offset, n);
        x->offset += n;
        *got = n;
        pump_locked();
        return Status::ok();
      }
      if (x->terminal) {
        if (end_ == End::kEof) return Status::ok();  // orderly end of stream
        refine_end_reason(lock);
        return {StatusCode::kIoError, name_ + ": " + end_reason_};
      }
    }
    if (!x && end_ != End::kNone) {
      if (end_ == End::kEof) return Status::ok();
      refine_end_reason(lock);
      return {StatusCode::kIoError, name_ + ": " + end_reason_};
    }
    if (size == 0) return Status::ok();
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && Clock::now() >= deadline) {
      Xfer* y = rq_.empty() ? nullptr : rq_.front();
      if (y && y->state == Xfer::State::kDone) continue;
      return {StatusCode::kTimeout, "nothing from " + name_ + " for " + std::to_string(timeout.count()) + " ms"};
    }
  }
}

Status UsbHostStreamImpl::submit_out_locked(Xfer* x, std::size_t len) {
  libusb_fill_bulk_transfer(x->t, h_, info_.endpoint_out, len ? x->buf.data() : nullptr, static_cast<int>(len), on_out,
                            x, 0);
  x->t->flags = zero_flag_ok_ ? LIBUSB_TRANSFER_ADD_ZERO_PACKET : 0;
  int r = libusb_submit_transfer(x->t);
  if (r == LIBUSB_ERROR_NOT_SUPPORTED && zero_flag_ok_) {
    // This kernel cannot add the zero-length packet itself: send them explicitly.
    zero_flag_ok_ = false;
    x->t->flags = 0;
    r = libusb_submit_transfer(x->t);
  }
  if (r != 0) {
    end_locked(End::kError, r == LIBUSB_ERROR_NO_DEVICE ? "the USB device was unplugged"
                                                        : "USB OUT transfer could not be queued: " + libusb_text(r));
    cv_.notify_all();
    return {StatusCode::kIoError, name_ + ": " + end_reason_};
  }
  x->state = Xfer::State::kQueued;
  x->length = len;
  ++in_flight_out_;
  out_bytes_in_flight_ += len;
  return Status::ok();
}

Status UsbHostStreamImpl::write_all(const protocol::ConstBuffer* buffers, int count, milliseconds timeout) {
  int bi = 0;
  std::size_t boff = 0;
  auto skip_empty = [&] {
    while (bi < count && boff >= buffers[bi].size) {
      ++bi;
      boff = 0;
    }
  };
  skip_empty();
  std::unique_lock<std::mutex> lock(mu_);
  if (!writable_locked()) {
    refine_end_reason(lock);
    return write_error_locked();
  }
  if (bi >= count) return Status::ok();
  auto deadline = Clock::now() + timeout;
  std::size_t last_len = 0;
  auto wait_for = [&](auto ready) -> Status {
    while (!ready()) {
      if (!writable_locked()) return write_error_locked();
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && !ready()) {
        if (!writable_locked()) return write_error_locked();
        return {StatusCode::kTimeout, name_ + " accepted no data for " + std::to_string(timeout.count()) + " ms"};
      }
    }
    return writable_locked() ? Status::ok() : write_error_locked();
  };
  while (bi < count) {
    Xfer* x = nullptr;
    Status st = wait_for([&] {
      if (!writable_locked()) return true;
      for (auto& o : outs_)
        if (o->state == Xfer::State::kIdle) {
          x = o.get();
          return true;
        }
      return false;
    });
    if (!st.is_ok()) return st;
    x->state = Xfer::State::kQueued;  // ours while we fill it
    lock.unlock();
    std::size_t len = 0;
    while (bi < count && len < x->buf.size()) {
      const std::size_t n = std::min(x->buf.size() - len, buffers[bi].size - boff);
      std::memcpy(x->buf.data() + len, static_cast<const std::uint8_t*>(buffers[bi].data) + boff, n);
      len += n;
      boff += n;
      skip_empty();
    }
    lock.lock();
    if (!writable_locked()) {
      x->state = Xfer::State::kIdle;
      return write_error_locked();
    }
    if (Status s = submit_out_locked(x, len); !s.is_ok()) {
      x->state = Xfer::State::kIdle;
      return s;
    }
    last_len = len;
    deadline = Clock::now() + timeout;
  }
  if (!zero_flag_ok_ && last_len % mps_out_ == 0) {
    Status st = wait_for([&] { return !writable_locked() || zlp_->state == Xfer::State::kIdle; });
    if (!st.is_ok()) return st;
    if (Status s = submit_out_locked(zlp_.get(), 0); !s.is_ok()) return s;
  }
  return Status::ok();
}

bool UsbHostStreamImpl::wait_writable(milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return !writable_locked() || out_bytes_in_flight_ < opt_.writable_below; });
}

void UsbHostStreamImpl::shutdown() {
  std::lock_guard<std::mutex> lock(mu_);
  if (shut_) return;
  shut_ = true;
  for (auto& x : ins_)
    if (x->state == Xfer::State::kQueued) libusb_cancel_transfer(x->t);
  cv_.notify_all();
}

void UsbHostStreamImpl::close() {
  if (!h_) return;
  shutdown();
  bool tell_device = false;
  {
    std::unique_lock<std::mutex> lock(mu_);
    // Queued writes (a GOODBYE) get the linger time to reach the device.
    cv_.wait_for(lock, opt_.linger, [&] { return in_flight_out_ == 0 || end_ == End::kError; });
    tell_device = end_ == End::kNone && !out_ended_;
  }
  if (tell_device)
    (void)libusb_control_transfer(h_, kRequestTypeVendorInterfaceOut, kRequestCloseSession,
                                  static_cast<std::uint16_t>(session_ & 0xffffu),
                                  static_cast<std::uint16_t>(info_.interface_number), nullptr, 0, 200);
  bool drained = false;
  {
    std::unique_lock<std::mutex> lock(mu_);
    closed_ = true;
    for (auto* v : {&ins_, &outs_})
      for (auto& x : *v)
        if (x->state == Xfer::State::kQueued && x->t) libusb_cancel_transfer(x->t);
    if (zlp_ && zlp_->state == Xfer::State::kQueued) libusb_cancel_transfer(zlp_->t);
    drained = cv_.wait_for(lock, milliseconds(5000), [&] { return in_flight_in_ + in_flight_out_ == 0; });
  }
  if (!drained) {
    // libusb never completed a cancelled transfer: freeing it would be a
    // use-after-free, so the handle and its transfers are left behind.
    std::fprintf(stderr, "depthcue usb: %s: transfers did not complete after cancel; leaking the handle\n",
                 name_.c_str());
    h_ = nullptr;
    return;
  }
  for (auto* v : {&ins_, &outs_})
    for (auto& x : *v) {
      libusb_free_transfer(x->t);
      x->t = nullptr;
    }
  if (zlp_) {
    libusb_free_transfer(zlp_->t);
    zlp_->t = nullptr;
  }
  libusb_release_interface(h_, info_.interface_number);
  libusb_close(h_);
  h_ = nullptr;
}

// ---------------------------------------------------------------------------
namespace {

Status check_options(const UsbHostOptions& o) {
  auto bad = [](const std::string& m) { return Status{StatusCode::kInvalidArgument, m}; };
  if (o.in_transfers < 1 || o.in_transfers > 32) return bad("usb in_transfers = " + std::to_string(o.in_transfers) + " is out of range [1, 32]");
  if (o.out_transfers < 1 || o.out_transfers > 32) return bad("usb out_transfers = " + std::to_string(o.out_transfers) + " is out of range [1, 32]");
  for (auto [v, n] : {std::pair{o.in_transfer_bytes, "in_transfer_bytes"}, std::pair{o.out_transfer_bytes, "out_transfer_bytes"}})
    if (v == 0 || v % 1024 != 0 || v > (4u << 20))
      return bad(std::string("usb ") + n + " = " + std::to_string(v) + " must be a multiple of 1024 in (0, 4 MiB]");
  return Status::ok();
}

std::string list_text(const std::vector<UsbDeviceInfo>& all) {
  if (all.empty()) return "no depthcue USB device is attached";
  std::string t = "attached depthcue devices: ";
  for (std::size_t i = 0; i < all.size(); ++i) t += (i ? "; " : "") + all[i].describe();
  return t;
}

}  // namespace

std::unique_ptr<UsbHostStream> UsbHostStream::connect(const UsbAddress& address, milliseconds timeout, Status* status,
                                                      const UsbHostOptions& options) {
  if (Status s = check_options(options); !s.is_ok()) {
    *status = s;
    return nullptr;
  }
  const auto deadline = Clock::now() + timeout;
  const std::string uri = address.uri();
  Status s;
  auto ctx = UsbContext::get(&s);
  if (!ctx) {
    *status = {s.code(), uri + ": " + s.message()};
    return nullptr;
  }

  // Find it: depthcue interface first, then the address.
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx->ctx(), &list);
  if (n < 0) {
    *status = {StatusCode::kInternal, uri + ": libusb_get_device_list: " + libusb_text(static_cast<int>(n))};
    return nullptr;
  }
  std::vector<std::pair<UsbDeviceInfo, libusb_device*>> found;
  std::vector<UsbDeviceInfo> all;
  for (ssize_t i = 0; i < n; ++i) {
    UsbDeviceInfo info;
    if (!describe_depthcue_device(list[i], &info)) continue;
    read_device_strings(list[i], &info);
    all.push_back(info);
    if (info.matches(address)) found.emplace_back(info, libusb_ref_device(list[i]));
  }
  libusb_free_device_list(list, 1);
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return std::tie(a.first.bus, a.first.port_path) < std::tie(b.first.bus, b.first.port_path);
  });
  if (found.empty()) {
    *status = {StatusCode::kNotFound, "no depthcue USB device matches " + uri + " (" + list_text(all) + ")"};
    return nullptr;
  }
  UsbDeviceInfo info = found.front().first;
  libusb_device* dev = found.front().second;
  for (std::size_t i = 1; i < found.size(); ++i) libusb_unref_device(found[i].second);

  libusb_device_handle* h = nullptr;
  int r = libusb_open(dev, &h);
  const std::uint16_t mps_out = static_cast<std::uint16_t>(std::max(libusb_get_max_packet_size(dev, info.endpoint_out), 8));
  libusb_unref_device(dev);
  if (r != 0) {
    *status = {r == LIBUSB_ERROR_NO_DEVICE ? StatusCode::kNotFound : StatusCode::kUnavailable,
               "cannot open " + uri + " (" + info.describe() + "): " + libusb_text(r) +
                   (r == LIBUSB_ERROR_ACCESS ? "; install host/usb/70-depthcue.rules (docs/USB.md)" : "")};
    return nullptr;
  }
  auto fail = [&](StatusCode c, const std::string& m) {
    if (h) libusb_close(h);
    *status = {c, m};
    return nullptr;
  };
  (void)libusb_set_auto_detach_kernel_driver(h, 1);
  const auto busy_until = std::min(deadline, Clock::now() + options.busy_retry);
  for (;;) {
    r = libusb_claim_interface(h, info.interface_number);
    if (r != LIBUSB_ERROR_BUSY || Clock::now() >= busy_until) break;
    std::this_thread::sleep_for(milliseconds(20));
  }
  if (r == LIBUSB_ERROR_BUSY)
    return fail(StatusCode::kUnavailable, uri + " is in use by another host process (its interface " +
                                              std::to_string(info.interface_number) +
                                              " is claimed); a USB device serves one host process at a time");
  if (r != 0)
    return fail(r == LIBUSB_ERROR_NO_DEVICE ? StatusCode::kNotFound : StatusCode::kIoError,
                "claiming interface " + std::to_string(info.interface_number) + " of " + uri + ": " + libusb_text(r));
  // Start from clean pipes: both halts cleared (the device halts them when it
  // ends a session), data toggles reset on both sides.
  for (std::uint8_t ep : {info.endpoint_in, info.endpoint_out}) {
    r = libusb_clear_halt(h, ep);
    if (r == LIBUSB_ERROR_NO_DEVICE) {
      libusb_release_interface(h, info.interface_number);
      return fail(StatusCode::kNotFound, uri + " was unplugged while connecting");
    }
  }
  unsigned char reply[kOpenReplyBytes];
  OpenReply open;
  for (int attempt = 0;; ++attempt) {
    r = libusb_control_transfer(h, kRequestTypeVendorInterfaceIn, kRequestOpenSession, 0,
                                static_cast<std::uint16_t>(info.interface_number), reply, sizeof reply,
                                ms_left(deadline, options.control_timeout));
    if (r == LIBUSB_ERROR_PIPE && attempt < 2 && Clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(100));  // the device was still draining a session
      continue;
    }
    break;
  }
  if (r < 0) {
    libusb_release_interface(h, info.interface_number);
    if (r == LIBUSB_ERROR_TIMEOUT)
      return fail(StatusCode::kTimeout, uri + " did not answer OPEN_SESSION (is depthcued serving the gadget?)");
    if (r == LIBUSB_ERROR_PIPE)
      return fail(StatusCode::kUnavailable, uri + " refused the session (OPEN_SESSION stalled)");
    return fail(r == LIBUSB_ERROR_NO_DEVICE ? StatusCode::kNotFound : StatusCode::kIoError,
                "OPEN_SESSION to " + uri + ": " + libusb_text(r));
  }
  if (Status d = decode_open_reply(reply, static_cast<std::size_t>(r), &open); !d.is_ok()) {
    libusb_release_interface(h, info.interface_number);
    return fail(d.code(), uri + ": " + d.message());
  }

  auto impl = std::make_unique<UsbHostStreamImpl>();
  impl->ctx_ = ctx;
  impl->h_ = h;
  impl->info_ = info;
  impl->opt_ = options;
  impl->session_ = open.session_id;
  impl->mps_out_ = mps_out;
  impl->name_ = info.uri();
  impl->peer_ = info.uri() + " (" + info.port_path + ", session " + std::to_string(open.session_id) + ")";
  impl->stats_.session_id = open.session_id;
  auto make = [&](std::size_t bytes) {
    auto x = std::make_unique<Xfer>();
    x->t = libusb_alloc_transfer(0);
    x->buf.resize(bytes);
    x->owner = impl.get();
    return x;
  };
  for (int i = 0; i < options.in_transfers; ++i) impl->ins_.push_back(make(options.in_transfer_bytes));
  for (int i = 0; i < options.out_transfers; ++i) impl->outs_.push_back(make(options.out_transfer_bytes));
  impl->zlp_ = make(0);
  h = nullptr;  // impl owns the handle now: its destructor releases and closes it
  for (auto* v : {&impl->ins_, &impl->outs_})
    for (auto& x : *v)
      if (!x->t) return fail(StatusCode::kInternal, "libusb_alloc_transfer failed");
  if (!impl->zlp_->t) return fail(StatusCode::kInternal, "libusb_alloc_transfer failed");
  {
    std::lock_guard<std::mutex> lock(impl->mu_);
    impl->pump_locked();
    if (impl->end_ != UsbHostStreamImpl::End::kNone) {
      *status = {StatusCode::kIoError, uri + ": " + impl->end_reason_};
      return nullptr;  // impl's destructor cancels and releases
    }
  }
  // The session starts at its marker (wire.h): drop what comes before it (bytes
  // an earlier session left in the pipe), one byte at a time (at most what the
  // device had in flight, a few hundred KiB).
  {
    std::uint8_t window[kSessionMarkerBytes];
    std::size_t have = 0;
    std::uint64_t dropped = 0;
    for (;;) {
      std::uint8_t b = 0;
      std::size_t got = 0;
      const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
      Status rs = impl->read_some(&b, 1, std::max(left, options.control_timeout), &got);
      if (!rs.is_ok() || got == 0) {
        *status = {rs.code() == StatusCode::kTimeout ? StatusCode::kTimeout : StatusCode::kIoError,
                   uri + ": no session start from the device after OPEN_SESSION (" +
                       (rs.is_ok() ? std::string("end of stream") : rs.message()) + ")"};
        return nullptr;
      }
      if (have == kSessionMarkerBytes) {
        std::memmove(window, window + 1, kSessionMarkerBytes - 1);
        window[kSessionMarkerBytes - 1] = b;
        ++dropped;
      } else {
        window[have++] = b;
      }
      if (have == kSessionMarkerBytes && is_session_marker(window, open.session_id)) break;
    }
    std::lock_guard<std::mutex> lock(impl->mu_);
    impl->stats_.bytes_in -= dropped + kSessionMarkerBytes;  // session bytes only
    impl->stats_.stale_bytes_dropped = dropped;
  }
  *status = Status::ok();
  return std::unique_ptr<UsbHostStream>(new UsbHostStream(std::move(impl)));
}

UsbHostStream::UsbHostStream(std::unique_ptr<UsbHostStreamImpl> impl) : impl_(std::move(impl)) {}
UsbHostStream::~UsbHostStream() = default;

Status UsbHostStream::read_some(void* buf, std::size_t size, milliseconds timeout, std::size_t* got) {
  return impl_->read_some(buf, size, timeout, got);
}
Status UsbHostStream::write_all(const protocol::ConstBuffer* buffers, int count, milliseconds timeout) {
  return impl_->write_all(buffers, count, timeout);
}
bool UsbHostStream::wait_writable(milliseconds timeout) { return impl_->wait_writable(timeout); }
void UsbHostStream::shutdown() { impl_->shutdown(); }
std::string UsbHostStream::peer() const { return impl_->peer_; }
const UsbDeviceInfo& UsbHostStream::device() const { return impl_->info_; }
UsbHostStatistics UsbHostStream::statistics() const {
  std::lock_guard<std::mutex> lock(impl_->mu_);
  return impl_->stats_;
}

}  // namespace depthcue::usb
