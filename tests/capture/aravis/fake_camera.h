// An in-process Aravis fake GigE Vision camera (ArvGvFakeCamera) that serves
// real stereo images: it speaks the real GVCP/GVSP protocol on its own address,
// and its fill callback writes one of two prepared frames into every buffer,
// chosen by the frame id's parity (so consecutive frames differ and a frozen
// picture shows). Destroying it is the camera dying: its thread stops and its
// sockets close, mid-stream.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/capture/aravis/config.h"
#include "depthcue/image.h"

typedef struct _ArvGvFakeCamera ArvGvFakeCamera;

namespace depthcue::capture::testing_util {

/// The Middlebury 2003 views the tests serve: [0] cones, [1] teddy; im2 left, im6 right.
struct Scenes {
  ImageU8 left[2], right[2];
};
/// Reads them once (tests/data/middlebury2003); fails the test if it cannot.
const Scenes& middlebury();

class FakeCamera {
 public:
  /// Listens on `address` (one of the namespace's 127.0.0.x) as serial `serial`.
  FakeCamera(const std::string& address, const std::string& serial);
  ~FakeCamera();
  FakeCamera(const FakeCamera&) = delete;
  FakeCamera& operator=(const FakeCamera&) = delete;

  bool running() const;
  /// What to serve: frame `even` for even frame ids, `odd` for odd ones, as
  /// `format` at width x height (the bytes of one frame, rows packed). A buffer of
  /// another size or format is filled with zeros and counted in mismatches().
  void serve(std::vector<std::uint8_t> even, std::vector<std::uint8_t> odd, AravisPixelFormat format, int width,
             int height);
  /// Fraction of GVSP packets the camera does not send, [0, 1].
  void set_lost_ratio(double ratio);
  /// Raises the sensor (default 2048 x 2048) so that a wide side-by-side region fits.
  void set_sensor_size(int width, int height);
  /// A register of the underlying ArvFakeCamera (ARV_FAKE_CAMERA_REGISTER_*).
  std::uint32_t read_register(std::uint32_t address) const;
  /// Writes one (as a previous client or the camera's own defaults would have left it).
  void write_register(std::uint32_t address, std::uint32_t value);
  int fills() const { return fills_.load(); }
  int mismatches() const { return mismatches_.load(); }
  const std::string& address() const { return address_; }
  /// The Aravis device id a client sees ("Aravis-Fake-" + serial).
  std::string device_id() const { return "Aravis-Fake-" + serial_; }

 private:
  static void fill(void* buffer, void* self, std::uint32_t exposure_us, std::uint32_t gain, std::uint32_t format);

  std::string address_, serial_;
  ArvGvFakeCamera* camera_ = nullptr;
  std::mutex mu_;
  std::vector<std::uint8_t> frames_[2];
  std::uint32_t arv_format_ = 0;
  int width_ = 0, height_ = 0;
  std::atomic<int> fills_{0}, mismatches_{0};
};

/// A side-by-side camera serving cones (even ids) and teddy (odd ids) as `format`.
void serve_side_by_side(FakeCamera& cam, AravisPixelFormat format);
/// One camera of a pair serving the left (im2) or right (im6) views.
void serve_view(FakeCamera& cam, bool left, AravisPixelFormat format);
/// Which scene (0 cones, 1 teddy) `image` is, as delivered from `format`; -1 if none, bit for bit.
int which_scene(const ImageU8& image, bool left, AravisPixelFormat format);

}  // namespace depthcue::capture::testing_util
