#include "hybridmap/core/camera.h"

#include <fmt/format.h>

#include <cmath>

namespace hybridmap {

Status PinholeCamera::Validate() const {
  if (width <= 0 || height <= 0) {
    return InvalidArgumentError(fmt::format("camera size {}x{} is not positive", width, height));
  }
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    return InvalidArgumentError(
        fmt::format("camera focal lengths fx={} fy={} must be positive", fx, fy));
  }
  if (!(cx >= -0.5 && cx <= width - 0.5) || !(cy >= -0.5 && cy <= height - 0.5)) {
    return InvalidArgumentError(fmt::format(
        "camera principal point ({}, {}) lies outside the {}x{} image", cx, cy, width, height));
  }
  return Status::Ok();
}

PinholeCamera PinholeCamera::Scaled(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  PinholeCamera out;
  out.width = new_width;
  out.height = new_height;
  out.fx = fx * sx;
  out.fy = fy * sy;
  // Pixel centres: continuous coordinate x + 0.5 scales linearly.
  out.cx = (cx + 0.5) * sx - 0.5;
  out.cy = (cy + 0.5) * sy - 0.5;
  return out;
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

std::string PinholeCamera::ToString() const {
  return fmt::format("{}x{} fx={:.3f} fy={:.3f} cx={:.3f} cy={:.3f}", width, height, fx, fy, cx,
                     cy);
}

}  // namespace hybridmap
