// Helpers of the V4L2 tests that run inside the VM (tests/vm): finding nodes by
// driver, a paced v4l2loopback writer (a camera whose content the test knows), and
// real Middlebury frames in the formats the backend reads.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::capture::v4l2::testing {

/// /dev/videoN nodes whose VIDIOC_QUERYCAP driver name is `driver`, by N.
std::vector<std::string> nodes_of_driver(const std::string& driver);
/// True once `path` reports V4L2_CAP_VIDEO_CAPTURE (v4l2loopback with exclusive_caps
/// shows it only while a writer holds the output), waiting at most `timeout`.
bool wait_capture_ready(const std::string& path, std::chrono::milliseconds timeout);

/// One output of a PacedWriter: `frames` are written in turn (frame k = frames[k % n]).
/// Raw formats (stamp = true) get the tick number k in their first 8 bytes (little
/// endian), so the reader can tell which frame it got and check it bit for bit.
struct WriterOutput {
  std::string path;
  int width = 0, height = 0;
  std::uint32_t fourcc = 0;
  std::vector<std::vector<std::uint8_t>> frames;
  bool stamp = true;
};

/// Writes every `period` one frame to each output, like a pair of synchronised
/// cameras; `skip(output, tick)` may leave out a frame (a camera dropping one).
/// Uses mmap streaming on the output (REQBUFS, QBUF, STREAMON), as GStreamer's
/// v4l2sink does: v4l2loopback 0.12 only counts a streaming opener as its writer, and
/// with exclusive_caps a node fed by write() never offers output again once that
/// writer has closed it, so a camera fed by write() could not come back.
class PacedWriter {
 public:
  PacedWriter(std::vector<WriterOutput> outputs, double fps,
              std::function<bool(int output, std::uint64_t tick)> skip = {});
  ~PacedWriter();
  /// Opens the outputs, sets their format and starts writing (ticks go on from where
  /// a previous run stopped).
  Status start();
  /// Stops writing and closes the outputs (the camera is gone).
  void stop();
  std::uint64_t ticks() const { return tick_.load(); }
  /// The bytes frame `tick` of `output` had.
  std::vector<std::uint8_t> expected(int output, std::uint64_t tick) const;
  /// The last write() error ("" = none); read it after stop().
  const std::string& last_error() const { return error_; }

 private:
  void run();
  std::vector<WriterOutput> outputs_;
  std::vector<int> fds_;
  struct Map {
    void* addr;
    std::size_t length;
  };
  std::vector<std::vector<Map>> maps_;  ///< per output, per buffer
  double fps_;
  std::function<bool(int, std::uint64_t)> skip_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> tick_{0};
  std::thread thread_;
  std::string error_;
};

/// The tick stamped into a raw frame's first 8 bytes.
std::uint64_t stamp_of(const std::uint8_t* bytes);

/// A Middlebury view (tests/data/middlebury2003/<scene>/<view>.png) cropped to w x h,
/// as the build step make_vm_frames.cpp wrote it (DEPTHCUE_VM_FRAMES_DIR/<scene>_<view>.ppm).
ImageU8 load_rgb(const std::string& scene, const std::string& view, int w, int h);
/// The top-left w x h of an image.
ImageU8 crop(const ImageU8& image, int w, int h);
/// Packed bytes of an RGB image as GREY (BT.601 luma) or YUYV (BT.601 limited range).
std::vector<std::uint8_t> to_grey(const ImageU8& rgb);
std::vector<std::uint8_t> to_yuyv(const ImageU8& rgb);
/// Side by side: a | b (same height).
ImageU8 side_by_side(const ImageU8& a, const ImageU8& b);
/// An image's rows packed without padding.
std::vector<std::uint8_t> packed(ImageView<const std::uint8_t> v);
double psnr(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b);

}  // namespace depthcue::capture::v4l2::testing
