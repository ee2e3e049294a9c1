#pragma once
/// `hybridmap replay` and a small client library: streams a frame source to a mapping server in
/// the native protocol or the original system's, at the recorded rate, a fixed rate, or as fast
/// as the server acknowledges.

#include <functional>
#include <memory>
#include <string>

#include "hybridmap/io/sequence.h"
#include "hybridmap/net/message_channel.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/tcp.h"

namespace hybridmap {

struct ReplayOptions {
  std::string host = "127.0.0.1";
  int port = net::native::kDefaultPort;
  /// "native" or "original".
  std::string protocol = "native";
  /// "acked" (as fast as acknowledged), "fps" (fixed rate) or "recorded" (the timestamps).
  std::string rate = "acked";
  double fps = 30.0;
  bool send_depth = true;
  /// Tell the server world z is up and z = 0 the floor (as in `sim` sequences).
  bool gravity_aligned = false;
  int first_frame = 0;
  int max_frames = 0;  // 0 = all
  int frame_stride = 1;
  int max_in_flight = 4;  // native protocol
  std::string access_token;
  std::string client_name = "hybridmap-replay";
  int jpeg_quality = 90;   // 0: raw BGR (lossless; the original protocol's uncompressed layout)
  int timeout_ms = 60000;  // for acks, and for the end-of-stream answer (the server fuses first)
  Status Validate() const;
};

struct ReplayResult {
  int frames_sent = 0;
  int frames_queued = 0;   // acknowledged as queued
  int frames_dropped = 0;  // acknowledged as dropped by the queue policy
  int frames_rejected = 0;
  double elapsed_s = 0;
  /// From the server's EndAck (native protocol only).
  std::uint64_t server_received = 0, server_fused = 0, server_rejected = 0;
  std::uint64_t session_id = 0;
};

/// Streams `source` according to `options`; `progress(sent, total)` after each frame.
StatusOr<ReplayResult> Replay(const FrameSource& source, const ReplayOptions& options,
                              const std::function<void(int, int)>& progress = {});

/// A native-protocol client for other programs: Open, Send frames, Finish.
class NativeClient {
 public:
  static StatusOr<std::unique_ptr<NativeClient>> Connect(const std::string& host, int port,
                                                         const net::native::Hello& hello,
                                                         std::chrono::milliseconds timeout);
  std::uint64_t session_id() const { return session_id_; }
  std::uint16_t max_in_flight() const { return max_in_flight_; }
  /// Sends one frame; blocks for acks while max_in_flight frames are unacknowledged.
  Status Send(const net::WireFrame& frame);
  /// Waits for every ack, sends end of stream and waits for the server's counts.
  StatusOr<net::native::EndAck> Finish();
  /// Writes raw bytes on the connection (for tests of a server's robustness).
  Status SendRawForTest(std::span<const std::uint8_t> bytes) {
    return channel_.tcp().WriteAll(bytes, timeout_);
  }
  int queued() const { return queued_; }
  int dropped() const { return dropped_; }
  int rejected() const { return rejected_; }

 private:
  NativeClient(std::unique_ptr<net::TcpConnection> tcp, std::chrono::milliseconds timeout)
      : channel_(std::move(tcp), net::ProtocolLimits()), timeout_(timeout) {}
  Status ReadAck();

  net::MessageChannel channel_;
  std::chrono::milliseconds timeout_;
  std::uint64_t session_id_ = 0;
  std::uint16_t max_in_flight_ = 1;
  std::uint64_t next_sequence_ = 0;
  int in_flight_ = 0;
  int queued_ = 0, dropped_ = 0, rejected_ = 0;
};

}  // namespace hybridmap
