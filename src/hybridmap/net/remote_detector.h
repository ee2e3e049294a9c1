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
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::net {

struct RemoteDetectorOptions {
  std::string host = "127.0.0.1";
  int port = 7870;
  /// For connecting, and for each answer.
  int timeout_ms = 5000;
  std::string access_token;
  /// The keypoint set of the world skeletons the service returns (what keypoint_set() says).
  std::string keypoint_set = "coco17";
  bool send_depth = true;
  /// "jpeg" (jpeg_quality) or "raw" (uncompressed BGR: exact, for loopback).
  std::string image_encoding = "jpeg";
  int jpeg_quality = 90;
  /// People the service returns without a world skeleton are placed here from their COCO-17
  /// keypoints, as the built-in detectors place them (the depth image, else the floor).
  bool place_2d_people = true;
  double min_keypoint_score = 0.3;
  /// After a failed connection, fail at once for this long before trying again.
  int retry_after_ms = 1000;

  template <typename V>
  void Visit(V& v) {
    v("host", host, "address of the detector service");
    v("port", port, "its port");
    v("timeout_ms", timeout_ms, "connection and answer timeout (ms)");
    v("access_token", access_token, "token the service expects (empty: none)");
    v("keypoint_set", keypoint_set, "keypoint set of the world skeletons it returns");
    v("send_depth", send_depth, "send the frame's depth image when there is one");
    v("image_encoding", image_encoding, "colour image sent as jpeg or raw (exact, larger)");
    v("jpeg_quality", jpeg_quality, "JPEG quality of the colour image sent (1-100)");
    v("place_2d_people", place_2d_people, "place people returned without world keypoints");
    v("min_keypoint_score", min_keypoint_score, "keypoints below do not place a 2D person");
    v("retry_after_ms", retry_after_ms, "after a failed connection, wait this long (ms)");
  }
  Status Validate() const;
};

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
