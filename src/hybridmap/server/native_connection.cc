// One native-protocol connection of the mapping server (docs/protocol.md): reading and framing
// its messages, one handler per message type.

#include <fmt/format.h>

#include <optional>

#include "hybridmap/core/log.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/server/mapping_server.h"

namespace hybridmap {

namespace native = net::native;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

/// What one native connection has said and been sent so far.
struct MappingServer::NativeState {
  Connection* connection = nullptr;
  std::shared_ptr<Session> session;                // after Hello, until EndOfStream
  std::uint32_t channels = 0;                      // subscribed
  std::map<std::string, std::uint64_t> published;  // map name -> frames fused when last sent
  Clock::time_point next_stats = Clock::now();
  RateLimiter rejected_log{std::chrono::seconds(2)};
  milliseconds write_timeout{0};

  Status Send(native::MessageType type, const std::vector<std::uint8_t>& payload) const {
    return connection->tcp->WriteAll(native::EncodeMessage(type, payload), write_timeout);
  }
};

// Tells a native client, before its connection closes, that the server is going away.
void MappingServer::TellShuttingDown(NativeState& st) {
  if (st.session == nullptr && st.channels == 0) return;
  (void)st.Send(
      native::MessageType::kError,
      native::EncodeError({native::ErrorCode::kServerShuttingDown,
                           st.session != nullptr ? "the server is shutting down; what this session "
                                                   "queued is fused and saved"
                                                 : "the server is shutting down"}));
}

// Logs the client's fault, sends it an Error and says the connection is to close.
bool MappingServer::Refuse(NativeState& st, native::ErrorCode code, const Status& why) {
  LogClientError(*st.connection, why);
  (void)st.Send(native::MessageType::kError, native::EncodeError({code, why.message()}));
  return false;
}

bool MappingServer::OnHello(NativeState& st, const native::Message& m) {
  if (st.session != nullptr)
    return Refuse(st, native::ErrorCode::kProtocolViolation,
                  InvalidArgumentError("a second Hello"));
  StatusOr<native::Hello> hello = native::DecodeHello(m.payload, limits_);
  if (!hello.ok())
    return Refuse(st, native::ErrorCode::kMalformed, hello.status().WithContext("hello"));
  if (hello->access_token != config_.access_token) {
    return Refuse(st, native::ErrorCode::kUnauthorised,
                  InvalidArgumentError(hello->access_token.empty() ? "an access token is required"
                                                                   : "wrong access token"));
  }
  const std::string client =
      hello->client_name.empty() ? st.connection->tcp->peer() : hello->client_name;
  StatusOr<std::shared_ptr<Session>> session =
      OpenSession(client, "native", hello->calibration, hello->gravity_aligned);
  if (!session.ok()) {
    HM_LOG_WARN("refusing {}: {}", st.connection->tcp->peer(), session.status().message());
    (void)st.Send(native::MessageType::kError,
                  native::EncodeError({session.status().code() == StatusCode::kResourceExhausted
                                           ? native::ErrorCode::kBusy
                                           : native::ErrorCode::kServerShuttingDown,
                                       session.status().message()}));
    return false;
  }
  st.session = std::move(*session);
  return Sent(st,
              st.Send(native::MessageType::kHelloAck,
                      native::EncodeHelloAck(
                          {st.session->id(), std::min<std::uint16_t>(hello->max_in_flight, 16)})));
}

bool MappingServer::OnFrame(NativeState& st, const native::Message& m) {
  if (st.session == nullptr) {
    return Refuse(st, native::ErrorCode::kProtocolViolation,
                  InvalidArgumentError("a frame before Hello"));
  }
  StatusOr<native::FramePayload> frame = native::DecodeFrame(m.payload, limits_);
  if (!frame.ok())
    return Refuse(st, native::ErrorCode::kMalformed, frame.status().WithContext("frame"));
  std::string why;
  native::FrameResult result = native::FrameResult::kRejected;
  if (MemoryBudgetSpent(&why)) {
    st.session->CountRejected();
  } else {
    result = st.session->Submit(frame->frame, &why);
  }
  if (result == native::FrameResult::kRejected && st.rejected_log.Allow()) {
    HM_LOG_WARN("session {}: frame {} rejected: {}", st.session->id(), frame->frame.index, why);
  }
  return Sent(st, st.Send(native::MessageType::kFrameAck,
                          native::EncodeFrameAck(
                              {frame->sequence, result,
                               result == native::FrameResult::kRejected ? why : std::string()})));
}

bool MappingServer::OnEndOfStream(NativeState& st) {
  if (st.session == nullptr) {
    return Refuse(st, native::ErrorCode::kProtocolViolation,
                  InvalidArgumentError("end of stream before Hello"));
  }
  CloseSession(st.session);
  const SessionStats s = st.session->Stats();
  (void)st.Send(native::MessageType::kEndAck,
                native::EncodeEndAck(
                    {s.received, s.fused, s.queue.discarded + s.queue.replaced, s.rejected}));
  st.session = nullptr;
  return false;  // the conversation is over
}

bool MappingServer::OnSave(NativeState& st) {
  if (st.session == nullptr) {
    Status status = SaveAll();
    if (status.ok())
      status = st.Send(native::MessageType::kSaveAck, native::EncodeText(config_.output_dir));
    return Sent(st, status);
  }
  Status status = SaveSink(*st.session->sink(), config_.picture, {st.session->Stats()});
  if (status.ok()) {
    status = st.Send(native::MessageType::kSaveAck,
                     native::EncodeText(st.session->sink()->directory.string()));
  }
  return Sent(st, status);
}

bool MappingServer::OnSubscribe(NativeState& st, const native::Message& m) {
  StatusOr<std::uint32_t> channels = native::DecodeSubscribe(m.payload);
  if (!channels.ok()) return Refuse(st, native::ErrorCode::kMalformed, channels.status());
  if ((*channels & native::kChannelSkeletons) && parts_.detector == nullptr) {
    HM_LOG_WARN("{} subscribed to skeletons, but people.detector is none",
                st.connection->tcp->peer());
  }
  // The live workers fit bodies only while someone listens to the skeletons.
  const bool before = (st.channels & native::kChannelSkeletons) != 0;
  const bool now = (*channels & native::kChannelSkeletons) != 0;
  if (now != before) skeleton_subscribers_ += now ? 1 : -1;
  st.channels = *channels;
  st.next_stats = Clock::now();
  return true;
}

bool MappingServer::Sent(NativeState& st, const Status& status) {
  if (status.ok()) return true;
  LogClientError(*st.connection, status);
  return false;
}

// One message: false when the connection is to close.
bool MappingServer::OnMessage(NativeState& st, const native::Message& m) {
  if (st.session == nullptr && st.channels == 0 && m.type != native::MessageType::kHello &&
      m.type != native::MessageType::kSubscribe) {
    return Refuse(st, native::ErrorCode::kProtocolViolation,
                  InvalidArgumentError("the first message must be Hello or Subscribe"));
  }
  switch (m.type) {
    case native::MessageType::kHello:
      return OnHello(st, m);
    case native::MessageType::kFrame:
      return OnFrame(st, m);
    case native::MessageType::kEndOfStream:
      return OnEndOfStream(st);
    case native::MessageType::kSave:
      return OnSave(st);
    case native::MessageType::kSubscribe:
      return OnSubscribe(st, m);
    default:
      return Refuse(st, native::ErrorCode::kProtocolViolation,
                    InvalidArgumentError(fmt::format("message type {} is not for the server",
                                                     static_cast<int>(m.type))));
  }
}

void MappingServer::ServeNative(Connection* c) {
  net::TcpConnection& tcp = *c->tcp;
  const milliseconds read_timeout(config_.read_timeout_ms);
  const milliseconds idle_timeout(config_.idle_timeout_ms);
  const milliseconds stats_period(static_cast<int>(1000 * config_.stats_interval_s));
  NativeState st;
  st.connection = c;
  st.write_timeout = milliseconds(config_.write_timeout_ms);
  native::MessageFramer framer(limits_);
  std::vector<std::uint8_t> buffer(1 << 16);
  // A message must arrive whole within read_timeout_ms of its first byte (a client that drips
  // bytes to hold its slot is dropped); between messages the idle timeout applies, and a
  // subscriber that only listens is woken to send its statistics.
  std::optional<Clock::time_point> deadline;
  bool open = true;
  while (open) {
    if (stopping()) {
      TellShuttingDown(st);
      break;
    }
    milliseconds wait = st.channels != 0 ? stats_period : idle_timeout;
    if (framer.buffered() > 0) {
      if (!deadline) deadline = Clock::now() + read_timeout;
      wait = std::chrono::ceil<milliseconds>(*deadline - Clock::now());
    } else {
      deadline.reset();
    }
    StatusOr<size_t> n = wait.count() > 0 ? tcp.ReadSome(buffer, wait)
                                          : StatusOr<size_t>(FailedPreconditionError(""));
    if (!n.ok()) {
      const bool timed_out = n.status().code() == StatusCode::kFailedPrecondition;
      if (timed_out && framer.buffered() > 0) {
        Refuse(st, native::ErrorCode::kProtocolViolation,
               FailedPreconditionError(fmt::format(
                   "a message did not arrive whole within read_timeout_ms ({} ms) of its first "
                   "byte ({} bytes of it came)",
                   config_.read_timeout_ms, framer.buffered())));
        break;
      }
      if (timed_out && st.channels != 0) {
        n = size_t{0};
      } else if (stopping()) {
        TellShuttingDown(st);
        break;
      } else {
        if (st.session != nullptr) {
          LogClientError(*c, n.status().WithContext("before end of stream"));
        } else if (n.status().code() != StatusCode::kDataLoss || framer.buffered() > 0) {
          LogClientError(*c, n.status());
        }
        break;
      }
    }
    framer.Feed(std::span(buffer).first(*n));
    while (open) {
      StatusOr<std::optional<native::Message>> next = framer.Next();
      if (!next.ok()) {
        open = Refuse(st,
                      next.status().code() == StatusCode::kUnimplemented
                          ? native::ErrorCode::kUnsupportedVersion
                          : native::ErrorCode::kMalformed,
                      next.status());
        break;
      }
      if (!next->has_value()) break;
      open = OnMessage(st, **next);
      deadline.reset();  // the next message's time starts now
    }
    if (open && st.channels != 0 && Clock::now() >= st.next_stats) {
      if (!Publish(st.channels, &st.published,
                   [&](native::MessageType type, const std::vector<std::uint8_t>& payload) {
                     return st.Send(type, payload);
                   })
               .ok())
        break;
      st.next_stats = Clock::now() + stats_period;
    }
  }
  if (st.channels & native::kChannelSkeletons) skeleton_subscribers_--;
  // A client that vanished without end of stream: fuse and save what it sent.
  if (st.session != nullptr) CloseSession(st.session);
}

}  // namespace hybridmap
