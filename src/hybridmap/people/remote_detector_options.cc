#include "hybridmap/people/remote_detector_options.h"

#include <fmt/format.h>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {

Status RemoteDetectorOptions::Validate() const {
  if (host.empty()) return InvalidArgumentError("host is empty");
  if (port < 1 || port > 65535)
    return InvalidArgumentError(fmt::format("port must be in [1, 65535], got {}", port));
  if (timeout_ms < 1) return InvalidArgumentError("timeout_ms must be positive");
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return InvalidArgumentError(
        fmt::format("jpeg_quality must be in [1, 100], got {}", jpeg_quality));
  if (!(min_keypoint_score >= 0.0 && min_keypoint_score <= 1.0))
    return InvalidArgumentError("min_keypoint_score must be in [0, 1]");
  if (image_encoding != "jpeg" && image_encoding != "raw")
    return InvalidArgumentError("image_encoding must be jpeg or raw, got '" + image_encoding + "'");
  if (retry_after_ms < 0) return InvalidArgumentError("retry_after_ms must be >= 0");
  HM_RETURN_IF_ERROR(ParseKeypointSet(keypoint_set).status().WithContext("keypoint_set"));
  return Status::Ok();
}

}  // namespace hybridmap::people
