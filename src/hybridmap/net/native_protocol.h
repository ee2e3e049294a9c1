#pragma once
/// hybridmap's native protocol: framed, versioned messages over TCP (docs/protocol.md).
/// Every message is a 12-byte header, then `length` payload bytes:
///   u32 magic "HMAP" (bytes 48 4D 41 50) | u16 version (1) | u16 type | u32 length
/// All integers little-endian, floats IEEE 754. The header is checked (magic, version, known
/// type, length within the limit) before the payload is buffered, so a malformed or oversized
/// message costs nothing and closes only its own connection.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hybridmap/net/wire_frame.h"

namespace hybridmap::net::native {

inline constexpr std::uint32_t kMagic = 0x50414D48;  // "HMAP" on the wire
inline constexpr std::uint16_t kVersion = 1;
inline constexpr size_t kHeaderBytes = 12;
inline constexpr int kDefaultPort = 7860;

enum class MessageType : std::uint16_t {
  kHello = 1,        // client -> server: name, access token, calibration, capabilities
  kHelloAck = 2,     // server -> client: session id, frames allowed in flight
  kFrame = 3,        // client -> server: one frame
  kFrameAck = 4,     // server -> client: frame sequence number and what became of it
  kEndOfStream = 5,  // client -> server: no more frames; the server fuses what is queued
  kEndAck = 6,       // server -> client: counts, after everything queued was fused
  kError = 7,        // either way: code and reason; the sender closes the connection
  kSubscribe = 8,    // viewer -> server: channels wanted
  kSave = 9,         // client -> server: save the session's outputs now
  kSaveAck = 10,     // server -> client: where they went
  kMapUpdate = 11,   // server -> subscriber: mesh of the session's map
  kStats = 12,       // server -> subscriber: statistics as JSON text
  kSkeletons = 13,   // server -> subscriber: a session's latest world-space skeletons, JSON text
  kDetect = 14,      // client -> detector service: a frame (Frame payload) to find people in
  kDetections = 15,  // detector service -> client: u64 sequence | the people found, JSON text
};
bool IsKnownType(std::uint16_t type);

struct Header {
  MessageType type;
  std::uint32_t length;
};

struct Message {
  MessageType type;
  std::vector<std::uint8_t> payload;
};

/// The header of a message; fails on a wrong magic, version or type or an oversized length.
StatusOr<Header> DecodeHeader(std::span<const std::uint8_t> bytes, const ProtocolLimits& limits);
/// Header + payload.
std::vector<std::uint8_t> EncodeMessage(MessageType type, std::span<const std::uint8_t> payload);

/// Incremental decoder of a byte stream into messages. Not thread-safe.
class MessageFramer {
 public:
  explicit MessageFramer(const ProtocolLimits& limits) : limits_(limits) {}
  /// Appends received bytes.
  void Feed(std::span<const std::uint8_t> bytes);
  /// The next complete message, nothing yet (empty optional), or the error that must close the
  /// connection. After an error every later call returns it again.
  StatusOr<std::optional<Message>> Next();
  /// Bytes buffered but not yet returned.
  size_t buffered() const { return buffer_.size() - start_; }

