#include "depthcue/capture/v4l2/stereo_capture.h"

#include <linux/videodev2.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "depthcue/codec/jpeg.h"
#include "v4l2_node.h"

namespace depthcue::capture::v4l2 {

const char* to_string(TimestampOrigin origin) {
  switch (origin) {
    case TimestampOrigin::kBufferMonotonic: return "buffer (monotonic)";
    case TimestampOrigin::kBufferUnflagged: return "buffer (unflagged)";
    case TimestampOrigin::kDequeue: return "dequeue";
  }
  return "unknown";
}

namespace {

std::int64_t monotonic_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

StereoPairer::Options pairer_options(const V4l2Config& c) {
  Status s = validate(c);
  if (!s.is_ok()) throw Error(s);
  StereoPairer::Options o;
  o.tolerance_ns = static_cast<std::int64_t>(c.pair_tolerance.count()) * 1000;
  o.max_pending = static_cast<std::size_t>(c.max_pending);
  return o;
}

}  // namespace

struct V4l2StereoCapture::Slot {
  V4l2View view;
};

struct V4l2StereoCapture::Decoder {
  codec::JpegDecoder jpeg;
};

V4l2StereoCapture::V4l2StereoCapture(V4l2Config config)
    : config_(std::move(config)), pairer_(pairer_options(config_)) {
  event_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (event_fd_ < 0)
    throw Error(StatusCode::kInternal, std::string("v4l2 capture: eventfd failed: ") + std::strerror(errno));
  if (config_.format == PixelFormat::kMjpeg) decoder_ = std::make_unique<Decoder>();
  const int n = config_.max_pending + 1;
  for (int s = 0; s < 2; ++s) {
    slots_[s].resize(static_cast<std::size_t>(n));
    for (int i = n - 1; i >= 0; --i) free_[s].push_back(i);
  }
  pairs_.reserve(4);
  dropped_.reserve(static_cast<std::size_t>(2 * n + 4));
}

V4l2StereoCapture::~V4l2StereoCapture() {
  close_nodes();
  if (event_fd_ >= 0) ::close(event_fd_);
}

std::vector<V4l2NodeInfo> V4l2StereoCapture::nodes() const {
  std::vector<V4l2NodeInfo> v;
  for (const auto& n : node_)
    if (n) v.push_back(n->info());
  return v;
}

V4l2Statistics V4l2StereoCapture::statistics() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return stats_;
}

void V4l2StereoCapture::update_pairing_stats() {
  const PairingStatistics& p = pairer_.statistics();
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (config_.side_by_side()) return;  // one node: every frame is a pair, counted in drain()
  stats_.pairs = p.pairs;
  stats_.unpaired_left = p.unpaired_left;
  stats_.unpaired_right = p.unpaired_right;
  stats_.out_of_order = p.out_of_order;
  stats_.max_abs_skew_ns = p.max_abs_skew_ns;
}

void V4l2StereoCapture::recycle_dropped() {
  for (const auto& d : dropped_) free_[static_cast<int>(d.side)].push_back(static_cast<int>(d.id));
  dropped_.clear();
}

void V4l2StereoCapture::close_nodes() {
  pairer_.clear(&dropped_);
  recycle_dropped();
  update_pairing_stats();
  node_[0].reset();
  node_[1].reset();
}

Status V4l2StereoCapture::open_nodes() {
  const bool sbs = config_.side_by_side();
  for (int i = 0; i < (sbs ? 1 : 2); ++i) {
    V4l2Node::Request rq;
    rq.path = i == 0 ? config_.left_device : config_.right_device;
    rq.width = sbs ? 2 * config_.width : config_.width;
    rq.height = config_.height;
    rq.format = config_.format;
    rq.fps = config_.fps;
    rq.buffers = config_.buffers;
    Status s;
    node_[i] = V4l2Node::open(rq, &s);
    if (!node_[i]) return s;
  }
  for (auto& n : node_) {
    if (!n) continue;
    Status s = n->stream_on();
    if (!s.is_ok()) return s;
  }
  return Status::ok();
}

