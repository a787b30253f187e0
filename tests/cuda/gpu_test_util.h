// Helpers of the CUDA parity tests: GPU presence, device buffers, comparisons,
// deterministic inputs. Every test that touches the GPU starts with
// DC_REQUIRE_GPU(), which skips it with the reason where no GPU is usable.
#pragma once

#include <cuda_runtime_api.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "depthcue/cuda/gpu_depth_cue.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/image.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::cuda::test {

/// The GPU probed once per process: null where none is usable (reason in *why).
inline GpuDepthCue* shared_gpu(std::string* why = nullptr) {
  static Status status;
  static std::unique_ptr<GpuDepthCue> gpu = GpuDepthCue::create(&status);
  if (why) *why = status.to_string();
  return gpu.get();
}

#define DC_REQUIRE_GPU()                                                              \
  do {                                                                                \
    std::string dc_why_;                                                              \
    if (::depthcue::cuda::test::shared_gpu(&dc_why_) == nullptr)                      \
      GTEST_SKIP() << "no usable GPU, CUDA test skipped: " << dc_why_;                \
  } while (0)

inline void cuda_ok(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw std::runtime_error(std::string(what) + ": " + cudaGetErrorName(e) + " " + cudaGetErrorString(e));
}
#define DC_CUDA_OK(expr) ::depthcue::cuda::test::cuda_ok((expr), #expr)

inline void status_ok(const Status& s, const char* what) {
  if (!s) throw std::runtime_error(std::string(what) + ": " + s.to_string());
}
#define DC_STATUS_OK(expr) ::depthcue::cuda::test::status_ok((expr), #expr)

/// Device memory of `count` elements, freed on destruction.
template <typename T>
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  explicit DeviceBuffer(std::size_t count) { resize(count); }
  ~DeviceBuffer() {
    if (p_) (void)cudaFree(p_);
  }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  void resize(std::size_t count) {
    if (p_) DC_CUDA_OK(cudaFree(p_));
    p_ = nullptr;
    n_ = count;
    if (count) DC_CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&p_), count * sizeof(T)));
  }
  /// Fills every byte with `byte` (0xFF makes every float a NaN: unwritten shows).
  void poison(std::uint8_t byte = 0xFF) { DC_CUDA_OK(cudaMemset(p_, byte, n_ * sizeof(T))); }
  T* get() const { return p_; }
  std::size_t size() const { return n_; }

 private:
  T* p_ = nullptr;
  std::size_t n_ = 0;
};

/// n level planes (PixelLabD) of one geometry in one allocation, poisoned with NaN.
class DeviceLevels {
 public:
  DeviceLevels(int width, int height, int n)
      : g_{width, height, frame_pitch(width) + 3},  // pitch deliberately off the GpuDepthCue's
        mem_(static_cast<std::size_t>(g_.pitch) * height * n) {
    poison();
  }
  /// Every float of every plane becomes a NaN.
  void poison() { mem_.poison(0xFF); }
  PlaneGeometry geometry() const { return g_; }
  PixelLabD* level(int i) const { return mem_.get() + static_cast<std::size_t>(g_.pitch) * g_.height * i; }

 private:
  PlaneGeometry g_;
  DeviceBuffer<PixelLabD> mem_;
};

