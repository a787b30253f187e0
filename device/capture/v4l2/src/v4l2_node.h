// depthcue: one V4L2 capture node with mmap streaming (private to depthcue_capture_v4l2).
//
// Thread-safety: thread-bound.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/capture/v4l2/stereo_capture.h"
#include "depthcue/status.h"

namespace depthcue::capture::v4l2 {

class V4l2Node {
 public:
  struct Request {
    std::string path;
    int width = 0, height = 0;  ///< of the node's frames
    PixelFormat format = PixelFormat::kYuyv;
    double fps = 0;             ///< 0 = leave the driver's rate
    int buffers = 4;
  };
  struct Buffer {
    int index = -1;
    const std::uint8_t* data = nullptr;
    std::uint32_t bytes_used = 0;
    std::uint32_t flags = 0;
    std::int64_t timestamp_ns = 0;  ///< the buffer's timestamp as stored (0 = none)
    std::uint32_t sequence = 0;
  };

  /// QUERYCAP, ENUM_FMT, S_FMT, S_PARM, REQBUFS, QUERYBUF + mmap, QBUF of every buffer.
  /// Null and *status set on failure, as V4l2StereoCapture::start() documents.
  static std::unique_ptr<V4l2Node> open(const Request& request, Status* status);
  ~V4l2Node();
  V4l2Node(const V4l2Node&) = delete;
  V4l2Node& operator=(const V4l2Node&) = delete;

  Status stream_on();
  int fd() const { return fd_; }
  /// Non-blocking: kOk with a buffer, kTimeout when none is ready (EAGAIN),
  /// kUnavailable when the device is gone (ENODEV, EIO, ...).
  Status dequeue(Buffer* buffer);
  Status requeue(int index);
  const V4l2NodeInfo& info() const { return info_; }
  V4l2NodeInfo& info() { return info_; }

 private:
  V4l2Node() = default;
  int fd_ = -1;
  bool streaming_ = false;
  struct Map {
    void* addr;
    std::size_t length;
  };
  std::vector<Map> maps_;
  V4l2NodeInfo info_;
};

}  // namespace depthcue::capture::v4l2
