#pragma once
/// The options of a skeleton detector in another process (net/remote_detector.h), here so that
/// the pipeline's options can name them without depending on the network code.

#include <string>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"

namespace hybridmap::people {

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
    v("port", port, "its port", config::Range{1, 65535});
    v("timeout_ms", timeout_ms, "connection and answer timeout (ms)");
    v("access_token", access_token, "token the service expects (empty: none)");
    v("keypoint_set", keypoint_set, "keypoint set of the world skeletons it returns");
    v("send_depth", send_depth, "send the frame's depth image when there is one");
    v("image_encoding", image_encoding, "colour image sent as jpeg or raw (exact, larger)",
      config::OneOf{"jpeg, raw"});
    v("jpeg_quality", jpeg_quality, "JPEG quality of the colour image sent (1-100)",
      config::Range{1, 100});
    v("place_2d_people", place_2d_people, "place people returned without world keypoints");
    v("min_keypoint_score", min_keypoint_score, "keypoints below do not place a 2D person",
      config::Range{0.0, 1.0});
    v("retry_after_ms", retry_after_ms, "after a failed connection, wait this long (ms)");
  }
  Status Validate() const;
};

}  // namespace hybridmap::people