/// Lab planes and a disparity plane (null: d = 0) interleaved into a host level.
inline std::vector<PixelLabD> interleave(const cpu::LabPlanes& lab, const ImageF* disp, PlaneGeometry g) {
  std::vector<PixelLabD> v(static_cast<std::size_t>(g.pitch) * g.height, PixelLabD{NAN, NAN, NAN, NAN});
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      v[static_cast<std::size_t>(y) * g.pitch + x] = {lab.L.at(x, y), lab.a.at(x, y), lab.b.at(x, y),
                                                      disp ? disp->at(x, y) : 0.0f};
  return v;
}
inline void upload_level(const cpu::LabPlanes& lab, const ImageF* disp, PixelLabD* dst, PlaneGeometry g) {
  const std::vector<PixelLabD> v = interleave(lab, disp, g);
  DC_CUDA_OK(cudaMemcpy(dst, v.data(), v.size() * sizeof(PixelLabD), cudaMemcpyHostToDevice));
}
/// A level back into Lab planes and (if `disp`) its disparity plane.
inline cpu::LabPlanes download_level(const PixelLabD* src, PlaneGeometry g, ImageF* disp = nullptr) {
  std::vector<PixelLabD> v(static_cast<std::size_t>(g.pitch) * g.height);
  DC_CUDA_OK(cudaMemcpy(v.data(), src, v.size() * sizeof(PixelLabD), cudaMemcpyDeviceToHost));
  cpu::LabPlanes lab;
  lab.resize(g.width, g.height);
  if (disp) disp->resize(g.width, g.height);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const PixelLabD& p = v[static_cast<std::size_t>(y) * g.pitch + x];
      lab.L.at(x, y) = p.L;
      lab.a.at(x, y) = p.a;
      lab.b.at(x, y) = p.b;
      if (disp) disp->at(x, y) = p.d;
    }
  return lab;
}
inline void upload_plane(const ImageF& src, float* dst, PlaneGeometry g) {
  DC_CUDA_OK(cudaMemcpy2D(dst, g.pitch * sizeof(float), src.data(), src.stride() * sizeof(float),
                          g.width * sizeof(float), g.height, cudaMemcpyHostToDevice));
}
inline ImageF download_plane(const float* src, PlaneGeometry g) {
  ImageF out(g.width, g.height);
  DC_CUDA_OK(cudaMemcpy2D(out.data(), out.stride() * sizeof(float), src, g.pitch * sizeof(float),
                          g.width * sizeof(float), g.height, cudaMemcpyDeviceToHost));
  return out;
}
/// A float plane with element step (the d of a level: step 4).
inline ImageF download_plane(FloatPlane src, PlaneGeometry g) {
  // Exactly up to the last element (the d of a level's last pixel ends the allocation).
  std::vector<float> v(static_cast<std::size_t>(src.pitch) * (g.height - 1) +
                       static_cast<std::size_t>(g.width - 1) * src.step + 1);
  DC_CUDA_OK(cudaMemcpy(v.data(), src.data, v.size() * sizeof(float), cudaMemcpyDeviceToHost));
  ImageF out(g.width, g.height);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) out.at(x, y) = v[static_cast<std::size_t>(y) * src.pitch + x * src.step];
  return out;
}

/// |ref - got| over a plane. NaN in `got` (an unwritten pixel) always counts.
struct PlaneDiff {
  double max_abs = 0;
  long long over = 0;      ///< pixels with |diff| > tol (or NaN)
  long long excluded = 0;  ///< pixels skipped by the mask
  int worst_x = -1, worst_y = -1;
  std::string to_string() const {
    char b[160];
    std::snprintf(b, sizeof b, "max |diff| %.3g at (%d, %d), %lld over tolerance, %lld excluded", max_abs,
                  worst_x, worst_y, over, excluded);
    return b;
  }
};
inline PlaneDiff compare_planes(const ImageF& ref, const ImageF& got, double tol,
                                const std::vector<std::uint8_t>* exclude = nullptr) {
  PlaneDiff d;
  for (int y = 0; y < ref.height(); ++y)
    for (int x = 0; x < ref.width(); ++x) {
      if (exclude && (*exclude)[static_cast<std::size_t>(y) * ref.width() + x]) {
        ++d.excluded;
        continue;
      }
      const float r = ref.at(x, y), g = got.at(x, y);
      const double e = std::isnan(g) || std::isnan(r) ? INFINITY : std::fabs(double(r) - double(g));
      if (e > tol) ++d.over;
      if (e > d.max_abs || d.worst_x < 0) {
        d.max_abs = e;
        d.worst_x = x;
        d.worst_y = y;
      }
    }
  return d;
}

