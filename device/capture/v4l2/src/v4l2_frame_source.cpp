#include "depthcue/capture/v4l2/v4l2_frame_source.h"

#include <utility>

#include "depthcue/capture/v4l2/pixel_conversion.h"

namespace depthcue::capture::v4l2 {

V4l2FrameSource::V4l2FrameSource(V4l2Config config) : capture_(std::move(config)) {}

capture::SourceInfo V4l2FrameSource::info() const {
  const V4l2Config& c = capture_.config();
  capture::SourceInfo i;
  i.kind = "v4l2";
  i.description = describe(c);
  i.width = c.width;
  i.height = c.height;
  i.nominal_fps = c.fps;
  i.stereo = true;
  i.ground_truth = false;
  i.is_test = false;
  return i;
}

Status V4l2FrameSource::start() { return capture_.start(); }

void V4l2FrameSource::stop() { capture_.stop(); }

void V4l2FrameSource::interrupt() { capture_.interrupt(); }

bool V4l2FrameSource::statistics(capture::CaptureStatistics* out) const {
  const V4l2Statistics v = capture_.statistics();
  const V4l2Config& c = capture_.config();
  capture::CaptureStatistics s;
  const bool sbs = c.side_by_side();
  for (int i = 0; i < (sbs ? 1 : 2); ++i) {
    const V4l2NodeCounters& n = v.node[i];
    capture::CaptureStreamStatistics st;
    st.role = sbs ? "camera" : (i == 0 ? "left" : "right");
    st.name = i == 0 ? c.left_device : c.right_device;
    st.frames_received = n.dequeued;
    st.frames_failed = n.driver_errors + n.short_frames + n.decode_errors;
    st.frames_missing = n.sequence_gaps;
    st.frames_unpaired = sbs ? 0 : (i == 0 ? v.unpaired_left : v.unpaired_right);
    s.streams.push_back(std::move(st));
  }
  s.pairs = v.pairs;
  s.unpaired_left = v.unpaired_left;
  s.unpaired_right = v.unpaired_right;
  s.out_of_order = v.out_of_order;
  s.max_pair_skew_us = static_cast<double>(v.max_abs_skew_ns) / 1000.0;
  *out = std::move(s);
  return true;
}

namespace {

void to_rgb(PixelFormat format, ImageU8& raw, ImageU8* rgb) {
  switch (format) {
    case PixelFormat::kYuyv: yuyv_to_rgb(raw.cview(), rgb); break;
    case PixelFormat::kGrey: grey_to_rgb(raw.cview(), rgb); break;
    case PixelFormat::kMjpeg:
      if (raw.channels() == 3) std::swap(raw, *rgb);  // decoded RGB already: no copy
      else grey_to_rgb(raw.cview(), rgb);
      break;
  }
}

}  // namespace

Status V4l2FrameSource::next(capture::CapturedFrame& frame, std::chrono::milliseconds timeout) {
  Status s = capture_.next(raw_, timeout);
  if (!s.is_ok()) return s;
  to_rgb(raw_.format, raw_.left.image, &frame.left);
  to_rgb(raw_.format, raw_.right.image, &frame.right);
  frame.ground_truth.resize(0, 0, 1);
  frame.sequence = raw_.left.frame_number;
  const std::int64_t steady_now = capture::steady_now_ns();
  frame.capture_steady_ns = raw_.left.timestamp_ns;
  frame.capture_time_unix_ns = raw_.left.timestamp_ns + (capture::unix_now_ns() - steady_now);
  frame.source_ms = static_cast<double>(steady_now - raw_.left.timestamp_ns) / 1e6;
  if (frame.source_ms < 0) frame.source_ms = 0;
  return Status::ok();
}

std::unique_ptr<capture::FrameSource> make_v4l2_frame_source(const std::string& argument,
                                                            const capture::SourceOptions& options, Status* status) {
  V4l2Config c;
  c.width = options.width;
  c.height = options.height;
  c.fps = options.fps;
  *status = parse_v4l2_argument(argument, &c);
  if (!status->is_ok()) return nullptr;
  try {
    auto src = std::make_unique<V4l2FrameSource>(c);
    *status = Status::ok();
    return src;
  } catch (const Error& e) {
    *status = e.status();
    return nullptr;
  }
}

DEPTHCUE_REGISTER_FRAME_SOURCE(
    "v4l2",
    "v4l2:DEV[,DEV][,format=yuyv|grey|mjpeg,fps=F,tolerance_ms=MS]  V4L2 camera: one side-by-side node or left,right nodes",
    make_v4l2_frame_source);

}  // namespace depthcue::capture::v4l2
