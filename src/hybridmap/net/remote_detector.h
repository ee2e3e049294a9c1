#pragma once
/// A SkeletonDetector that asks a detector service in another process (net/detector_protocol.h,
/// docs/protocol.md "Remote detectors"), and the factory that makes any detector: "remote" here,
/// every other type by people::MakeSkeletonDetector.

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "hybridmap/net/message_channel.h"
#include "hybridmap/people/remote_detector_options.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::net {

/// Its options live with the people (the pipeline's options name them without the network).
using RemoteDetectorOptions = people::RemoteDetectorOptions;

class RemoteSkeletonDetector final : public people::SkeletonDetector {
 public:
  /// Options must be valid. Connects on the first Detect (and again after any failure).
  explicit RemoteSkeletonDetector(const RemoteDetectorOptions& options);
  /// Thread-safe: one request at a time on the one connection.
  StatusOr<std::vector<people::DetectedPerson>> Detect(
      const people::DetectorFrame& frame) const override;
  people::KeypointSetId keypoint_set() const override { return keypoint_set_; }

 private:
  Status Connect(const people::DetectorFrame& frame, bool with_depth) const;
  StatusOr<std::vector<people::DetectedPerson>> Ask(const people::DetectorFrame& frame,
                                                    bool with_depth) const;

  RemoteDetectorOptions options_;
  people::KeypointSetId keypoint_set_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<MessageChannel> channel_;  // guarded by mutex_
  mutable PinholeCamera hello_camera_;               // guarded by mutex_
  mutable bool hello_depth_ = false, hello_floor_ = false;
  mutable std::uint64_t sequence_ = 0;
  mutable std::optional<std::chrono::steady_clock::time_point> failed_at_;
  mutable Status last_failure_;
};

/// The detector `options.type`: "remote" (a RemoteSkeletonDetector with `remote`), else
/// people::MakeSkeletonDetector(options).
StatusOr<std::unique_ptr<people::SkeletonDetector>> MakeSkeletonDetector(
    const people::SkeletonDetectorOptions& options, const RemoteDetectorOptions& remote);

}  // namespace hybridmap::net
