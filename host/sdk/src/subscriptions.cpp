// DeviceImpl's subscriptions (device_impl.h) and the Subscription handle.
#include "device_impl.h"

namespace depthcue::host {

std::shared_ptr<SubscriptionState> DeviceImpl::add_subscription(const protocol::SubscribeOptions& o, int depth,
                                                                FrameCallback cb, Status* status, bool snapshot) {
  protocol::SubscribeOptions opts = o;
  std::string field;
  *status = protocol::normalise(&opts, &field);
  if (!status->is_ok()) return nullptr;
  std::shared_ptr<SubscriptionState> s;
  {
    std::lock_guard<std::mutex> lock(mu_);
    s = std::make_shared<SubscriptionState>(next_client_sub_++, opts, depth);
    s->callback = std::move(cb);
    if (!snapshot)  // one frame: nothing to watch
      s->watch = std::make_unique<PictureWatch>(watch_opts_, s->client_id, opts.stream, opts.max_rate_fps,
                                                steady_now_ns());
    subs_.push_back(s);
  }
  v1::Request req;
  if (snapshot) {
    req.mutable_snapshot()->set_stream(protocol::to_proto(opts.stream));
    req.mutable_snapshot()->set_codec(protocol::to_proto(opts.codec));
    req.mutable_snapshot()->set_jpeg_quality(static_cast<std::uint32_t>(opts.jpeg_quality));
  } else {
    protocol::to_proto(opts, req.mutable_subscribe());
  }
  // The id is set in the io thread as the response arrives, before any frame of it
  // (the device sends the response first), and before a disconnect could restore it.
  auto promise = std::make_shared<std::promise<v1::Response>>();
  auto future = promise->get_future();
  std::weak_ptr<SubscriptionState> ws = s;
  const auto deadline = Clock::now() + opt_.request_timeout;
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, deadline, [&] { return stop_ || state_ != ConnectionState::kReconnecting; });
  }
  Status sent = send_request(req, [promise, ws, snapshot](const v1::Response& r) {
    if (auto st = ws.lock(); st && r.result().code() == v1::RESULT_CODE_OK) {
      // A snapshot is one frame: it is not restored after a reconnect.
      st->server_id.store(snapshot ? r.snapshot().subscription_id() : r.subscribe().subscription_id());
      st->active.store(!snapshot);
    }
    promise->set_value(r);
  }, nullptr);
  v1::Response resp;
  if (sent.is_ok() && future.wait_until(deadline) == std::future_status::ready) {
    resp = future.get();
    *status = protocol::to_status(protocol::from_proto(resp.result()));
  } else {
    *status = sent.is_ok() ? Status(StatusCode::kTimeout, "no response to subscribe from " + uri_) : sent;
  }
  if (!status->is_ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    subs_.erase(std::remove(subs_.begin(), subs_.end(), s), subs_.end());
    return nullptr;
  }
  if (s->callback) {
    SubscriptionState* raw = s.get();
    s->delivery = std::thread([raw] {
      Frame f;
      for (;;) {
        if (!raw->queue.pop(&f, std::chrono::seconds(1))) {
          if (raw->queue.closed()) return;
          continue;
        }
        raw->callback(f);
      }
    });
  }
  return s;
}

void DeviceImpl::cancel_subscription(const std::shared_ptr<SubscriptionState>& s) {
  {
    std::lock_guard<std::mutex> lock(s->once_mu);
    if (s->cancelled) return;
    s->cancelled = true;
  }
  const std::uint32_t server = s->server_id.exchange(0);
  s->active.store(false);
  bool connected = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    subs_.erase(std::remove(subs_.begin(), subs_.end(), s), subs_.end());
    connected = state_ == ConnectionState::kConnected && !stop_;
  }
  if (server != 0 && connected && !s->ended.load()) {
    v1::Request req;
    req.mutable_unsubscribe()->set_subscription_id(server);
    (void)send_request(req, [](const v1::Response&) {}, nullptr);  // no need to wait
  }
  s->ended.store(true);
  // Ended now: what arrived and was not taken is dropped, in the same step as the
  // close, so neither next() nor the callback thread gets a frame after the cancel
  // (a subscription the device ends, max_frames delivered, keeps its last frames
  // for next() until it is cancelled).
  s->queue.close_and_clear();
  if (s->delivery.joinable() && s->delivery.get_id() != std::this_thread::get_id()) s->delivery.join();
}

// ===========================================================================
// Subscription

Subscription::Subscription(std::shared_ptr<DeviceImpl> device, std::shared_ptr<SubscriptionState> state)
    : device_(std::move(device)), state_(std::move(state)) {}

Subscription::~Subscription() { cancel(); }

bool Subscription::next(Frame* out, milliseconds timeout) { return state_->queue.pop(out, timeout); }
const protocol::SubscribeOptions& Subscription::options() const { return state_->options; }
bool Subscription::ended() const { return state_->ended.load(); }
std::uint64_t Subscription::dropped_on_host() const { return state_->queue.dropped(); }
std::uint64_t Subscription::received() const { return state_->received.load(); }
std::uint32_t Subscription::id() const { return state_->client_id; }
bool Subscription::frozen() const {
  std::lock_guard<std::mutex> lock(state_->watch_mu);
  return state_->watch && state_->watch->frozen();
}
bool Subscription::late() const {
  std::lock_guard<std::mutex> lock(state_->watch_mu);
  return state_->watch && state_->watch->late();
}
bool Subscription::stalled() const {
  std::lock_guard<std::mutex> lock(state_->watch_mu);
  return state_->watch && state_->watch->stalled();
}
void Subscription::cancel() { device_->cancel_subscription(state_); }

}  // namespace depthcue::host
