#include "hybridmap/client/replay.h"

#include <fmt/format.h>

#include <thread>

#include "hybridmap/core/log.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/net/legacy_protocol.h"
#include "hybridmap/net/wire_frame.h"

namespace hybridmap {

namespace native = net::native;
namespace legacy = net::legacy;
using std::chrono::milliseconds;

Status ReplayOptions::Validate() const {
  if (protocol != "native" && protocol != "original") {
    return InvalidArgumentError("protocol '" + protocol + "' is neither native nor original");
  }
  if (rate != "acked" && rate != "fps" && rate != "recorded") {
    return InvalidArgumentError("rate '" + rate + "' is not one of acked, fps, recorded");
  }
  if (!(fps > 0 && fps <= 1000))
    return InvalidArgumentError(fmt::format("fps {} must be in (0, 1000]", fps));
  if (port < 1 || port > 65535)
    return InvalidArgumentError(fmt::format("port {} must be in 1..65535", port));
  if (max_in_flight < 1 || max_in_flight > 16) {
    return InvalidArgumentError(fmt::format("max_in_flight {} must be in 1..16", max_in_flight));
  }
  if (first_frame < 0 || max_frames < 0 || frame_stride < 1) {
    return InvalidArgumentError("first_frame and max_frames must be >= 0 and frame_stride >= 1");
  }
  if (jpeg_quality < 0 || jpeg_quality > 100)
    return InvalidArgumentError("jpeg_quality must be in 0..100 (0: raw, lossless)");
  if (jpeg_quality == 0 && protocol != "native")
    return InvalidArgumentError("jpeg_quality 0 (raw colour) needs the native protocol");
  return Status::Ok();
}

StatusOr<std::unique_ptr<NativeClient>> NativeClient::Connect(const std::string& host, int port,
                                                              const native::Hello& hello,
                                                              milliseconds timeout) {
  HM_ASSIGN_OR_RETURN(auto tcp, net::TcpConnection::Connect(host, port, timeout));
  auto client = std::unique_ptr<NativeClient>(new NativeClient(std::move(tcp), timeout));
  HM_RETURN_IF_ERROR(
      client->channel_.Send(native::MessageType::kHello, native::EncodeHello(hello), timeout));
  HM_ASSIGN_OR_RETURN(native::Message reply, client->channel_.Receive(timeout));
  if (reply.type != native::MessageType::kHelloAck)
    return InternalError("the server did not answer Hello with HelloAck");
  HM_ASSIGN_OR_RETURN(native::HelloAck ack, native::DecodeHelloAck(reply.payload));
  client->session_id_ = ack.session_id;
  client->max_in_flight_ = ack.max_in_flight;
  return client;
}

Status NativeClient::ReadAck() {
  HM_ASSIGN_OR_RETURN(native::Message m, channel_.Receive(timeout_));
  if (m.type != native::MessageType::kFrameAck) {
    return InternalError(
        fmt::format("expected a frame ack, got message type {}", static_cast<int>(m.type)));
  }
  HM_ASSIGN_OR_RETURN(native::FrameAck ack, native::DecodeFrameAck(m.payload));
  --in_flight_;
  switch (ack.result) {
    case native::FrameResult::kQueued:
      ++queued_;
      break;
    case native::FrameResult::kDropped:
      ++dropped_;
      break;
    case native::FrameResult::kRejected:
      ++rejected_;
      if (rejected_ == 1) HM_LOG_WARN("the server rejected frame {}: {}", ack.sequence, ack.reason);
      break;
  }
  return Status::Ok();
}

Status NativeClient::Send(const net::WireFrame& frame) {
  while (in_flight_ >= max_in_flight_) HM_RETURN_IF_ERROR(ReadAck());
  native::FramePayload p;
  p.sequence = next_sequence_++;
  p.frame = frame;
  HM_RETURN_IF_ERROR(channel_.Send(native::MessageType::kFrame, native::EncodeFrame(p), timeout_));
  ++in_flight_;
  return Status::Ok();
}

StatusOr<native::EndAck> NativeClient::Finish() {
  while (in_flight_ > 0) HM_RETURN_IF_ERROR(ReadAck());
  HM_RETURN_IF_ERROR(channel_.Send(native::MessageType::kEndOfStream, {}, timeout_));
  HM_ASSIGN_OR_RETURN(native::Message m, channel_.Receive(timeout_));
  if (m.type != native::MessageType::kEndAck)
    return InternalError("the server did not answer end of stream");
  return native::DecodeEndAck(m.payload);
}

StatusOr<ReplayResult> Replay(const FrameSource& source, const ReplayOptions& options,
                              const std::function<void(int, int)>& progress) {
  HM_RETURN_IF_ERROR(options.Validate());
  std::vector<int> positions;
  for (int i = options.first_frame; i < source.size(); i += options.frame_stride) {
    if (options.max_frames > 0 && static_cast<int>(positions.size()) >= options.max_frames) break;
    positions.push_back(i);
  }
  if (positions.empty())
    return InvalidArgumentError("no frames selected from '" + source.name() + "'");
  HM_ASSIGN_OR_RETURN(Frame first, source.Read(positions[0]));
  net::SessionCalibration calibration;
  calibration.color_camera = first.color_camera;
  const bool depth = options.send_depth && source.has_depth() && first.depth.has_value();
  if (depth) calibration.depth_camera = first.depth_camera;
  const milliseconds timeout(options.timeout_ms);

  std::unique_ptr<NativeClient> native_client;
  std::unique_ptr<net::TcpConnection> legacy_tcp;
  ReplayResult result;
  if (options.protocol == "native") {
    native::Hello hello;
    hello.client_name = options.client_name;
    hello.access_token = options.access_token;
    hello.calibration = calibration;
    hello.max_in_flight = static_cast<std::uint16_t>(options.max_in_flight);
    hello.gravity_aligned = options.gravity_aligned;
    HM_ASSIGN_OR_RETURN(native_client,
                        NativeClient::Connect(options.host, options.port, hello, timeout));
    result.session_id = native_client->session_id();
  } else {
    HM_ASSIGN_OR_RETURN(legacy_tcp,
                        net::TcpConnection::Connect(options.host, options.port, timeout));
    HM_RETURN_IF_ERROR(legacy_tcp->WriteAll(legacy::EncodeCalibration(calibration), timeout));
    std::array<std::uint8_t, legacy::kAckBytes> ack;
    HM_RETURN_IF_ERROR(legacy_tcp->ReadExact(ack, timeout));
    HM_RETURN_IF_ERROR(legacy::DecodeAck(ack));
  }

  const Stopwatch watch;
  const double t0 = first.timestamp_s;
  std::vector<std::uint8_t> header;
  for (size_t k = 0; k < positions.size(); ++k) {
    HM_ASSIGN_OR_RETURN(Frame frame, k == 0 ? StatusOr<Frame>(first) : source.Read(positions[k]));
    if (!depth) frame.depth.reset();
    // Pace: the frame's due time from the start.
    double due_s = 0;
    if (options.rate == "fps") due_s = k / options.fps;
    if (options.rate == "recorded") due_s = frame.timestamp_s - t0;
    const double wait_s = due_s - watch.ElapsedS();
    if (options.rate != "acked" && wait_s > 0)
      std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
    HM_ASSIGN_OR_RETURN(net::WireFrame wire, net::EncodeWireFrame(frame, options.jpeg_quality));
    if (native_client) {
      HM_RETURN_IF_ERROR(native_client->Send(wire));
    } else {
      if (wire.depth_bytes.empty() && calibration.depth_camera.has_value()) {
        HM_ASSIGN_OR_RETURN(wire.depth_bytes,
                            EncodePng16(DepthImage(calibration.depth_camera->width,
                                                   calibration.depth_camera->height, 0.0f)));
      }
      HM_ASSIGN_OR_RETURN(std::vector<std::uint8_t> message,
                          legacy::EncodeFrame(wire, calibration, &header));
      HM_RETURN_IF_ERROR(legacy_tcp->WriteAll(header, timeout));
      HM_RETURN_IF_ERROR(legacy_tcp->WriteAll(message, timeout));
      std::array<std::uint8_t, legacy::kAckBytes> ack;
      HM_RETURN_IF_ERROR(legacy_tcp->ReadExact(ack, timeout));
      HM_RETURN_IF_ERROR(legacy::DecodeAck(ack));
      ++result.frames_queued;
    }
    ++result.frames_sent;
    if (progress) progress(result.frames_sent, static_cast<int>(positions.size()));
  }
  if (native_client) {
    HM_ASSIGN_OR_RETURN(native::EndAck end, native_client->Finish());
    result.frames_queued = native_client->queued();
    result.frames_dropped = native_client->dropped();
    result.frames_rejected = native_client->rejected();
    result.server_received = end.frames_received;
    result.server_fused = end.frames_fused;
    result.server_rejected = end.frames_rejected;
  }
  result.elapsed_s = watch.ElapsedS();
  return result;
}

}  // namespace hybridmap
