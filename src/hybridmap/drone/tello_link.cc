#include "hybridmap/drone/tello_link.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "hybridmap/core/log.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/drone/h264.h"

namespace hybridmap::drone {

namespace {

// Commands whose reply comes only once they have been flown.
bool IsLong(const std::string& command) {
  const std::string name = command.substr(0, command.find(' '));
  static const char* kLong[] = {"takeoff", "land",    "up",    "down", "left",
                                "right",   "forward", "back",  "cw",   "ccw",
                                "flip",    "go",      "curve", "jump", "throwfly"};
  for (const char* l : kLong) {
    if (name == l) return true;
  }
  return false;
}

}  // namespace

Status TelloLinkOptions::Validate() const {
  const auto port = [](const char* name, int p, int lo) -> Status {
    if (p < lo || p > 65535)
      return InvalidArgumentError(
          fmt::format("tello link: {} {} is outside [{}, 65535]", name, p, lo));
    return Status::Ok();
  };
  HM_RETURN_IF_ERROR(port("command_port", command_port, 1));
  HM_RETURN_IF_ERROR(port("state_port", state_port, 0));
  HM_RETURN_IF_ERROR(port("video_port", video_port, 0));
  if (timeout_ms < 1 || long_timeout_ms < 1 || tries < 1)
    return InvalidArgumentError("tello link: timeouts and tries must be positive");
  if (!(keepalive_s > 0 && keepalive_s < 15))
    return InvalidArgumentError(fmt::format(
        "tello link: keepalive_s {} must be in (0, 15): the Tello lands after 15 s", keepalive_s));
  return Status::Ok();
}

StatusOr<std::unique_ptr<TelloLink>> TelloLink::Connect(const TelloLinkOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  auto link = std::unique_ptr<TelloLink>(new TelloLink(options));
  HM_ASSIGN_OR_RETURN(link->command_, net::UdpSocket::Bind(options.local_address, 0));
  HM_ASSIGN_OR_RETURN(link->state_socket_,
                      net::UdpSocket::Bind(options.local_address, options.state_port));
  HM_ASSIGN_OR_RETURN(link->video_,
                      net::UdpSocket::Bind(options.local_address, options.video_port));
  link->state_thread_ = std::thread([l = link.get()] { l->StateLoop(); });
  link->video_thread_ = std::thread([l = link.get()] { l->VideoLoop(); });
  StatusOr<TelloReply> r = link->Command("command");
  if (!r.ok())
    return IoError(fmt::format("no Tello answers at {}:{} ({})", options.address,
                               options.command_port, r.status().message()));
  if (!r->ok())
    return FailedPreconditionError(fmt::format("the Tello at {}:{} refused SDK mode: '{}'",
                                               options.address, options.command_port, r->text));
  link->keepalive_thread_ = std::thread([l = link.get()] { l->KeepaliveLoop(); });
  return link;
}

TelloLink::~TelloLink() { Close(); }

void TelloLink::Close() {
  stop_ = true;
  for (auto* s : {&command_, &state_socket_, &video_}) {
    if (*s) (*s)->Close();
  }
  picture_cv_.notify_all();
  for (std::thread* t : {&state_thread_, &video_thread_, &keepalive_thread_}) {
    if (t->joinable()) t->join();
  }
}

int TelloLink::state_port() const { return state_socket_->port(); }
int TelloLink::video_port() const { return video_->port(); }

StatusOr<TelloReply> TelloLink::Command(const std::string& command) {
  std::lock_guard<std::mutex> lock(command_mutex_);
  return CommandLocked(command);
}

StatusOr<TelloReply> TelloLink::CommandLocked(const std::string& command) {
  const net::UdpEndpoint drone{options_.address, options_.command_port};
  const int timeout = IsLong(command) ? options_.long_timeout_ms : options_.timeout_ms;
  std::vector<std::uint8_t> buffer(1024);
  for (int attempt = 0; attempt < options_.tries && !stop_; ++attempt) {
    // A late reply to an earlier try is not this one's.
    for (;;) {
      auto stale = command_->Receive(buffer, std::chrono::milliseconds(0));
      if (!stale.ok() || !stale->has_value()) break;
    }
    HM_RETURN_IF_ERROR(command_->SendTo(command, drone));
    last_command_s_ = SystemClockSeconds();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.commands;
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout);
    while (!stop_) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      HM_ASSIGN_OR_RETURN(
          auto got, command_->Receive(buffer, std::min(left, std::chrono::milliseconds(100))));
      if (!got) continue;
      if (got->from.port != options_.command_port) continue;  // not the drone
      const TelloReply reply = ParseTelloReply(
          std::string_view(reinterpret_cast<const char*>(buffer.data()), got->size));
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.replies;
      if (reply.kind == TelloReply::Kind::kError) ++stats_.error_replies;
      return reply;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.timeouts;
  }
  return IoError(fmt::format("Tello command '{}': no reply from {} in {} tries of {} ms", command,
                             drone.ToString(), options_.tries, timeout));
}

