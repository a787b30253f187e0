// depthcue Python bindings: the SDK's value types as read-only Python objects
// (frame headers, statistics, events, device information, focus status), and the
// calibration as a read-write one. Enumerations appear as their protocol names
// ("enhanced", "jpeg", "camera_lost"), so a codec or stream added to the SDK needs
// no change here. Each has to_dict() where the SDK has a JSON form, and a repr.
#include <pybind11/stl.h>

#include "common.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/types.h"
#include "depthcue/protocol/version.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/stereo/calibration_file.h"
#include "types.h"

namespace depthcue::python {

py::object json_to_python(const std::string& json) {
  return py::module_::import("json").attr("loads")(json);  // the import is a lookup in sys.modules
}

namespace {

template <typename T>
std::vector<std::string> names(const std::vector<T>& v) {
  std::vector<std::string> out;
  for (const auto& x : v) out.emplace_back(protocol::to_string(x));
  return out;
}

}  // namespace

void bind_types(py::module_& m) {
  py::class_<protocol::StageTiming>(m, "StageTiming", "One device stage of a frame: its name and duration.")
      .def_readonly("name", &protocol::StageTiming::name)
      .def_readonly("duration_us", &protocol::StageTiming::duration_us, "microseconds")
      .def_property_readonly("ms", [](const protocol::StageTiming& s) { return s.duration_us / 1000.0; },
                             "the duration in milliseconds")
      .def("__repr__", [](const protocol::StageTiming& s) {
        return "StageTiming(" + s.name + ", " + std::to_string(s.duration_us) + " us)";
      });

  py::class_<protocol::FocusStatus>(m, "FocusStatus", "Where a frame is focused and why.")
      .def_readonly("known", &protocol::FocusStatus::known, "False: the device said nothing")
      .def_property_readonly("reason", [](const protocol::FocusStatus& f) { return std::string(to_string(f.reason)); },
                             "'manual', 'start', 'nearest_obstacle', 'rate_limited', 'no_obstacle', 'no_disparity'")
      .def_readonly("distance_m", &protocol::FocusStatus::distance_m, "the focus plane z0, m")
      .def_readonly("disparity_px", &protocol::FocusStatus::disparity_px, "the focus plane as a disparity, px")
      .def_readonly("obstacle_distance_m", &protocol::FocusStatus::obstacle_distance_m,
                    "nearest: the obstacle on the last map, m; 0 = none")
      .def_readonly("ground_found", &protocol::FocusStatus::ground_found, "nearest: the road plane was found")
      .def("describe", &protocol::FocusStatus::describe, "one line: '4.02 m (20.4 px): nearest obstacle ...'")
      .def("__repr__", [](const protocol::FocusStatus& f) { return "FocusStatus(" + f.describe() + ")"; });

  py::class_<protocol::FrameMeta>(m, "FrameHeader",
                               "Everything about one frame (the protocol's FrameHeader): sequence numbers, "
                               "timestamps (ns since the Unix epoch, device clock), size and format, the "
                               "configuration generation that made it, and each device stage's duration.")
      .def_readonly("subscription_id", &protocol::FrameMeta::subscription_id, "the device's id of the subscription")
      .def_property_readonly("stream", [](const protocol::FrameMeta& f) { return std::string(protocol::to_string(f.stream)); },
                             "'enhanced', 'disparity' or 'raw' (the raw left image)")
      .def_readonly("capture_sequence", &protocol::FrameMeta::capture_sequence)
      .def_readonly("output_sequence", &protocol::FrameMeta::output_sequence,
                    "contiguous on the device for this subscription: a gap is a loss")
      .def_readonly("capture_time_unix_ns", &protocol::FrameMeta::capture_time_unix_ns, "exposure, device clock")
      .def_readonly("send_time_unix_ns", &protocol::FrameMeta::send_time_unix_ns, "device clock")
      .def_readonly("width_px", &protocol::FrameMeta::width_px)
      .def_readonly("height_px", &protocol::FrameMeta::height_px)
      .def_property_readonly("pixel_format",
                             [](const protocol::FrameMeta& f) { return std::string(protocol::to_string(f.pixel_format)); },
                             "'rgb8', 'gray8' or 'disparity_f32' (px, < 0 missing)")
      .def_property_readonly("codec", [](const protocol::FrameMeta& f) { return std::string(protocol::to_string(f.codec)); },
                             "'raw', 'jpeg', ...")
      .def_readonly("row_stride_bytes", &protocol::FrameMeta::row_stride_bytes)
      .def_readonly("payload_bytes", &protocol::FrameMeta::payload_bytes)
      .def_readonly("config_generation", &protocol::FrameMeta::config_generation)
      .def_property_readonly("disparity_source",
                             [](const protocol::FrameMeta& f) { return std::string(protocol::to_string(f.disparity_source)); },
                             "'ground_truth', 'matcher' or 'none'")
      .def_readonly("stages", &protocol::FrameMeta::stages, "list of StageTiming, in the device's order")
      .def_readonly("subscription_dropped_frames", &protocol::FrameMeta::subscription_dropped_frames,
                    "frames the device dropped for this subscription so far")
      .def_readonly("stale", &protocol::FrameMeta::stale, "the last good frame repeated while the camera is lost")
      .def_readonly("plain", &protocol::FrameMeta::plain, "the plain camera picture, without depth cues")
      .def_property_readonly("plain_reason",
                             [](const protocol::FrameMeta& f) { return std::string(protocol::to_string(f.plain_reason)); },
                             "'none', 'cold_start', 'fault', 'deadline', 'no_processor'")
      .def_readonly("focus", &protocol::FrameMeta::focus, "FocusStatus: where this frame is focused and why")
      .def_readonly("content_hash", &protocol::FrameMeta::content_hash,
                    "hash of a sample of the camera image as captured (0: not said)")
      .def("to_dict", [](const protocol::FrameMeta& f) { return json_to_python(protocol::to_json(f)); },
           "the header as the SDK's JSON form, parsed")
      .def("__repr__", [](const protocol::FrameMeta& f) {
        return "FrameHeader(" + std::string(protocol::to_string(f.stream)) + " " + std::to_string(f.width_px) + "x" +
               std::to_string(f.height_px) + " " + protocol::to_string(f.codec) + ", capture_sequence " +
               std::to_string(f.capture_sequence) + ")";
      });

  // --- statistics ---
  py::class_<protocol::StageStatistics>(m, "StageStatistics", "A device stage over the statistics window, ms.")
      .def_readonly("name", &protocol::StageStatistics::name)
      .def_readonly("last_ms", &protocol::StageStatistics::last_ms)
      .def_readonly("mean_ms", &protocol::StageStatistics::mean_ms)
      .def_readonly("max_ms", &protocol::StageStatistics::max_ms)
      .def("__repr__", [](const protocol::StageStatistics& s) {
        return "StageStatistics(" + s.name + ", mean " + std::to_string(s.mean_ms) + " ms)";
      });
  py::class_<protocol::SubscriptionStatistics>(m, "SubscriptionStatistics", "One subscription, as the device counts it.")
      .def_readonly("subscription_id", &protocol::SubscriptionStatistics::subscription_id)
      .def_property_readonly("stream",
                             [](const protocol::SubscriptionStatistics& s) { return std::string(protocol::to_string(s.stream)); })
      .def_property_readonly("codec",
                             [](const protocol::SubscriptionStatistics& s) { return std::string(protocol::to_string(s.codec)); })
      .def_readonly("frames_sent", &protocol::SubscriptionStatistics::frames_sent)
      .def_readonly("frames_dropped", &protocol::SubscriptionStatistics::frames_dropped)
      .def_readonly("bytes_sent", &protocol::SubscriptionStatistics::bytes_sent)
      .def_readonly("queued_frames", &protocol::SubscriptionStatistics::queued_frames)
      .def_readonly("queue_depth", &protocol::SubscriptionStatistics::queue_depth);
  py::class_<protocol::ConnectionStatistics>(m, "ConnectionStatistics", "One client connection of the device.")
      .def_readonly("peer", &protocol::ConnectionStatistics::peer)
      .def_readonly("client_name", &protocol::ConnectionStatistics::client_name)
      .def_readonly("sdk_version", &protocol::ConnectionStatistics::sdk_version,
                    "The client's host SDK version from its handshake (empty: an older client).")
      .def_readonly("connected_s", &protocol::ConnectionStatistics::connected_s)
      .def_readonly("subscriptions", &protocol::ConnectionStatistics::subscriptions)
      .def_readonly("queued_bytes", &protocol::ConnectionStatistics::queued_bytes);
  py::class_<protocol::CaptureStreamStatistics>(m, "CaptureStreamStatistics", "A camera's stream counters.")
      .def_readonly("role", &protocol::CaptureStreamStatistics::role)
      .def_readonly("name", &protocol::CaptureStreamStatistics::name)
      .def_readonly("frames_received", &protocol::CaptureStreamStatistics::frames_received)
      .def_readonly("frames_failed", &protocol::CaptureStreamStatistics::frames_failed)
      .def_readonly("frames_missing", &protocol::CaptureStreamStatistics::frames_missing)
      .def_readonly("frames_underrun", &protocol::CaptureStreamStatistics::frames_underrun)
      .def_readonly("frames_rejected", &protocol::CaptureStreamStatistics::frames_rejected)
      .def_readonly("frames_unpaired", &protocol::CaptureStreamStatistics::frames_unpaired)
      .def_readonly("packets_missing", &protocol::CaptureStreamStatistics::packets_missing)
      .def_readonly("packets_resent", &protocol::CaptureStreamStatistics::packets_resent)
      .def_readonly("resend_requests", &protocol::CaptureStreamStatistics::resend_requests);
  py::class_<protocol::CaptureStatistics>(m, "CaptureStatistics", "The capture backend's counters and camera events.")
      .def_readonly("source_kind", &protocol::CaptureStatistics::source_kind)
      .def_readonly("streams", &protocol::CaptureStatistics::streams)
      .def_readonly("pairs", &protocol::CaptureStatistics::pairs)
      .def_readonly("unpaired_left", &protocol::CaptureStatistics::unpaired_left)
      .def_readonly("unpaired_right", &protocol::CaptureStatistics::unpaired_right)
      .def_readonly("out_of_order", &protocol::CaptureStatistics::out_of_order)
      .def_readonly("max_pair_skew_us", &protocol::CaptureStatistics::max_pair_skew_us)
      .def_readonly("camera_lost", &protocol::CaptureStatistics::camera_lost)
      .def_readonly("camera_returned", &protocol::CaptureStatistics::camera_returned);
  using S = protocol::Statistics;
  py::class_<S>(m, "Statistics", "The device's counters and timings (Device.statistics()).")
      .def_readonly("uptime_s", &S::uptime_s)
      .def_readonly("capture_fps", &S::capture_fps)
      .def_readonly("processed_fps", &S::processed_fps)
      .def_readonly("frames_captured", &S::frames_captured)
      .def_readonly("frames_processed", &S::frames_processed)
      .def_readonly("frames_dropped_before_processing", &S::frames_dropped_before_processing)
      .def_readonly("frames_failed", &S::frames_failed)
      .def_readonly("stages", &S::stages, "list of StageStatistics")
      .def_readonly("device_latency_mean_ms", &S::device_latency_mean_ms)
      .def_readonly("config_generation", &S::config_generation)
      .def_property_readonly("disparity_source", [](const S& s) { return std::string(protocol::to_string(s.disparity_source)); })
      .def_readonly("camera_connected", &S::camera_connected)
      .def_readonly("connections", &S::connections, "list of ConnectionStatistics")
      .def_readonly("frame_queue_bytes", &S::frame_queue_bytes)
      .def_readonly("frame_queue_bytes_max", &S::frame_queue_bytes_max)
      .def_readonly("frames_dropped_subscribers", &S::frames_dropped_subscribers)
      .def_readonly("backend", &S::backend)
      .def_readonly("capture", &S::capture, "CaptureStatistics")
      .def_readonly("frames_plain", &S::frames_plain)
      .def_readonly("gpu_faults", &S::gpu_faults)
      .def_readonly("gpu_recoveries", &S::gpu_recoveries)
      .def_readonly("frames_deadline_missed", &S::frames_deadline_missed)
      .def_readonly("exposure_to_sent_p50_ms", &S::exposure_to_sent_p50_ms)
      .def_readonly("exposure_to_sent_p99_ms", &S::exposure_to_sent_p99_ms)
      .def_readonly("matcher", &S::matcher, "'cuda', 'opencv', 'reference' or '' (none)")
      .def_readonly("disparity_bad2_percent", &S::disparity_bad2_percent, "percent; -1 unknown")
      .def_readonly("rectifying", &S::rectifying)
      .def_readonly("enhanced_ready", &S::enhanced_ready)
      .def_readonly("focus", &S::focus, "FocusStatus of the latest processed frame")
      .def("to_dict", [](const S& s) { return json_to_python(protocol::to_json(s)); })
      .def("__repr__", [](const S& s) {
        return "Statistics(frames_processed " + std::to_string(s.frames_processed) + ", processed_fps " +
               std::to_string(s.processed_fps) + ")";
      });

  // --- events ---
  using E = protocol::Event;
  py::class_<E>(m, "Event",
                "An event: from the device (camera_lost, camera_back, config_changed, stream_state, "
                "processing_fault, processing_recovered) or from the SDK's picture watch (frozen, late, "
                "stalled: raised once when each starts and once, with raised False, when it clears).")
      .def_property_readonly("kind", [](const E& e) { return std::string(protocol::to_string(e.kind)); })
      .def_readonly("event_sequence", &E::event_sequence, "the device's; 0 for the SDK's own events")
      .def_readonly("time_unix_ns", &E::time_unix_ns)
      .def_readonly("text", &E::text)
      .def_readonly("generation", &E::generation, "config_changed")
      .def_readonly("paths", &E::paths, "config_changed: the paths that changed")
      .def_readonly("subscription_id", &E::subscription_id,
                    "stream_state: the device's id; frozen, late, stalled: Subscription.id")
      .def_property_readonly("stream", [](const E& e) { return std::string(protocol::to_string(e.stream)); })
      .def_property_readonly("state", [](const E& e) { return std::string(protocol::to_string(e.state)); },
                             "stream_state: 'started', 'stopped', 'ended', 'stalled', 'resumed'")
      .def_readonly("raised", &E::raised, "frozen, late, stalled: True raised, False cleared")
      .def_readonly("duration_ms", &E::duration_ms)
      .def("describe", &E::describe, "one line for logs")
      .def("to_dict", [](const E& e) { return json_to_python(protocol::to_json(e)); })
      .def("__repr__", [](const E& e) { return "Event(" + e.describe() + ")"; });

  // --- the device ---
  py::class_<protocol::DeviceIdentity>(m, "DeviceIdentity", "Who the device is: model, serial, firmware, name.")
      .def_readonly("model", &protocol::DeviceIdentity::model)
      .def_readonly("serial", &protocol::DeviceIdentity::serial)
      .def_readonly("firmware_version", &protocol::DeviceIdentity::firmware_version)
      .def_readonly("name", &protocol::DeviceIdentity::name);
  py::class_<protocol::Capabilities>(m, "Capabilities", "What the device can stream.")
      .def_property_readonly("streams", [](const protocol::Capabilities& c) { return names(c.streams); })
      .def_property_readonly("codecs", [](const protocol::Capabilities& c) { return names(c.codecs); })
      .def_readonly("backends", &protocol::Capabilities::backends)
      .def_property_readonly("disparity_sources", [](const protocol::Capabilities& c) { return names(c.disparity_sources); })
      .def_readonly("max_message_bytes", &protocol::Capabilities::max_message_bytes)
      .def_readonly("max_chunk_bytes", &protocol::Capabilities::max_chunk_bytes)
      .def_readonly("max_frame_bytes", &protocol::Capabilities::max_frame_bytes)
      .def_readonly("max_subscriptions", &protocol::Capabilities::max_subscriptions);
  py::class_<CameraModel>(m, "CameraModel", "Disparity to distance: Z = focal_length_px * baseline_m / d.")
      .def_readonly("focal_length_px", &CameraModel::focal_length_px)
      .def_readonly("baseline_m", &CameraModel::baseline_m)
      .def_readonly("calibrated", &CameraModel::calibrated);
  using I = protocol::DeviceInfo;
  py::class_<I>(m, "DeviceInfo", "The device as it describes itself (Device.info, Device.get_info()).")
      .def_readonly("identity", &I::identity)
      .def_readonly("capabilities", &I::capabilities)
      .def_readonly("source", &I::source)
      .def_readonly("source_is_test", &I::source_is_test)
      .def_readonly("backend", &I::backend)
      .def_readonly("camera", &I::camera)
      .def_readonly("camera_from_source", &I::camera_from_source)
      .def_readonly("width_px", &I::width_px)
      .def_readonly("height_px", &I::height_px)
      .def_readonly("nominal_fps", &I::nominal_fps)
      .def_readonly("config_origin", &I::config_origin)
      .def_property_readonly("protocol",
                             [](const I& i) { return protocol::version_string(i.protocol_major, i.protocol_minor); })
      .def("to_dict", [](const I& i) { return json_to_python(protocol::to_json(i)); })
      .def("__repr__", [](const I& i) {
        return "DeviceInfo(" + i.identity.model + " '" + i.identity.name + "', " + std::to_string(i.width_px) + "x" +
               std::to_string(i.height_px) + ")";
      });

  // --- the calibration (a value the application may build or read from a file) ---
  py::class_<stereo::CameraIntrinsics>(m, "CameraIntrinsics", "One camera of the pair: px, OpenCV's distortion order.")
      .def(py::init<>())
      .def_readwrite("fx", &stereo::CameraIntrinsics::fx)
      .def_readwrite("fy", &stereo::CameraIntrinsics::fy)
      .def_readwrite("cx", &stereo::CameraIntrinsics::cx)
      .def_readwrite("cy", &stereo::CameraIntrinsics::cy)
      .def_readwrite("distortion", &stereo::CameraIntrinsics::distortion, "0, 4, 5, 8, 12 or 14 values");
  using C = stereo::StereoCalibration;
  py::class_<C>(m, "Calibration",
                "A stereo calibration (depthcue/stereo/calibration.h): read one with "
                "read_calibration_file(), install it with Device.set_calibration(). The device checks it "
                "against its camera.")
      .def(py::init<>())
      .def_readwrite("width", &C::width, "image size, px")
      .def_readwrite("height", &C::height)
      .def_readwrite("left", &C::left)
      .def_readwrite("right", &C::right)
      .def_readwrite("rotation", &C::rotation, "R, 9 values, row-major")
      .def_readwrite("translation_m", &C::translation_m, "T, 3 values, m")
      .def_readwrite("rectified", &C::rectified, "the images are already rectified")
      .def_readwrite("source", &C::source, "the file it was read from")
      .def_property_readonly("focal_length_px", &C::focal_length_px)
      .def_property_readonly("baseline_m", &C::baseline_m)
      .def("__repr__", [](const C& c) {
        return "Calibration(" + std::to_string(c.width) + "x" + std::to_string(c.height) +
               (c.rectified ? ", rectified" : "") + (c.source.empty() ? "" : ", from " + c.source) + ")";
      });
  m.def(
      "read_calibration_file",
      [](const std::string& path) {
        C c;
        check(stereo::read_calibration_file(path, &c));
        return c;
      },
      py::arg("path"),
      "Reads a stereo calibration: KITTI calib_cam_to_cam.txt, Middlebury calib.txt, or OpenCV YAML/XML "
      "where this build has OpenCV (detected from the file). Raises NotFound, BadFormat (naming the file "
      "and key), Unavailable.");

  // --- configuration paths (the CLI's) ---
  m.def("config_paths", &protocol::config_leaf_paths,
        "Every leaf path of the configuration, in schema order ('focus.distance_m', ...).");
}

}  // namespace depthcue::python
