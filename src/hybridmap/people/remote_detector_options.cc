#include "hybridmap/people/remote_detector_options.h"

#include <fmt/format.h>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {

Status RemoteDetectorOptions::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this));
  if (host.empty()) return InvalidArgumentError("host is empty");
  if (timeout_ms < 1) return InvalidArgumentError("timeout_ms must be positive");
  if (retry_after_ms < 0) return InvalidArgumentError("retry_after_ms must be >= 0");
  HM_RETURN_IF_ERROR(ParseKeypointSet(keypoint_set).status().WithContext("keypoint_set"));
  return Status::Ok();
}

}  // namespace hybridmap::people
