#include "hybridmap/net/remote_detector.h"

#include <fmt/format.h>

#include "hybridmap/io/image_io.h"
#include "hybridmap/net/detector_protocol.h"

namespace hybridmap::net {

using std::chrono::milliseconds;

RemoteSkeletonDetector::RemoteSkeletonDetector(const RemoteDetectorOptions& options)
    : options_(options), keypoint_set_(*people::ParseKeypointSet(options.keypoint_set)) {}

Status RemoteSkeletonDetector::Connect(const people::DetectorFrame& frame, bool with_depth) const {
  channel_.reset();
  const milliseconds timeout(options_.timeout_ms);
  HM_ASSIGN_OR_RETURN(std::unique_ptr<TcpConnection> tcp,
                      TcpConnection::Connect(options_.host, options_.port, timeout));
  auto channel = std::make_unique<MessageChannel>(std::move(tcp), ProtocolLimits());
  native::Hello hello;
  hello.client_name = "hybridmap-remote-detector";
  hello.access_token = options_.access_token;
  hello.calibration.color_camera = frame.camera;
  if (with_depth) hello.calibration.depth_camera = frame.camera;
  hello.gravity_aligned = frame.floor_known;
  hello.max_in_flight = 1;
  HM_RETURN_IF_ERROR(
      channel->Send(native::MessageType::kHello, native::EncodeHello(hello), timeout));
  HM_ASSIGN_OR_RETURN(native::Message reply, channel->Receive(timeout));
  if (reply.type != native::MessageType::kHelloAck) {
    return InternalError(fmt::format("the service answered Hello with message type {}",
                                     static_cast<int>(reply.type)));
  }
  HM_RETURN_IF_ERROR(native::DecodeHelloAck(reply.payload).status());
  channel_ = std::move(channel);
  hello_camera_ = frame.camera;
  hello_depth_ = with_depth;
  hello_floor_ = frame.floor_known;
  return Status::Ok();
}

StatusOr<std::vector<people::DetectedPerson>> RemoteSkeletonDetector::Ask(
    const people::DetectorFrame& frame, bool with_depth) const {
  if (channel_ == nullptr || !(hello_camera_ == frame.camera) || hello_depth_ != with_depth ||
      hello_floor_ != frame.floor_known) {
    HM_RETURN_IF_ERROR(Connect(frame, with_depth));
  }
  native::FramePayload request;
  request.sequence = ++sequence_;
  request.frame.index = static_cast<int>(request.sequence);
  request.frame.world_from_camera = frame.world_from_camera;
  if (options_.image_encoding == "raw") {
    request.frame.color_encoding = ImageEncoding::kRawBgr;
    request.frame.color_bytes = EncodeRawBgr(*frame.color);
  } else {
    request.frame.color_encoding = ImageEncoding::kJpeg;
    HM_ASSIGN_OR_RETURN(request.frame.color_bytes, EncodeJpeg(*frame.color, options_.jpeg_quality));
  }
  if (with_depth) {
    request.frame.depth_encoding = ImageEncoding::kPng;
    HM_ASSIGN_OR_RETURN(request.frame.depth_bytes, EncodePng16(*frame.depth));
  }
  const milliseconds timeout(options_.timeout_ms);
  HM_RETURN_IF_ERROR(
      channel_->Send(native::MessageType::kDetect, native::EncodeFrame(request), timeout));
  HM_ASSIGN_OR_RETURN(native::Message reply, channel_->Receive(timeout));
  if (reply.type != native::MessageType::kDetections) {
    return InternalError(fmt::format("the service answered Detect with message type {}",
                                     static_cast<int>(reply.type)));
  }
  HM_ASSIGN_OR_RETURN(Detections d, DecodeDetections(reply.payload, channel_->limits()));
  if (d.sequence != request.sequence) {
    return InternalError(fmt::format("the service answered request {} for request {}", d.sequence,
                                     request.sequence));
  }
  for (people::DetectedPerson& p : d.people) {
    if (p.world || !options_.place_2d_people ||
        p.image.keypoint_set != people::KeypointSetId::kCoco17) {
      continue;
    }
    // As the built-in detectors place people (a depth image of another size is not used).
    const bool depth_fits = frame.depth != nullptr &&
                            frame.depth->width() == frame.color->width() &&
                            frame.depth->height() == frame.color->height();
    p.world = people::PlaceCoco17(p.image, frame.camera, frame.world_from_camera,
                                  depth_fits ? frame.depth : nullptr, frame.floor_known,
                                  options_.min_keypoint_score);
  }
  return std::move(d.people);
}

StatusOr<std::vector<people::DetectedPerson>> RemoteSkeletonDetector::Detect(
    const people::DetectorFrame& frame) const {
  if (frame.color == nullptr) return InvalidArgumentError("detector frame without colour");
  const bool with_depth = options_.send_depth && frame.depth != nullptr &&
                          frame.depth->width() == frame.color->width() &&
                          frame.depth->height() == frame.color->height();
  const std::string where = fmt::format("remote detector {}:{}", options_.host, options_.port);
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (channel_ == nullptr && failed_at_ &&
      now - *failed_at_ < milliseconds(options_.retry_after_ms)) {
    return FailedPreconditionError(where + ": not reachable (" + last_failure_.ToString() + ")");
  }
  StatusOr<std::vector<people::DetectedPerson>> found = Ask(frame, with_depth);
  if (!found.ok()) {
    channel_.reset();  // a fresh connection (and Hello) next time
    failed_at_ = now;
    last_failure_ = found.status();
    return found.status().WithContext(where);
  }
  failed_at_.reset();
  return found;
}

StatusOr<std::unique_ptr<people::SkeletonDetector>> MakeSkeletonDetector(
    const people::SkeletonDetectorOptions& options, const RemoteDetectorOptions& remote) {
  if (options.type == "remote") {
    HM_RETURN_IF_ERROR(remote.Validate().WithContext("remote detector options"));
    return std::unique_ptr<people::SkeletonDetector>(new RemoteSkeletonDetector(remote));
  }
  return people::MakeSkeletonDetector(options);
}

}  // namespace hybridmap::net