 private:
  ProtocolLimits limits_;
  std::vector<std::uint8_t> buffer_;
  size_t start_ = 0;
  Status error_;
};

inline constexpr std::uint8_t kHelloHasDepth = 1;
inline constexpr std::uint8_t kHelloGravityAligned = 2;  // world z up, z = 0 the floor

struct Hello {
  std::string client_name;
  std::string access_token;  // empty: none
  SessionCalibration calibration;
  bool gravity_aligned = false;
  std::uint16_t max_in_flight = 4;  // frames the client wants to send before an ack
};
std::vector<std::uint8_t> EncodeHello(const Hello& hello);
StatusOr<Hello> DecodeHello(std::span<const std::uint8_t> payload, const ProtocolLimits& limits);

struct HelloAck {
  std::uint64_t session_id = 0;
  std::uint16_t max_in_flight = 4;
};
std::vector<std::uint8_t> EncodeHelloAck(const HelloAck& ack);
StatusOr<HelloAck> DecodeHelloAck(std::span<const std::uint8_t> payload);

/// Frame payload: u64 sequence | i32 index | u8 has_timestamp | f64 timestamp | 16 x f64
/// row-major world_from_camera | u8 colour encoding | u32 n + colour bytes | u8 depth encoding
/// | u32 n + depth bytes (n = 0: no depth).
struct FramePayload {
  std::uint64_t sequence = 0;
  WireFrame frame;
};
std::vector<std::uint8_t> EncodeFrame(const FramePayload& frame);
StatusOr<FramePayload> DecodeFrame(std::span<const std::uint8_t> payload,
                                   const ProtocolLimits& limits);

enum class FrameResult : std::uint8_t {
  kQueued = 0,    // in the session's queue (may still be replaced by a later frame in a live mode)
  kDropped = 1,   // dropped by the queue policy
  kRejected = 2,  // undecodable or invalid (a bad image, a size not the calibration's, the
                  // server's memory budget spent); the session goes on
};
/// FrameAck payload: u64 sequence | u8 result | string reason (why a frame was rejected; empty
/// otherwise).
struct FrameAck {
  std::uint64_t sequence = 0;
  FrameResult result = FrameResult::kQueued;
  std::string reason;
};
std::vector<std::uint8_t> EncodeFrameAck(const FrameAck& ack);
StatusOr<FrameAck> DecodeFrameAck(std::span<const std::uint8_t> payload);

/// EndAck payload: u64 frames received | fused | dropped | rejected.
struct EndAck {
  std::uint64_t frames_received = 0;
  std::uint64_t frames_fused = 0;
  std::uint64_t frames_dropped = 0;
  std::uint64_t frames_rejected = 0;
};
std::vector<std::uint8_t> EncodeEndAck(const EndAck& ack);
StatusOr<EndAck> DecodeEndAck(std::span<const std::uint8_t> payload);

enum class ErrorCode : std::uint16_t {
  kMalformed = 1,
  kUnauthorised = 2,
  kUnsupportedVersion = 3,  // the header's version is not kVersion (DecodeHeader: Unimplemented)
  kProtocolViolation = 4,   // a valid message at the wrong time
  kServerShuttingDown = 5,
  kInternal = 6,
  kBusy = 7,  // a limit of the server: clients, clients from one address, the memory budget
};
struct ErrorMessage {
  ErrorCode code = ErrorCode::kMalformed;
  std::string reason;
};
std::vector<std::uint8_t> EncodeError(const ErrorMessage& error);
StatusOr<ErrorMessage> DecodeError(std::span<const std::uint8_t> payload,
                                   const ProtocolLimits& limits);

inline constexpr std::uint32_t kChannelMesh = 1;
inline constexpr std::uint32_t kChannelStats = 2;
inline constexpr std::uint32_t kChannelSkeletons = 4;
std::vector<std::uint8_t> EncodeSubscribe(std::uint32_t channels);
StatusOr<std::uint32_t> DecodeSubscribe(std::span<const std::uint8_t> payload);

/// MapUpdate payload: string map name | u64 frames fused | u32 n + n bytes of the map's whole mesh
/// as glTF binary (GLB).
struct MapUpdate {
  std::string map_name;
  std::uint64_t frames_fused = 0;
  std::vector<std::uint8_t> glb;
};
std::vector<std::uint8_t> EncodeMapUpdate(const MapUpdate& update);
StatusOr<MapUpdate> DecodeMapUpdate(std::span<const std::uint8_t> payload,
                                    const ProtocolLimits& limits);

/// A string payload (kSaveAck path, kStats JSON).
std::vector<std::uint8_t> EncodeText(const std::string& text);
StatusOr<std::string> DecodeText(std::span<const std::uint8_t> payload, std::uint32_t max_bytes);

}  // namespace hybridmap::net::native
