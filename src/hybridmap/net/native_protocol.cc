#include "hybridmap/net/native_protocol.h"

#include <fmt/format.h>

#include <cmath>

#include "hybridmap/net/byte_io.h"

namespace hybridmap::net::native {

bool IsKnownType(std::uint16_t type) { return type >= 1 && type <= 15; }

StatusOr<Header> DecodeHeader(std::span<const std::uint8_t> bytes, const ProtocolLimits& limits) {
  ByteReader r(bytes);
  std::uint32_t magic = 0, length = 0;
  std::uint16_t version = 0, type = 0;
  HM_RETURN_IF_ERROR(r.Get("header magic", &magic));
  HM_RETURN_IF_ERROR(r.Get("header version", &version));
  HM_RETURN_IF_ERROR(r.Get("header type", &type));
  HM_RETURN_IF_ERROR(r.Get("header length", &length));
  if (magic != kMagic) {
    return InvalidArgumentError(
        fmt::format("bad magic 0x{:08x} (expected \"HMAP\"): not a hybridmap client", magic));
  }
  if (version != kVersion) {  // Unimplemented: answered with ErrorCode::kUnsupportedVersion
    return UnimplementedError(fmt::format(
        "protocol version {} is not supported (this server speaks {})", version, kVersion));
  }
  if (!IsKnownType(type)) return InvalidArgumentError(fmt::format("unknown message type {}", type));
  if (length > limits.max_message_bytes) {
    return InvalidArgumentError(
        fmt::format("message of type {} announces {} bytes, more than the limit of {}", type,
                    length, limits.max_message_bytes));
  }
  return Header{static_cast<MessageType>(type), length};
}

std::vector<std::uint8_t> EncodeMessage(MessageType type, std::span<const std::uint8_t> payload) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + payload.size());
  ByteWriter w(&out);
  w.Put(kMagic);
  w.Put(kVersion);
  w.Put(static_cast<std::uint16_t>(type));
  w.Put(static_cast<std::uint32_t>(payload.size()));
  w.PutBytes(payload);
  return out;
}

void MessageFramer::Feed(std::span<const std::uint8_t> bytes) {
  if (!error_.ok()) return;
  // Compact before growing, so the buffer never holds more than one message and a header.
  if (start_ > 0 && start_ == buffer_.size()) {
    buffer_.clear();
    start_ = 0;
  } else if (start_ > (1u << 16) && start_ > buffer_.size() / 2) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

StatusOr<std::optional<Message>> MessageFramer::Next() {
  if (!error_.ok()) return error_;
  if (buffered() < kHeaderBytes) return std::optional<Message>();
  const std::span<const std::uint8_t> view(buffer_.data() + start_, buffered());
  StatusOr<Header> header = DecodeHeader(view.first(kHeaderBytes), limits_);
  if (!header.ok()) {
    error_ = header.status();
    return error_;
  }
  if (buffered() < kHeaderBytes + header->length) return std::optional<Message>();
  Message m;
  m.type = header->type;
  m.payload.assign(view.begin() + kHeaderBytes, view.begin() + kHeaderBytes + header->length);
  start_ += kHeaderBytes + header->length;
  return std::optional<Message>(std::move(m));
}

namespace {

void PutCamera(ByteWriter& w, const PinholeCamera& c) {
  w.Put<std::int32_t>(c.width);
  w.Put<std::int32_t>(c.height);
  for (double v : {c.fx, c.fy, c.cx, c.cy}) w.Put(v);
}

Status GetCamera(ByteReader& r, const char* what, const ProtocolLimits& limits, PinholeCamera* c) {
  std::int32_t w = 0, h = 0;
  HM_RETURN_IF_ERROR(r.Get(what, &w));
  HM_RETURN_IF_ERROR(r.Get(what, &h));
  for (double* v : {&c->fx, &c->fy, &c->cx, &c->cy}) HM_RETURN_IF_ERROR(r.Get(what, v));
  if (w <= 0 || h <= 0 || w > limits.max_image_side_px || h > limits.max_image_side_px) {
    return InvalidArgumentError(
        fmt::format("{} size {}x{} is outside 1..{} pixels", what, w, h, limits.max_image_side_px));
  }
  c->width = w;
  c->height = h;
  return c->Validate().WithContext(what);
}

Status GetImage(ByteReader& r, const char* what, const ProtocolLimits& limits, bool allow_empty,
                ImageEncoding* encoding, std::vector<std::uint8_t>* bytes) {
  std::uint8_t e = 0;
  std::uint32_t n = 0;
  HM_RETURN_IF_ERROR(r.Get(what, &e));
  HM_RETURN_IF_ERROR(r.Get(what, &n));
  if (e > static_cast<std::uint8_t>(ImageEncoding::kRawU16)) {
    return InvalidArgumentError(fmt::format("{} has unknown encoding {}", what, e));
  }
  if (n == 0 && !allow_empty) return InvalidArgumentError(fmt::format("{} is empty", what));
  if (n > limits.max_message_bytes)
    return InvalidArgumentError(fmt::format("{} of {} bytes exceeds the limit", what, n));
  std::span<const std::uint8_t> view;
  HM_RETURN_IF_ERROR(r.GetBytes(what, n, &view));
  *encoding = static_cast<ImageEncoding>(e);
  bytes->assign(view.begin(), view.end());
  return Status::Ok();
}

}  // namespace

std::vector<std::uint8_t> EncodeHello(const Hello& hello) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.PutString(hello.client_name);
  w.PutString(hello.access_token);
  std::uint8_t flags = 0;
  if (hello.calibration.depth_camera) flags |= kHelloHasDepth;
  if (hello.gravity_aligned) flags |= kHelloGravityAligned;
  w.Put(flags);
  w.Put(hello.max_in_flight);
  PutCamera(w, hello.calibration.color_camera);
  if (hello.calibration.depth_camera) PutCamera(w, *hello.calibration.depth_camera);
  return out;
}

