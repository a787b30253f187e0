// depthcue: one opened Aravis camera with its stream (private to the backend).
//
// Life: open() (find it, open it, hold its control privilege) -> configure()
// (write every setting, read them back) -> start() (stream, buffers,
// acquisition) -> try_pop()/give_back()/software_trigger() -> release().
// release() hands the GObjects to a background thread that stops acquisition,
// frees the stream and the camera (which gives the control privilege back): on
// a camera that no longer answers every one of those GVCP calls waits for its
// timeout (seconds), and neither the capture loop nor stop() may wait that long.
//
// Thread-safety: thread-bound (the source's capture thread), except the
// stream-done and control-lost callbacks, which only touch CameraWaker and an
// atomic flag (the control-lost handler's LinkRef under a mutex of its own), and
// the background teardown, which owns what release() handed it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/capture/aravis/config.h"
#include "depthcue/status.h"

typedef struct _ArvCamera ArvCamera;
typedef struct _ArvStream ArvStream;
typedef struct _ArvBuffer ArvBuffer;

namespace depthcue::capture::detail {

/// Wakes the capture thread when a stream has a buffer done or a camera lost
/// control. Shared with Aravis's threads through reference-counted handles.
struct CameraWaker {
  std::mutex mu;
  std::condition_variable cv;
  std::uint64_t events = 0;  ///< bumped on every wake-up (guarded by mu)
  void notify() {
    {
      std::lock_guard<std::mutex> lock(mu);
      ++events;
    }
    cv.notify_all();
  }
};

/// "camera" for a side-by-side camera, "left camera" / "right camera" for a pair's.
inline std::string camera_label(const std::string& role) { return role == "camera" ? role : role + " camera"; }

/// Serialises Aravis's process-wide device list (arv_update_device_list and
/// arv_get_device_*) and camera opening.
std::mutex& aravis_system_mutex();

struct DiscoveredCamera {
  std::string id, serial, address, physical_id, vendor, model, protocol;
};
/// Every camera Aravis finds (about 1 s of GigE Vision discovery). Takes the system mutex.
std::vector<DiscoveredCamera> discover_cameras();
/// The device id to open for `selector` (id, serial, IP or MAC address):
/// kNotFound when nothing matches (listing what was found), kInvalidArgument when
/// several do. An IPv4 address that discovery did not answer is returned as is
/// (Aravis then asks that address directly).
Status resolve_camera(const std::string& selector, const std::vector<DiscoveredCamera>& found,
                      std::string* device_id);

/// The settings of one camera, resolved from AravisConfig.
struct CameraSettings {
  AravisPixelFormat pixel_format = AravisPixelFormat::kCurrent;
  int region_width = 0;    ///< the camera's region (side by side: both views); 0 = keep
  int region_height = 0;
  bool side_by_side = false;
  bool software_trigger = false;
  double frame_rate_hz = 0;  ///< free run only; 0 = keep
  double exposure_us = 0;
  double gain = -1;
  int packet_size_bytes = 1400;
  AravisPacketSocket packet_socket = AravisPacketSocket::kAuto;
  int socket_buffer_bytes = 0;
  AravisPacketResend packet_resend = AravisPacketResend::kAuto;
  int buffers = 8;
};

/// Aravis's stream counters (ArvStream infos) of one connection.
struct StreamCounters {
  std::uint64_t completed = 0, failures = 0, underruns = 0;
  std::uint64_t missing_packets = 0, resent_packets = 0, resend_requests = 0;
};

class CameraConnection {
 public:
  ~CameraConnection();  ///< release() if not released yet (without waiting)
  CameraConnection(const CameraConnection&) = delete;
  CameraConnection& operator=(const CameraConnection&) = delete;

