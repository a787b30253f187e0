// depthcue: image buffers and views.
//
// An image is `height` rows of `width` pixels of `channels` interleaved values of
// type T; rows are `stride` elements apart (stride >= width * channels, so a view
// can address a padded buffer or a sub-rectangle). Views borrow, Image owns.
//
// Thread-safety: Image and ImageView are value types; concurrent reads are safe,
// concurrent writes to the same pixels are not.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <utility>

#include "depthcue/status.h"

namespace depthcue {

template <typename T>
struct ImageView {
  T* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 1;
  std::ptrdiff_t stride = 0;  ///< elements (not bytes) from one row to the next

  ImageView() = default;
  ImageView(T* d, int w, int h, int c, std::ptrdiff_t s)
      : data(d), width(w), height(h), channels(c), stride(s) {}
  /// A const view of a mutable one.
  template <typename U, typename = std::enable_if_t<std::is_same_v<const U, T>>>
  ImageView(const ImageView<U>& o)  // NOLINT: implicit on purpose
      : data(o.data), width(o.width), height(o.height), channels(o.channels), stride(o.stride) {}

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  T* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  T& at(int x, int y, int c = 0) const { return row(y)[static_cast<std::ptrdiff_t>(x) * channels + c]; }
  bool same_size(int w, int h) const { return width == w && height == h; }
};

/// An owning image with row padding so that every row starts 64-byte aligned.
template <typename T>
class Image {
 public:
  Image() = default;
  Image(int width, int height, int channels = 1) { resize(width, height, channels); }

  /// Reallocates only when the size grows beyond the current capacity; the
  /// content is then undefined. Returns true if memory was (re)allocated.
  bool resize(int width, int height, int channels = 1) {
    if (width < 0 || height < 0 || channels <= 0)
      throw Error(StatusCode::kInvalidArgument, "image size must be non-negative");
    const std::ptrdiff_t row_elems = static_cast<std::ptrdiff_t>(width) * channels;
    const std::ptrdiff_t align = 64 / static_cast<std::ptrdiff_t>(sizeof(T)) > 0
                                     ? 64 / static_cast<std::ptrdiff_t>(sizeof(T)) : 1;
    const std::ptrdiff_t stride = (row_elems + align - 1) / align * align;
    const std::size_t need = static_cast<std::size_t>(stride) * static_cast<std::size_t>(height);
    width_ = width;
    height_ = height;
    channels_ = channels;
    stride_ = stride;
    if (need <= capacity_) return false;
    data_.reset(static_cast<T*>(::operator new[](need * sizeof(T), std::align_val_t(64))));
    capacity_ = need;
    return true;
  }
  void fill(T value) {
    for (int y = 0; y < height_; ++y) {
      T* r = row(y);
      for (std::ptrdiff_t i = 0; i < static_cast<std::ptrdiff_t>(width_) * channels_; ++i) r[i] = value;
    }
  }

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  std::ptrdiff_t stride() const { return stride_; }
  bool empty() const { return width_ == 0 || height_ == 0; }
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  T* row(int y) { return data_.get() + static_cast<std::ptrdiff_t>(y) * stride_; }
  const T* row(int y) const { return data_.get() + static_cast<std::ptrdiff_t>(y) * stride_; }
  T& at(int x, int y, int c = 0) { return row(y)[static_cast<std::ptrdiff_t>(x) * channels_ + c]; }
  const T& at(int x, int y, int c = 0) const { return row(y)[static_cast<std::ptrdiff_t>(x) * channels_ + c]; }

  ImageView<T> view() { return {data_.get(), width_, height_, channels_, stride_}; }
  ImageView<const T> view() const { return {data_.get(), width_, height_, channels_, stride_}; }
  ImageView<const T> cview() const { return view(); }

  /// Deep copy of any view with the same channel count.
  static Image copy_of(ImageView<const T> v) {
    Image img(v.width, v.height, v.channels);
    for (int y = 0; y < v.height; ++y)
      std::memcpy(img.row(y), v.row(y), sizeof(T) * static_cast<std::size_t>(v.width) * v.channels);
    return img;
  }

 private:
  struct AlignedDelete {
    void operator()(T* p) const { ::operator delete[](p, std::align_val_t(64)); }
  };
  std::unique_ptr<T, AlignedDelete> data_;
  std::size_t capacity_ = 0;
  int width_ = 0;
  int height_ = 0;
  int channels_ = 1;
  std::ptrdiff_t stride_ = 0;
};

using ImageU8 = Image<std::uint8_t>;
using ImageF = Image<float>;

}  // namespace depthcue