Status TelloLink::Do(const std::string& command) {
  HM_ASSIGN_OR_RETURN(const TelloReply r, Command(command));
  if (r.kind == TelloReply::Kind::kError)
    return FailedPreconditionError(fmt::format("Tello command '{}': '{}'", command, r.text));
  return Status::Ok();
}

Status TelloLink::Rc(int roll, int pitch, int throttle, int yaw) {
  last_command_s_ = SystemClockSeconds();
  return command_->SendTo(TelloRcCommand(roll, pitch, throttle, yaw),
                          {options_.address, options_.command_port});
}

Status TelloLink::SendNow(const std::string& command) {
  last_command_s_ = SystemClockSeconds();
  return command_->SendTo(command, {options_.address, options_.command_port});
}

std::optional<TimedState> TelloLink::LatestState() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

double TelloLink::StateAge() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!state_) return std::numeric_limits<double>::infinity();
  return SystemClockSeconds() - state_->time_s;
}

std::optional<TelloPicture> TelloLink::NextPicture(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  picture_cv_.wait_for(lock, timeout,
                       [&] { return stop_ || (picture_ && picture_->index > taken_index_); });
  if (!picture_ || picture_->index <= taken_index_) return std::nullopt;
  taken_index_ = picture_->index;
  return picture_;
}

TelloLinkStats TelloLink::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void TelloLink::StateLoop() {
  std::vector<std::uint8_t> buffer(2048);
  while (!stop_) {
    auto got = state_socket_->Receive(buffer, std::chrono::milliseconds(100));
    if (!got.ok() || !got->has_value()) continue;
    const std::string_view text(reinterpret_cast<const char*>(buffer.data()), (*got)->size);
    StatusOr<TelloState> s = ParseTelloState(text);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!s.ok()) {
      if (stats_.malformed_states == 0) HM_LOG_WARN("tello link: {}", s.status().message());
      ++stats_.malformed_states;
      stats_.last_malformed_state = s.status().message();
      continue;
    }
    ++stats_.states;
    state_ = TimedState{*s, SystemClockSeconds()};
  }
}

void TelloLink::VideoLoop() {
  StatusOr<std::unique_ptr<H264Decoder>> decoder = H264Decoder::Create();
  if (!decoder.ok()) {
    HM_LOG_ERROR("tello link: {}", decoder.status().message());
    return;
  }
  AccessUnitAssembler assembler(kTelloVideoDatagram);
  std::vector<std::uint8_t> buffer(65536);
  int index = 0;
  while (!stop_) {
    auto got = video_->Receive(buffer, std::chrono::milliseconds(100));
    if (!got.ok() || !got->has_value()) continue;
    const double arrived = SystemClockSeconds();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.datagrams;
    }
    std::optional<std::vector<std::uint8_t>> unit =
        assembler.Add(std::span<const std::uint8_t>(buffer.data(), (*got)->size));
    if (!unit) continue;
    StatusOr<std::optional<DecodedPicture>> p = (*decoder)->Decode(*unit);
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.units;
    stats_.decode_errors = (*decoder)->errors();
    if (!p.ok()) {
      HM_LOG_ERROR("tello link: {}", p.status().message());
      return;
    }
    if (!p->has_value()) continue;
    ++stats_.pictures;
    if ((*p)->damaged) ++stats_.damaged_pictures;
    TelloPicture picture;
    picture.rgb = std::move((*p)->rgb);
    picture.time_s = arrived;
    picture.decode_ms = 1000.0 * (SystemClockSeconds() - arrived);
    picture.index = index++;
    picture.keyframe = (*p)->keyframe;
    picture.damaged = (*p)->damaged;
    if (const std::optional<CaptureStamp> stamp = FindCaptureStamp(*unit)) {
      picture.capture_time_s = stamp->time_s;
      picture.capture_index = stamp->index;
    }
    picture_ = std::move(picture);
    picture_cv_.notify_all();
  }
}

void TelloLink::KeepaliveLoop() {
  while (!stop_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (SystemClockSeconds() - last_command_s_ < options_.keepalive_s) continue;
    std::unique_lock<std::mutex> lock(command_mutex_, std::try_to_lock);
    if (!lock.owns_lock()) continue;  // a command is in flight: that keeps it alive
    (void)CommandLocked("battery?");
  }
}

}  // namespace hybridmap::drone