/// 8-bit images: histogram of |ref - got| (0, 1, more).
struct ByteDiff {
  long long equal = 0, off_by_one = 0, more = 0;
  int max_abs = 0;
  int worst_x = -1, worst_y = -1;
  std::string to_string() const {
    char b[160];
    std::snprintf(b, sizeof b, "%lld equal, %lld off by 1, %lld off by more (max %d at (%d, %d))", equal,
                  off_by_one, more, max_abs, worst_x, worst_y);
    return b;
  }
};
inline ByteDiff compare_bytes(ImageView<const std::uint8_t> ref, ImageView<const std::uint8_t> got) {
  ByteDiff d;
  for (int y = 0; y < ref.height; ++y)
    for (int x = 0; x < ref.width * ref.channels; ++x) {
      const int e = std::abs(int(ref.row(y)[x]) - int(got.row(y)[x]));
      if (e == 0) ++d.equal;
      else if (e == 1) ++d.off_by_one;
      else ++d.more;
      if (e > d.max_abs) {
        d.max_abs = e;
        d.worst_x = x / ref.channels;
        d.worst_y = y;
      }
    }
  return d;
}

// --- Deterministic inputs -----------------------------------------------------

/// Textured blocks of colour with noise: edges of every orientation, smooth
/// gradients, saturated and dark regions.
inline ImageU8 pattern_rgb(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-18, 18);
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int cell = (x / 23 + y / 17 + (x + y) / 41) % 4;
      const int base[4][3] = {{200, 40, 30}, {30, 160, 70}, {60, 80, 220}, {235, 230, 210}};
      for (int c = 0; c < 3; ++c) {
        const int grad = (c == 2 ? x : y) * 60 / std::max(1, c == 2 ? w : h);
        img.at(x, y, c) = static_cast<std::uint8_t>(std::clamp(base[cell][c] - 30 + grad + noise(rng), 0, 255));
      }
    }
  return img;
}

/// Uniform random bytes (the hardest case for the range weights).
inline ImageU8 noise_rgb(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w * 3; ++x) img.row(y)[x] = static_cast<std::uint8_t>(rng() & 0xFF);
  return img;
}

/// Piecewise-planar disparity in px (layers 6..60 px, their edges a few px off the
/// image pattern's), a `missing` fraction of pixels missing at random, plus
/// missing bands (stereo shadows) wide enough to need coarse levels to fill.
/// Missing values use every sentinel the input may carry (-1, other negatives,
/// NaN, +-inf).
inline ImageF layered_disparity(int w, int h, unsigned seed, float missing, bool bands = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const float sentinels[5] = {-1.0f, -7.5f, NAN, INFINITY, -INFINITY};
  ImageF d(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int cell = ((x + 3) / 23 + y / 17 + (x + y + 2) / 41) % 4;
      float v = 6.0f + 14.0f * cell + 0.01f * x + 0.02f * y;
      if (bands && (x % 97) >= 80 && (x % 97) < 80 + std::max(1, 1 + (y % 13))) v = -1.0f;
      if (u(rng) < missing) v = sentinels[rng() % 5];
      d.at(x, y) = v;
    }
  return d;
}

inline ImageF all_missing_disparity(int w, int h) {
  ImageF d(w, h);
  d.fill(-1.0f);
  return d;
}

/// A copy of `src` in a view whose rows are `extra` elements longer than needed
/// (pitch != width on purpose), the padding filled with `pad`.
template <typename T>
Image<T> padded_copy(const Image<T>& src, int extra_pixels, T pad) {
  Image<T> out(src.width() + extra_pixels, src.height(), src.channels());
  out.fill(pad);
  for (int y = 0; y < src.height(); ++y)
    std::memcpy(out.row(y), src.row(y), sizeof(T) * src.width() * src.channels());
  return out;
}
template <typename T>
ImageView<T> crop_view(Image<T>& img, int w, int h) {
  return {img.data(), w, h, img.channels(), img.stride()};
}

}  // namespace depthcue::cuda::test