Status V4l2StereoCapture::start() {
  if (state_ == State::kStreaming)
    return {StatusCode::kFailedPrecondition, "v4l2 capture " + config_.left_device + " is already streaming"};
  if (state_ == State::kLost)
    return {StatusCode::kFailedPrecondition, "v4l2 capture " + config_.left_device + " was lost: call stop() before start()"};
  std::uint64_t drained;
  while (::read(event_fd_, &drained, sizeof drained) > 0) {
  }
  Status s = open_nodes();
  if (!s.is_ok()) {
    close_nodes();
    return s;
  }
  const auto now = std::chrono::steady_clock::now();
  last_frame_[0] = last_frame_[1] = now;
  have_seq_[0] = have_seq_[1] = false;
  state_ = State::kStreaming;
  if (was_lost_) {
    was_lost_ = false;
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.recoveries;
  }
  return Status::ok();
}

void V4l2StereoCapture::stop() {
  close_nodes();
  state_ = State::kStopped;
}

void V4l2StereoCapture::interrupt() {
  const std::uint64_t one = 1;
  // A full counter (never in practice) still wakes the reader: ignore the result.
  [[maybe_unused]] const ssize_t r = ::write(event_fd_, &one, sizeof one);
}

Status V4l2StereoCapture::lose(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.losses;
    stats_.last_loss = reason;
  }
  close_nodes();
  state_ = State::kLost;
  was_lost_ = true;
  return {StatusCode::kUnavailable, "camera lost: " + reason};
}

bool V4l2StereoCapture::convert_into(const std::uint8_t* data, std::uint32_t bytes, ImageU8* out, int node) {
  const V4l2NodeInfo& ni = node_[node]->info();
  const int w = ni.width, h = ni.height;
  if (config_.format == PixelFormat::kMjpeg) {
    Status s = decoder_->jpeg.decode(data, bytes, config_.mjpeg_channels, *out);
    if (!s.is_ok() || out->width() != w || out->height() != h) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.decode_errors;
      ++stats_.node[node].decode_errors;
      stats_.last_drop = ni.path + ": MJPEG frame of " + std::to_string(bytes) + " bytes: " +
                         (s.is_ok() ? "decoded to " + std::to_string(out->width()) + "x" +
                                          std::to_string(out->height()) + ", not " + std::to_string(w) + "x" +
                                          std::to_string(h)
                                    : s.message());
      return false;
    }
    return true;
  }
  const int ch = config_.format == PixelFormat::kYuyv ? 2 : 1;
  const std::size_t row = static_cast<std::size_t>(w) * ch;
  const std::size_t need = static_cast<std::size_t>(ni.bytes_per_line) * (h - 1) + row;
  if (bytes < need) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.short_frames;
    ++stats_.node[node].short_frames;
    stats_.last_drop = ni.path + ": frame of " + std::to_string(bytes) + " bytes, " + std::to_string(need) + " expected";
    return false;
  }
  out->resize(w, h, ch);
  for (int y = 0; y < h; ++y) std::memcpy(out->row(y), data + static_cast<std::size_t>(ni.bytes_per_line) * y, row);
  return true;
}

namespace {

// Copies columns [x0, x0 + width) of `src` (channels as src) into `dst`.
void copy_columns(ImageView<const std::uint8_t> src, int x0, int width, ImageU8* dst) {
  dst->resize(width, src.height, src.channels);
  const std::size_t n = static_cast<std::size_t>(width) * src.channels;
  for (int y = 0; y < src.height; ++y)
    std::memcpy(dst->row(y), src.row(y) + static_cast<std::ptrdiff_t>(x0) * src.channels, n);
}

}  // namespace