  /// Opens `device_id` and makes sure this client holds its control privilege,
  /// asking again every 250 ms for up to `privilege_wait_ms` while another client
  /// holds it (kUnavailable after that; kAborted as soon as `*cancel` is set).
  /// `role` ("left", "right", "camera") starts every message. Takes the system
  /// mutex while opening. Null and *status set on failure.
  static std::unique_ptr<CameraConnection> open(const std::string& device_id, const std::string& role,
                                                int privilege_wait_ms, std::shared_ptr<CameraWaker> waker,
                                                const std::atomic<bool>* cancel, Status* status);

  bool is_gv() const { return is_gv_; }
  bool software_trigger_supported() const;
  /// The camera's frame rate now (AcquisitionFrameRate), 0 where it has none.
  double current_frame_rate() const;

  /// Writes every setting and reads it back; a setting the camera refuses or
  /// changes is kInvalidArgument naming the aravis.* field and the camera's range.
  Status configure(const CameraSettings& s);
  /// Creates the stream, queues the buffers and starts acquisition.
  Status start();
  ArvBuffer* try_pop();
  void give_back(ArvBuffer* buffer);
  Status software_trigger();
  bool control_lost() const { return link_->control_lost.load(); }
  StreamCounters counters() const;

  /// Stops and frees everything in the background; the future is ready once the
  /// camera's privilege is given back (milliseconds for a live camera, the GVCP
  /// timeouts for a dead one). `stop_acquisition`: false for a camera known dead.
  std::shared_future<void> release(bool stop_acquisition);

  // What configure() set (valid after it).
  const std::string& device_id() const { return device_id_; }
  const std::string& role() const { return role_; }
  AravisPixelFormat pixel_format() const { return format_; }
  int region_width() const { return width_; }
  int region_height() const { return height_; }
  double frame_rate_hz() const { return frame_rate_; }  ///< 0 = unknown
  std::uint64_t privilege_retries() const { return privilege_retries_; }
  bool packet_socket_disabled() const { return packet_socket_disabled_; }
  bool packet_resend() const { return packet_resend_; }
  int packet_size() const { return packet_size_; }
  int socket_buffer_bytes() const { return socket_buffer_set_; }  ///< requested from the kernel (0: not GigE Vision)
  double exposure_us() const { return exposure_us_; }  ///< read back; 0 = unknown
  double gain() const { return gain_; }                ///< read back; < 0 = unknown

  /// Shared with Aravis's threads (stream callback, control-lost signal).
  struct Link {
    std::shared_ptr<CameraWaker> waker;
    std::atomic<bool> control_lost{false};
  };

 private:
  CameraConnection() = default;
  Status fail(StatusCode code, const std::string& what) const;

  ArvCamera* camera_ = nullptr;
  ArvStream* stream_ = nullptr;
  std::shared_ptr<Link> link_;
  unsigned long lost_handler_ = 0;
  bool is_gv_ = false;
  bool acquiring_ = false;
  std::string device_id_, role_;
  AravisPixelFormat format_ = AravisPixelFormat::kCurrent;
  int width_ = 0, height_ = 0;
  double frame_rate_ = 0;
  double exposure_us_ = 0, gain_ = -1;
  int packet_size_ = 0;
  bool packet_socket_disabled_ = false;
  bool packet_resend_ = false;
  int buffers_ = 8;
  int socket_buffer_bytes_ = 0;
  int socket_buffer_set_ = 0;
  AravisPacketResend resend_mode_ = AravisPacketResend::kAuto;
  std::uint64_t privilege_retries_ = 0;
  // Stream info indices (ArvStream infos), -1 = not offered by this stream type.
  int info_completed_ = -1, info_failures_ = -1, info_underruns_ = -1;
  int info_missing_ = -1, info_resent_ = -1, info_requests_ = -1;
};

/// The Aravis pixel format of one of ours (0 for kCurrent), and back (kCurrent
/// for a format the backend does not take).
std::uint32_t to_arv_pixel_format(AravisPixelFormat f);
AravisPixelFormat from_arv_pixel_format(std::uint32_t arv_format);

}  // namespace depthcue::capture::detail
