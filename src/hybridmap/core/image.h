#pragma once
/// Typed images. Pixels are stored row-major, (x, y) = (column, row), origin at the top-left.
/// DepthImage: float metres, 0 = invalid (never NaN). ColorImage: 8-bit RGB (not BGR).
/// Mask: 8-bit, 0 or 255.

#include <algorithm>
#include <cstdint>
#include <vector>

#include "hybridmap/core/check.h"

namespace hybridmap {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

template <typename T>
class Image {
 public:
  using Pixel = T;
  Image() = default;
  Image(int width, int height, const T& fill = T{})
      : width_(width), height_(height), data_(static_cast<size_t>(width) * height, fill) {
    HM_CHECK(width >= 0 && height >= 0) << width << "x" << height;
  }

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return data_.empty(); }
  size_t size() const { return data_.size(); }
  bool Contains(int x, int y) const { return x >= 0 && y >= 0 && x < width_ && y < height_; }

  T& operator()(int x, int y) { return data_[static_cast<size_t>(y) * width_ + x]; }
  const T& operator()(int x, int y) const { return data_[static_cast<size_t>(y) * width_ + x]; }
  T* Row(int y) { return data_.data() + static_cast<size_t>(y) * width_; }
  const T* Row(int y) const { return data_.data() + static_cast<size_t>(y) * width_; }
  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  void Fill(const T& value) { std::fill(data_.begin(), data_.end(), value); }

  friend bool operator==(const Image&, const Image&) = default;

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<T> data_;
};

using DepthImage = Image<float>;
using ColorImage = Image<Rgb8>;
using Mask = Image<std::uint8_t>;

inline constexpr std::uint8_t kMaskOn = 255;

/// Nearest-neighbour resampling between two images of the same view: the index, in an axis of
/// `to_size` pixels, of the pixel holding the centre of pixel `i` of an axis of `from_size`.
inline int NearestIndex(int i, int from_size, int to_size) {
  return std::clamp(static_cast<int>((i + 0.5) * to_size / from_size), 0, to_size - 1);
}

/// Number of pixels with a valid (non-zero) depth.
inline size_t CountValid(const DepthImage& depth) {
  size_t n = 0;
  for (size_t i = 0; i < depth.size(); ++i) n += depth.data()[i] > 0.0f;
  return n;
}

}  // namespace hybridmap