Status V4l2StereoCapture::deliver_side_by_side(const std::uint8_t* data, std::uint32_t bytes, std::int64_t ns,
                                               TimestampOrigin origin, std::uint32_t sequence, V4l2StereoFrame& frame,
                                               bool* ok) {
  *ok = false;
  const V4l2NodeInfo& ni = node_[0]->info();
  const int w = config_.width;
  if (config_.format == PixelFormat::kMjpeg) {
    if (!convert_into(data, bytes, &decoded_, 0)) return Status::ok();
    copy_columns(decoded_.cview(), 0, w, &frame.left.image);
    copy_columns(decoded_.cview(), w, w, &frame.right.image);
  } else {
    const int ch = config_.format == PixelFormat::kYuyv ? 2 : 1;
    const std::size_t need = static_cast<std::size_t>(ni.bytes_per_line) * (ni.height - 1) +
                             static_cast<std::size_t>(ni.width) * ch;
    if (bytes < need) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.short_frames;
      ++stats_.node[0].short_frames;
      stats_.last_drop = ni.path + ": frame of " + std::to_string(bytes) + " bytes, " + std::to_string(need) + " expected";
      return Status::ok();
    }
    ImageView<const std::uint8_t> whole(data, ni.width, ni.height, ch,
                                        static_cast<std::ptrdiff_t>(ni.bytes_per_line));
    copy_columns(whole, 0, w, &frame.left.image);
    copy_columns(whole, w, w, &frame.right.image);
  }
  for (V4l2View* v : {&frame.left, &frame.right}) {
    v->timestamp_ns = ns;
    v->timestamp_origin = origin;
    v->driver_sequence = sequence;
  }
  frame.format = config_.format;
  frame.index = next_index_++;
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.pairs;
  *ok = true;
  return Status::ok();
}

// Dequeues at most one buffer of node `i` and turns it into a pair (side by side) or
// hands it to the pairer. *got_pair says whether `frame` now holds a new pair.
Status V4l2StereoCapture::drain(int i, bool* got_pair, V4l2StereoFrame& frame) {
  *got_pair = false;
  V4l2Node& node = *node_[i];
  V4l2Node::Buffer b;
  Status s = node.dequeue(&b);
  if (s.code() == StatusCode::kTimeout) return Status::ok();
  if (!s.is_ok()) return s;
  const std::int64_t now = monotonic_ns();
  last_frame_[i] = std::chrono::steady_clock::now();
  // Frames the driver skipped: a forward jump of its sequence number (skipped_frames()).
  const std::uint32_t gap = have_seq_[i] ? skipped_frames(last_seq_[i], b.sequence) : 0u;
  frame_no_[i] = have_seq_[i] ? frame_no_[i] + 1 + gap : 0;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++(i == 0 ? stats_.frames_left : stats_.frames_right);
    stats_.sequence_gaps += gap;
    ++stats_.node[i].dequeued;
    stats_.node[i].sequence_gaps += gap;
  }
  if (!have_seq_[i]) node.info().timestamp_flags = b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
  have_seq_[i] = true;
  last_seq_[i] = b.sequence;

  // Every dequeued buffer goes back to the driver once its bytes are copied out.
  Status result = Status::ok();
  if (b.flags & V4L2_BUF_FLAG_ERROR) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.driver_errors;
    ++stats_.node[i].driver_errors;
    stats_.last_drop = node.info().path + ": the driver flagged frame " + std::to_string(b.sequence) + " as an error";
  } else {
    // Timestamp: see TimestampSource.
    const std::uint32_t ts_type = b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
    std::int64_t ns = now;
    TimestampOrigin origin = TimestampOrigin::kDequeue;
    if (config_.timestamps != TimestampSource::kDequeue && b.timestamp_ns != 0) {
      if (ts_type == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
        ns = b.timestamp_ns;
        origin = TimestampOrigin::kBufferMonotonic;
      } else if (config_.timestamps == TimestampSource::kBuffer ||
                 (b.timestamp_ns <= now + 1'000'000 && b.timestamp_ns >= now - 1'000'000'000)) {
        ns = b.timestamp_ns;
        origin = TimestampOrigin::kBufferUnflagged;
      }
    }
    if (config_.side_by_side()) {
      result = deliver_side_by_side(b.data, b.bytes_used, ns, origin, b.sequence, frame, got_pair);
      if (*got_pair) frame.left.frame_number = frame.right.frame_number = frame_no_[0];
    } else {
      const StereoSide side = i == 0 ? StereoSide::kLeft : StereoSide::kRight;
      const int k = free_[i].back();
      free_[i].pop_back();
      Slot& slot = slots_[i][static_cast<std::size_t>(k)];
      if (!convert_into(b.data, b.bytes_used, &slot.view.image, i)) {
        free_[i].push_back(k);
      } else {
        slot.view.timestamp_ns = ns;
        slot.view.timestamp_origin = origin;
        slot.view.driver_sequence = b.sequence;
        slot.view.frame_number = frame_no_[i];
        pairs_.clear();
        pairer_.push(side, static_cast<std::uint64_t>(k), ns, &pairs_, &dropped_);
        recycle_dropped();
        for (const auto& p : pairs_) {  // at most one: only the pushed frame is new
          Slot& l = slots_[0][static_cast<std::size_t>(p.left_id)];
          Slot& r = slots_[1][static_cast<std::size_t>(p.right_id)];
          std::swap(frame.left, l.view);
          std::swap(frame.right, r.view);
          free_[0].push_back(static_cast<int>(p.left_id));
          free_[1].push_back(static_cast<int>(p.right_id));
          frame.format = config_.format;
          frame.index = next_index_++;
          *got_pair = true;
        }
        pairs_.clear();
        update_pairing_stats();
      }
    }
  }
  Status q = node.requeue(b.index);
  if (!q.is_ok()) return q;
  return result;
}