StatusOr<Hello> DecodeHello(std::span<const std::uint8_t> payload, const ProtocolLimits& limits) {
  ByteReader r(payload);
  Hello h;
  HM_RETURN_IF_ERROR(r.GetString("hello client name", limits.max_string_bytes, &h.client_name));
  HM_RETURN_IF_ERROR(r.GetString("hello access token", limits.max_string_bytes, &h.access_token));
  std::uint8_t flags = 0;
  HM_RETURN_IF_ERROR(r.Get("hello flags", &flags));
  if (flags & ~(kHelloHasDepth | kHelloGravityAligned)) {
    return InvalidArgumentError(fmt::format("hello flags 0x{:02x} has unknown bits", flags));
  }
  HM_RETURN_IF_ERROR(r.Get("hello max in flight", &h.max_in_flight));
  if (h.max_in_flight == 0) return InvalidArgumentError("hello max in flight is 0");
  h.gravity_aligned = (flags & kHelloGravityAligned) != 0;
  HM_RETURN_IF_ERROR(GetCamera(r, "hello colour camera", limits, &h.calibration.color_camera));
  if (flags & kHelloHasDepth) {
    PinholeCamera d;
    HM_RETURN_IF_ERROR(GetCamera(r, "hello depth camera", limits, &d));
    h.calibration.depth_camera = d;
  }
  HM_RETURN_IF_ERROR(r.ExpectEnd("hello"));
  return h;
}

std::vector<std::uint8_t> EncodeHelloAck(const HelloAck& ack) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.Put(ack.session_id);
  w.Put(ack.max_in_flight);
  return out;
}

StatusOr<HelloAck> DecodeHelloAck(std::span<const std::uint8_t> payload) {
  ByteReader r(payload);
  HelloAck a;
  HM_RETURN_IF_ERROR(r.Get("hello ack session id", &a.session_id));
  HM_RETURN_IF_ERROR(r.Get("hello ack max in flight", &a.max_in_flight));
  if (a.max_in_flight == 0) return InvalidArgumentError("hello ack max in flight is 0");
  HM_RETURN_IF_ERROR(r.ExpectEnd("hello ack"));
  return a;
}

