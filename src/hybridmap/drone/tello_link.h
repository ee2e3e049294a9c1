#pragma once
/// The client's end of the Tello SDK: commands and their replies on the drone's port 8889 (one
/// in flight, a timeout, retries), the state stream on 8890 (parsed, with its age for a link
/// watchdog), and the H.264 video on 11111 (reassembled from its datagrams, decoded, each
/// picture stamped at receipt; the newest one kept). Works with a Tello and with the emulator
/// (tello_emulator.h) on loopback.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/drone/tello_protocol.h"
#include "hybridmap/net/udp.h"

namespace hybridmap::drone {

struct TelloLinkOptions {
  /// The drone: its address and command port.
  std::string address = kTelloAddress;
  int command_port = kTelloCommandPort;
  /// Local ports the drone sends to; 0 picks free ones (then tell the emulator which).
  std::string local_address = "0.0.0.0";
  int state_port = kTelloStatePort;
  int video_port = kTelloVideoPort;
  /// A reply's timeout (ms; take-off and moves get `long_timeout_ms`) and the tries of a command.
  int timeout_ms = 7000;
  int long_timeout_ms = 20000;
  int tries = 3;
  /// Without a command for this long the link sends a read command, well inside the Tello's
  /// 15 s before it lands by itself.
  double keepalive_s = 5.0;
  Status Validate() const;
};

struct TimedState {
  TelloState state;
  double time_s = 0;  // receipt, system clock (s)
};

struct TelloPicture {
  ColorImage rgb;
  double time_s = 0;     // when its last datagram arrived, system clock (s)
  double decode_ms = 0;  // from that datagram to the decoded picture
  int index = 0;         // pictures decoded so far, from 0
  bool keyframe = false;
  bool damaged = false;  // see DecodedPicture::damaged
  /// The emulator's capture stamp (h264.h), when the stream carries one.
  std::optional<double> capture_time_s;
  int capture_index = -1;
};

struct TelloLinkStats {
  int commands = 0, replies = 0, timeouts = 0, error_replies = 0;
  int states = 0, malformed_states = 0;
  int datagrams = 0, units = 0, pictures = 0, damaged_pictures = 0, decode_errors = 0;
  std::string last_malformed_state;  // its parse error
};

class TelloLink {
 public:
  /// Binds the local ports, sends `command` (SDK mode) and starts the state, video and
  /// keep-alive threads. IoError when the drone never answers.
  static StatusOr<std::unique_ptr<TelloLink>> Connect(const TelloLinkOptions& options);
  ~TelloLink();
  void Close();

  int state_port() const;
  int video_port() const;

  /// Sends a command and waits for its reply (one command in flight; retried on a timeout).
  /// IoError after every try timed out. An `error` reply is a reply, not a failure.
  StatusOr<TelloReply> Command(const std::string& command);
  /// As Command, but an error reply fails (FailedPrecondition with the drone's words).
  Status Do(const std::string& command);
  /// `rc` at once, clamped, without a reply.
  Status Rc(int roll, int pitch, int throttle, int yaw);
  /// Sends a command at once without waiting for its reply, past a command in flight: for a
  /// safety landing while a long move holds the command slot.
  Status SendNow(const std::string& command);

  /// The newest state, if any came.
  std::optional<TimedState> LatestState() const;
  /// Seconds since the last valid state (infinity before the first).
  double StateAge() const;

  /// Waits up to `timeout` for a picture newer than the last one taken; the newest one wins
  /// (older ones not taken are skipped and counted in `pictures`).
  std::optional<TelloPicture> NextPicture(std::chrono::milliseconds timeout);

  TelloLinkStats stats() const;

 private:
  explicit TelloLink(const TelloLinkOptions& options) : options_(options) {}
  void StateLoop();
  void VideoLoop();
  void KeepaliveLoop();
  StatusOr<TelloReply> CommandLocked(const std::string& command);

  TelloLinkOptions options_;
  std::unique_ptr<net::UdpSocket> command_, state_socket_, video_;
  std::atomic<bool> stop_{false};
  std::thread state_thread_, video_thread_, keepalive_thread_;
  std::mutex command_mutex_;  // one command in flight
  std::atomic<double> last_command_s_{0};
  mutable std::mutex mutex_;
  std::condition_variable picture_cv_;
  std::optional<TimedState> state_;
  std::optional<TelloPicture> picture_;
  int taken_index_ = -1;
  TelloLinkStats stats_;
};

}  // namespace hybridmap::drone
