#include "fake_camera.h"

#include <arv.h>
#include <gtest/gtest.h>

#include <cstring>

#include "depthcue/io/cv/image_file.h"
#include "mosaic.h"
#include "camera_connection.h"
#include "pixel_convert.h"

namespace depthcue::capture::testing_util {

const Scenes& middlebury() {
  static Scenes* s = [] {
    auto* out = new Scenes;
    const char* names[2] = {"cones", "teddy"};
    for (int i = 0; i < 2; ++i) {
      const std::string dir = std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003/" + names[i];
      Status st = io::read_rgb8(dir + "/im2.png", &out->left[i]);
      if (st) st = io::read_rgb8(dir + "/im6.png", &out->right[i]);
      if (!st) ADD_FAILURE() << st.to_string();
    }
    return out;
  }();
  return *s;
}

FakeCamera::FakeCamera(const std::string& address, const std::string& serial) : address_(address), serial_(serial) {
  camera_ = arv_gv_fake_camera_new_full(address.c_str(), serial.c_str(), nullptr);
  ArvFakeCamera* fc = arv_gv_fake_camera_get_fake_camera(camera_);
  arv_fake_camera_set_fill_pattern(
      fc, [](ArvBuffer* b, void* self, guint32 e, guint32 g, ArvPixelFormat f) { fill(b, self, e, g, f); }, this);
}

FakeCamera::~FakeCamera() {
  if (camera_ != nullptr) g_object_unref(camera_);  // joins the camera's thread: no fill after this
}

bool FakeCamera::running() const { return camera_ != nullptr && arv_gv_fake_camera_is_running(camera_); }

void FakeCamera::serve(std::vector<std::uint8_t> even, std::vector<std::uint8_t> odd, AravisPixelFormat format,
                       int width, int height) {
  std::lock_guard<std::mutex> lock(mu_);
  frames_[0] = std::move(even);
  frames_[1] = std::move(odd);
  arv_format_ = detail::to_arv_pixel_format(format);
  width_ = width;
  height_ = height;
}

void FakeCamera::set_lost_ratio(double ratio) { g_object_set(camera_, "gvsp-lost-ratio", ratio, nullptr); }

std::uint32_t FakeCamera::read_register(std::uint32_t address) const {
  guint32 v = 0;
  arv_fake_camera_read_register(arv_gv_fake_camera_get_fake_camera(camera_), address, &v);
  return v;
}

void FakeCamera::write_register(std::uint32_t address, std::uint32_t value) {
  arv_fake_camera_write_register(arv_gv_fake_camera_get_fake_camera(camera_), address, value);
}

void FakeCamera::set_sensor_size(int width, int height) {
  ArvFakeCamera* fc = arv_gv_fake_camera_get_fake_camera(camera_);
  arv_fake_camera_write_register(fc, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, static_cast<guint32>(width));
  arv_fake_camera_write_register(fc, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, static_cast<guint32>(height));
}

void FakeCamera::fill(void* buffer, void* self_ptr, std::uint32_t, std::uint32_t, std::uint32_t format) {
  auto* self = static_cast<FakeCamera*>(self_ptr);
  auto* b = static_cast<ArvBuffer*>(buffer);
  // The fake camera allocated the buffer for its payload (width x height x
  // bytes per pixel) but reports a data size of 0 before it is sent.
  size_t unused = 0;
  auto* data = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(b, &unused)));
  const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
  const int bpp = format == ARV_PIXEL_FORMAT_RGB_8_PACKED ? 3 : 1;
  const std::size_t payload = static_cast<std::size_t>(w) * h * bpp;
  std::lock_guard<std::mutex> lock(self->mu_);
  const auto& frame = self->frames_[arv_buffer_get_frame_id(b) % 2];
  if (format == self->arv_format_ && w == self->width_ && h == self->height_ && payload == frame.size()) {
    std::memcpy(data, frame.data(), frame.size());
  } else {
    if (data != nullptr) std::memset(data, 0, payload);  // never more than the buffer holds
    ++self->mismatches_;
  }
  ++self->fills_;
}

void serve_side_by_side(FakeCamera& cam, AravisPixelFormat format) {
  const Scenes& s = middlebury();
  cam.serve(side_by_side(s.left[0], s.right[0], format), side_by_side(s.left[1], s.right[1], format), format,
            2 * s.left[0].width(), s.left[0].height());
}

void serve_view(FakeCamera& cam, bool left, AravisPixelFormat format) {
  const Scenes& s = middlebury();
  const ImageU8* v = left ? s.left : s.right;
  cam.serve(encode(v[0], format), encode(v[1], format), format, v[0].width(), v[0].height());
}

int which_scene(const ImageU8& image, bool left, AravisPixelFormat format) {
  const Scenes& s = middlebury();
  for (int i = 0; i < 2; ++i) {
    const ImageU8& truth = left ? s.left[i] : s.right[i];
    ImageU8 expect;
    if (format == AravisPixelFormat::kRgb8) {
      if (equal(image, truth)) return i;
      continue;
    }
    if (format == AravisPixelFormat::kMono8) {
      if (equal(image, grey_rgb(truth))) return i;
      continue;
    }
    // Bayer: the backend's demosaic of exactly the served mosaic.
    const auto bytes = encode(truth, format);
    detail::RawFrame raw;
    raw.data = bytes.data();
    raw.size = bytes.size();
    raw.width = truth.width();
    raw.height = truth.height();
    raw.stride = truth.width();
    raw.format = format;
    if (detail::convert_to_rgb(raw, 0, truth.width(), &expect).is_ok() && equal(image, expect)) return i;
  }
  return -1;
}

}  // namespace depthcue::capture::testing_util