std::vector<std::uint8_t> EncodeFrame(const FramePayload& p) {
  std::vector<std::uint8_t> out;
  out.reserve(160 + p.frame.color_bytes.size() + p.frame.depth_bytes.size());
  ByteWriter w(&out);
  w.Put(p.sequence);
  w.Put(static_cast<std::int32_t>(p.frame.index));
  w.Put<std::uint8_t>(p.frame.timestamp_s.has_value());
  w.Put(p.frame.timestamp_s.value_or(0.0));
  const Eigen::Matrix4d m = p.frame.world_from_camera.Matrix();
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) w.Put(m(row, col));
  }
  w.Put(static_cast<std::uint8_t>(p.frame.color_encoding));
  w.Put(static_cast<std::uint32_t>(p.frame.color_bytes.size()));
  w.PutBytes(p.frame.color_bytes);
  w.Put(static_cast<std::uint8_t>(p.frame.depth_encoding));
  w.Put(static_cast<std::uint32_t>(p.frame.depth_bytes.size()));
  w.PutBytes(p.frame.depth_bytes);
  return out;
}

StatusOr<FramePayload> DecodeFrame(std::span<const std::uint8_t> payload,
                                   const ProtocolLimits& limits) {
  ByteReader r(payload);
  FramePayload p;
  std::int32_t index = 0;
  std::uint8_t has_timestamp = 0;
  double timestamp = 0;
  HM_RETURN_IF_ERROR(r.Get("frame sequence", &p.sequence));
  HM_RETURN_IF_ERROR(r.Get("frame index", &index));
  HM_RETURN_IF_ERROR(r.Get("frame timestamp flag", &has_timestamp));
  HM_RETURN_IF_ERROR(r.Get("frame timestamp", &timestamp));
  if (has_timestamp > 1) return InvalidArgumentError("frame timestamp flag is neither 0 nor 1");
  if (!std::isfinite(timestamp)) return InvalidArgumentError("frame timestamp is not finite");
  p.frame.index = index;
  if (has_timestamp) p.frame.timestamp_s = timestamp;
  Eigen::Matrix4d m;
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 4; ++col) HM_RETURN_IF_ERROR(r.Get("frame pose", &m(row, col)));
  }
  HM_ASSIGN_OR_RETURN(p.frame.world_from_camera, ValidatePose(m));
  HM_RETURN_IF_ERROR(GetImage(r, "frame colour image", limits, false, &p.frame.color_encoding,
                              &p.frame.color_bytes));
  HM_RETURN_IF_ERROR(GetImage(r, "frame depth image", limits, true, &p.frame.depth_encoding,
                              &p.frame.depth_bytes));
  HM_RETURN_IF_ERROR(r.ExpectEnd("frame"));
  return p;
}

std::vector<std::uint8_t> EncodeFrameAck(const FrameAck& ack) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.Put(ack.sequence);
  w.Put(static_cast<std::uint8_t>(ack.result));
  w.PutString(ack.reason);
  return out;
}

StatusOr<FrameAck> DecodeFrameAck(std::span<const std::uint8_t> payload) {
  ByteReader r(payload);
  FrameAck a;
  std::uint8_t result = 0;
  HM_RETURN_IF_ERROR(r.Get("frame ack sequence", &a.sequence));
  HM_RETURN_IF_ERROR(r.Get("frame ack result", &result));
  if (result > static_cast<std::uint8_t>(FrameResult::kRejected)) {
    return InvalidArgumentError(fmt::format("frame ack result {} is unknown", result));
  }
  a.result = static_cast<FrameResult>(result);
  HM_RETURN_IF_ERROR(r.GetString("frame ack reason", 4096, &a.reason));
  HM_RETURN_IF_ERROR(r.ExpectEnd("frame ack"));
  return a;
}

std::vector<std::uint8_t> EncodeEndAck(const EndAck& ack) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.Put(ack.frames_received);
  w.Put(ack.frames_fused);
  w.Put(ack.frames_dropped);
  w.Put(ack.frames_rejected);
  return out;
}