Status V4l2StereoCapture::next(V4l2StereoFrame& frame, std::chrono::milliseconds timeout) {
  if (state_ != State::kStreaming) {
    return {StatusCode::kFailedPrecondition,
            "v4l2 capture " + config_.left_device +
                (state_ == State::kLost ? " was lost: call stop() and start() again" : " is not started")};
  }
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::max(timeout, std::chrono::milliseconds(0));
  const int n_nodes = node_[1] ? 2 : 1;
  for (;;) {
    const auto now = Clock::now();
    // Lost: a node silent for loss_timeout.
    for (int i = 0; i < n_nodes; ++i) {
      if (now - last_frame_[i] >= config_.loss_timeout) {
        return lose(node_[i]->info().path + ": no frame for " + std::to_string(config_.loss_timeout.count()) + " ms");
      }
    }
    auto wake = deadline;
    for (int i = 0; i < n_nodes; ++i) wake = std::min(wake, last_frame_[i] + config_.loss_timeout);
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(wake - now).count();
    pollfd p[3];
    for (int i = 0; i < n_nodes; ++i) p[i] = {node_[i]->fd(), POLLIN | POLLPRI, 0};
    p[n_nodes] = {event_fd_, POLLIN, 0};
    const int r = ::poll(p, static_cast<nfds_t>(n_nodes + 1), static_cast<int>(std::max<long long>(wait_ms, 0) + 1));
    if (r < 0) {
      if (errno == EINTR) continue;
      return {StatusCode::kInternal, std::string("v4l2 capture: poll failed: ") + std::strerror(errno)};
    }
    if (p[n_nodes].revents & POLLIN) {
      std::uint64_t v;
      while (::read(event_fd_, &v, sizeof v) > 0) {
      }
      return {StatusCode::kAborted, "v4l2 capture " + config_.left_device + ": interrupted"};
    }
    for (int i = 0; i < n_nodes; ++i) {
      if (!p[i].revents) continue;
      if (p[i].revents & POLLNVAL) return lose(node_[i]->info().path + ": poll: the file descriptor is no longer valid");
      const std::uint64_t before = i == 0 ? stats_.frames_left : stats_.frames_right;
      bool got = false;
      Status s = drain(i, &got, frame);
      if (!s.is_ok()) {
        if (s.code() == StatusCode::kUnavailable || s.code() == StatusCode::kNotFound) return lose(s.message());
        return s;
      }
      const std::uint64_t after = i == 0 ? stats_.frames_left : stats_.frames_right;
      if (after == before && (p[i].revents & (POLLERR | POLLHUP)))
        return lose(node_[i]->info().path + ": poll reports an error and no frame (device stopped or removed)");
      if (got) return Status::ok();
    }
    if (Clock::now() >= deadline) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.timeouts;
      return {StatusCode::kTimeout, "v4l2 capture " + config_.left_device + ": no stereo frame within " +
                                        std::to_string(timeout.count()) + " ms"};
    }
  }
}

}  // namespace depthcue::capture::v4l2