StatusOr<EndAck> DecodeEndAck(std::span<const std::uint8_t> payload) {
  ByteReader r(payload);
  EndAck a;
  HM_RETURN_IF_ERROR(r.Get("end ack frames received", &a.frames_received));
  HM_RETURN_IF_ERROR(r.Get("end ack frames fused", &a.frames_fused));
  HM_RETURN_IF_ERROR(r.Get("end ack frames dropped", &a.frames_dropped));
  HM_RETURN_IF_ERROR(r.Get("end ack frames rejected", &a.frames_rejected));
  HM_RETURN_IF_ERROR(r.ExpectEnd("end ack"));
  return a;
}

std::vector<std::uint8_t> EncodeError(const ErrorMessage& error) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.Put(static_cast<std::uint16_t>(error.code));
  w.PutString(error.reason);
  return out;
}

StatusOr<ErrorMessage> DecodeError(std::span<const std::uint8_t> payload,
                                   const ProtocolLimits& limits) {
  ByteReader r(payload);
  ErrorMessage e;
  std::uint16_t code = 0;
  HM_RETURN_IF_ERROR(r.Get("error code", &code));
  if (code < 1 || code > static_cast<std::uint16_t>(ErrorCode::kBusy)) {
    return InvalidArgumentError(fmt::format("error code {} is unknown", code));
  }
  e.code = static_cast<ErrorCode>(code);
  HM_RETURN_IF_ERROR(r.GetString("error reason", limits.max_string_bytes, &e.reason));
  HM_RETURN_IF_ERROR(r.ExpectEnd("error"));
  return e;
}

std::vector<std::uint8_t> EncodeSubscribe(std::uint32_t channels) {
  std::vector<std::uint8_t> out;
  ByteWriter(&out).Put(channels);
  return out;
}

StatusOr<std::uint32_t> DecodeSubscribe(std::span<const std::uint8_t> payload) {
  ByteReader r(payload);
  std::uint32_t channels = 0;
  HM_RETURN_IF_ERROR(r.Get("subscribe channels", &channels));
  if (channels & ~(kChannelMesh | kChannelStats | kChannelSkeletons)) {
    return InvalidArgumentError(
        fmt::format("subscribe channels 0x{:x} has unknown bits", channels));
  }
  HM_RETURN_IF_ERROR(r.ExpectEnd("subscribe"));
  return channels;
}

std::vector<std::uint8_t> EncodeMapUpdate(const MapUpdate& update) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.PutString(update.map_name);
  w.Put(update.frames_fused);
  w.Put(static_cast<std::uint32_t>(update.glb.size()));
  w.PutBytes(update.glb);
  return out;
}

StatusOr<MapUpdate> DecodeMapUpdate(std::span<const std::uint8_t> payload,
                                    const ProtocolLimits& limits) {
  ByteReader r(payload);
  MapUpdate u;
  HM_RETURN_IF_ERROR(r.GetString("map update name", limits.max_string_bytes, &u.map_name));
  HM_RETURN_IF_ERROR(r.Get("map update frames fused", &u.frames_fused));
  std::uint32_t n = 0;
  HM_RETURN_IF_ERROR(r.Get("map update mesh size", &n));
  if (n > limits.max_message_bytes) {
    return InvalidArgumentError(fmt::format("map update mesh of {} bytes exceeds the limit", n));
  }
  std::span<const std::uint8_t> glb;
  HM_RETURN_IF_ERROR(r.GetBytes("map update mesh", n, &glb));
  u.glb.assign(glb.begin(), glb.end());
  HM_RETURN_IF_ERROR(r.ExpectEnd("map update"));
  return u;
}

std::vector<std::uint8_t> EncodeText(const std::string& text) {
  std::vector<std::uint8_t> out;
  ByteWriter(&out).PutString(text);
  return out;
}

StatusOr<std::string> DecodeText(std::span<const std::uint8_t> payload, std::uint32_t max_bytes) {
  ByteReader r(payload);
  std::string s;
  HM_RETURN_IF_ERROR(r.GetString("text", max_bytes, &s));
  HM_RETURN_IF_ERROR(r.ExpectEnd("text"));
  return s;
}

}  // namespace hybridmap::net::native
