#include "hybridmap/drone/drone_client.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "hybridmap/client/replay.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/io/camera_calibration.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/sequence_writer.h"
#include "hybridmap/net/wire_frame.h"

namespace hybridmap::drone {

namespace {

using Clock = std::chrono::steady_clock;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[k];
}

std::string Name(const std::string& action) { return action.substr(0, action.find(' ')); }

// The height at time t, interpolated between the states around it (the pictures come later than
// the states of their time, the more so on a loaded machine); nothing when no state lies within
// `max_age` of t.
std::optional<double> HeightAt(const std::deque<std::pair<double, double>>& heights, double t,
                               double max_age) {
  if (heights.empty()) return std::nullopt;
  if (t <= heights.front().first) {
    if (heights.front().first - t > max_age) return std::nullopt;
    return heights.front().second;
  }
  if (t >= heights.back().first) {
    if (t - heights.back().first > max_age) return std::nullopt;
    return heights.back().second;
  }
  for (size_t i = 1; i < heights.size(); ++i) {
    const auto& [t1, h1] = heights[i];
    if (t1 < t) continue;
    const auto& [t0, h0] = heights[i - 1];
    if (t1 - t0 > 2 * max_age) return std::nullopt;  // a gap in the states
    const double a = (t - t0) / std::max(t1 - t0, 1e-9);
    return h0 + a * (h1 - h0);
  }
  return std::nullopt;
}

}  // namespace

Status DroneClientOptions::Validate() const {
  HM_RETURN_IF_ERROR(tello.Validate());
  HM_RETURN_IF_ERROR(tracker.Validate());
  HM_RETURN_IF_ERROR(scale.Validate());
  if (!(send_rate_hz > 0 && send_rate_hz <= 60))
    return InvalidArgumentError(
        fmt::format("drone: send_rate_hz {} is outside (0, 60]", send_rate_hz));
  if (jpeg_quality < 0 || jpeg_quality > 100)
    return InvalidArgumentError(
        fmt::format("drone: jpeg_quality {} is outside [0, 100]", jpeg_quality));
  if (!(link_loss_s > 0 && link_loss_s < 15))
    return InvalidArgumentError("drone: link_loss_s must be in (0, 15)");
  if (low_battery_percent < 0 || low_battery_percent > 90)
    return InvalidArgumentError("drone: low_battery_percent must be in [0, 90]");
  if (!(rc_rate_hz >= 1 && rc_rate_hz <= 100))
    return InvalidArgumentError("drone: rc_rate_hz must be in [1, 100]");
  if (people_mask != "none" && people_mask != "movenet")
    return InvalidArgumentError(
        fmt::format("drone: people_mask '{}' is not none or movenet", people_mask));
  if (people_every < 1) return InvalidArgumentError("drone: people_every must be >= 1");
  if (!(people_margin >= 0 && people_margin <= 1))
    return InvalidArgumentError("drone: people_margin must be in [0, 1]");
  if (!(track_scale >= 0.25 && track_scale <= 1.0))
    return InvalidArgumentError(
        fmt::format("drone: track_scale {} is outside [0.25, 1]", track_scale));
  if (!(video_timeout_s > 0)) return InvalidArgumentError("drone: video_timeout_s must be > 0");
  if (server_port < 0 || server_port > 65535)
    return InvalidArgumentError(
        fmt::format("drone: server port {} is outside [0, 65535]", server_port));
  return Status::Ok();
}

struct DroneClient::Impl {
  explicit Impl(const DroneClientOptions& o) : options(o), trainer(o.scale) {}

  DroneClientOptions options;
  std::unique_ptr<TelloLink> link;
  std::unique_ptr<NativeClient> server;
  std::optional<Undistorter> undistorter;
  PinholeCamera camera;          // of the undistorted pictures (what is streamed)
  PinholeCamera tracker_camera;  // of the pictures the tracker sees (track_scale)
  std::unique_ptr<tracking::MonocularTracker> tracker;
  std::unique_ptr<people::SkeletonDetector> people;  // people_mask movenet
  MetricTrainer trainer;                             // the flying thread's alone

  // Actions for the control thread.
  std::mutex action_mutex;
  std::condition_variable action_cv;
  std::deque<std::string> actions;
  std::atomic<bool> done{false};    // threads stop
  std::atomic<bool> flying{false};  // after a take-off's ok, until a landing's
  std::atomic<bool> ended{false};   // `end` handled (landed)
  std::atomic<bool> rc_active{false};
  std::array<std::atomic<int>, 4> rc{};
  std::atomic<bool> training_request{false}, metric_request{false};
  std::atomic<bool> streamed{false};

  // The sender's slot.
  struct Pending {
    Frame frame;
    double captured_s = 0;
  };
  std::mutex slot_mutex;
  std::condition_variable slot_cv;
  std::optional<Pending> slot;
  int sent = 0, replaced = 0;
  std::vector<double> latencies_ms;
  std::string stream_error;
  std::optional<SequenceWriter> recorder;
  Status record_status;

  void ControlLoop() {
    while (!done) {
      std::string action;
      {
        std::unique_lock<std::mutex> lock(action_mutex);
        action_cv.wait_for(lock, std::chrono::milliseconds(100),
                           [&] { return done || !actions.empty(); });
        if (actions.empty()) continue;
        action = actions.front();
        actions.pop_front();
      }
      Handle(action);
    }
  }

  void Handle(const std::string& action) {
    if (action == "training") {
      training_request = true;
      return;
    }
    if (action == "metric") {
      metric_request = true;
      return;
    }
    if (action == "end") {
      rc_active = false;
      if (flying) {
        if (Status s = link->Do("land"); !s.ok()) HM_LOG_WARN("drone: landing: {}", s.message());
        flying = false;
      }
      ended = true;
      return;
    }
    const std::string name = Name(action);
    if (name == "rc") {
      StatusOr<TelloCommand> c = ParseTelloCommand(action);
      if (!c.ok()) {
        HM_LOG_WARN("drone: {}", c.status().message());
        return;
      }
      for (size_t k = 0; k < 4; ++k) rc[k] = c->values[k];
      rc_active = true;
      return;
    }
    rc_active = false;
    StatusOr<TelloReply> r = link->Command(action);
    if (!r.ok()) {
      HM_LOG_WARN("drone: '{}': {}", action, r.status().message());
      return;
    }
    if (!r->ok() && r->kind == TelloReply::Kind::kError) {
      HM_LOG_WARN("drone: the Tello refused '{}': {}", action, r->text);
      return;
    }
    if (name == "takeoff") flying = true;
    if (name == "land" || name == "emergency") flying = false;
  }

  void HeartbeatLoop() {
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / options.rc_rate_hz));
    auto next = Clock::now();
    while (!done) {
      next += period;
      std::this_thread::sleep_until(next);
      if (flying && rc_active) (void)link->Rc(rc[0], rc[1], rc[2], rc[3]);
    }
  }

  void SenderLoop() {
    std::unique_lock<std::mutex> lock(slot_mutex);
    while (!done || slot) {
      if (!slot) {
        slot_cv.wait_for(lock, std::chrono::milliseconds(100));
        continue;
      }
      Pending p = std::move(*slot);
      slot.reset();
      lock.unlock();
      if (server && stream_error.empty()) {
        StatusOr<net::WireFrame> wire = net::EncodeWireFrame(p.frame, options.jpeg_quality);
        Status s = wire.ok() ? server->Send(*wire) : wire.status();
        if (!s.ok()) {
          HM_LOG_ERROR("drone: streaming to the server stopped: {}", s.message());
          stream_error = s.message();
        } else {
          latencies_ms.push_back(1000.0 * (SystemClockSeconds() - p.captured_s));
        }
      }
      if (recorder && record_status.ok()) record_status = recorder->Write(p.frame);
      lock.lock();
      ++sent;
    }
  }

  void Offer(Frame frame, double captured_s) {
    std::lock_guard<std::mutex> lock(slot_mutex);
    if (slot) ++replaced;
    slot = Pending{std::move(frame), captured_s};
    slot_cv.notify_one();
  }

  void Post(const std::string& action) {
    std::lock_guard<std::mutex> lock(action_mutex);
    actions.push_back(action);
    action_cv.notify_one();
  }

  // A landing that must happen now: past the queue and a command in flight.
  void EmergencyLand(const std::string& why, DroneFlightReport* report) {
    if (report->landing_reason.empty()) {
      HM_LOG_WARN("drone: landing: {}", why);
      report->landing_reason = why;
    }
    {
      std::lock_guard<std::mutex> lock(action_mutex);
      actions.clear();
    }
    rc_active = false;
    (void)link->SendNow("land");
  }
};

DroneClient::DroneClient(const DroneClientOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}

DroneClient::~DroneClient() {
  impl_->done = true;
  if (impl_->link) impl_->link->Close();
}

StatusOr<std::unique_ptr<DroneClient>> DroneClient::Connect(const DroneClientOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  auto client = std::unique_ptr<DroneClient>(new DroneClient(options));
  Impl& m = *client->impl_;
  HM_ASSIGN_OR_RETURN(const CameraCalibration calibration,
                      LoadCameraCalibration(options.calibration));
  HM_ASSIGN_OR_RETURN(Undistorter undistorter, Undistorter::Make(calibration));
  m.camera = undistorter.camera();
  if (calibration.HasDistortion()) m.undistorter.emplace(std::move(undistorter));
  m.tracker_camera = m.camera;
  if (options.track_scale != 1.0) {
    PinholeCamera& t = m.tracker_camera;
    t.width = static_cast<int>(std::lround(m.camera.width * options.track_scale));
    t.height = static_cast<int>(std::lround(m.camera.height * options.track_scale));
    const double sx = static_cast<double>(t.width) / m.camera.width;
    const double sy = static_cast<double>(t.height) / m.camera.height;
    t.fx = m.camera.fx * sx;
    t.fy = m.camera.fy * sy;
    t.cx = (m.camera.cx + 0.5) * sx - 0.5;
    t.cy = (m.camera.cy + 0.5) * sy - 0.5;
  }
  m.tracker = std::make_unique<tracking::MonocularTracker>(m.tracker_camera, options.tracker);
  if (options.people_mask == "movenet") {
    people::SkeletonDetectorOptions d;
    d.type = "movenet";
    d.threads = 1;
    StatusOr<std::unique_ptr<people::SkeletonDetector>> detector = people::MakeSkeletonDetector(d);
    if (!detector.ok())
      return detector.status().WithContext(
          "the people detector for people-aware tracking (--people-mask none goes without)");
    m.people = std::move(*detector);
  }
  if (!options.server_host.empty()) {
    net::native::Hello hello;
    hello.client_name = options.client_name;
    hello.access_token = options.access_token;
    hello.calibration.color_camera = m.camera;
    hello.gravity_aligned = true;
    hello.max_in_flight = 2;
    const int port = options.server_port > 0 ? options.server_port : net::native::kDefaultPort;
    StatusOr<std::unique_ptr<NativeClient>> server =
        NativeClient::Connect(options.server_host, port, hello, std::chrono::milliseconds(10000));
    if (!server.ok())
      return server.status().WithContext(
          fmt::format("the mapping server at {}:{}", options.server_host, port));
    m.server = std::move(*server);
  }
  HM_ASSIGN_OR_RETURN(m.link, TelloLink::Connect(options.tello));
  if (!options.record_dir.empty()) {
    HM_ASSIGN_OR_RETURN(SequenceWriter w,
                        SequenceWriter::Create(options.record_dir, m.camera, std::nullopt));
    m.recorder.emplace(std::move(w));
  }
  return client;
}

void DroneClient::Post(const std::string& action) { impl_->Post(action); }

nlohmann::json DroneFlightReportJson(const DroneFlightReport& r) {
  nlohmann::json j = {
      {"seconds", r.seconds},
      {"pictures", r.pictures},
      {"damaged", r.damaged},
      {"tracked", r.tracked},
      {"lost", r.lost},
      {"people_detections", r.people_detections},
      {"pictures_with_people", r.pictures_with_people},
      {"phase", std::string(FlightPhaseName(r.phase))},
      {"metric_after_s", r.metric_after_s},
      {"training_missing", r.training_missing},
      {"metric_refused", r.metric_refused},
      {"sent", r.sent},
      {"replaced", r.replaced},
      {"server",
       {{"session", r.session_id},
        {"queued", r.queued},
        {"dropped", r.dropped},
        {"rejected", r.rejected},
        {"fused", r.server_fused}}},
      {"send_latency_ms", {{"median", r.send_latency_median_ms}, {"p95", r.send_latency_p95_ms}}},
      {"decode_ms", {{"median", r.decode_median_ms}, {"p95", r.decode_p95_ms}}},
      {"landing_reason", r.landing_reason},
      {"stream_error", r.stream_error},
      {"link",
       {{"commands", r.link.commands},
        {"replies", r.link.replies},
        {"timeouts", r.link.timeouts},
        {"error_replies", r.link.error_replies},
        {"states", r.link.states},
        {"malformed_states", r.link.malformed_states},
        {"datagrams", r.link.datagrams},
        {"units", r.link.units},
        {"pictures", r.link.pictures},
        {"damaged_pictures", r.link.damaged_pictures},
        {"decode_errors", r.link.decode_errors}}},
  };
  if (r.fit) {
    j["scale"] = {{"metres_per_unit", r.fit->scale},
                  {"sigma", r.fit->scale_sigma},
                  {"up_sigma_deg", r.fit->up_sigma_deg},
                  {"samples", r.fit->samples},
                  {"determined", r.fit->determined},
                  {"up_assumed", r.fit->up_assumed},
                  {"why", r.fit->why},
                  {"final_metres_per_unit", r.final_scale.value_or(r.fit->scale)},
                  {"floors", r.floors}};
  }
  return j;
}

StatusOr<DroneFlightReport> DroneClient::Fly(const std::vector<ScriptStep>& script,
                                             const std::function<void(const DroneStatus&)>& status,
                                             const std::atomic<bool>* stop) {
  Impl& m = *impl_;
  DroneFlightReport report;
  const Stopwatch watch;
  HM_RETURN_IF_ERROR(m.link->Do("streamon"));
  m.streamed = true;
  std::thread control([&m] { m.ControlLoop(); });
  std::thread heartbeat([&m] { m.HeartbeatLoop(); });
  std::thread sender([&m] { m.SenderLoop(); });
  std::atomic<bool> script_done{false};
  std::thread scripter([&] {
    for (const ScriptStep& step : script) {
      while (!m.done && watch.ElapsedS() < step.time_s)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (m.done) break;
      m.Post(step.action);
    }
    if (script.empty() || script.back().action != "end") m.Post("end");
    script_done = true;
  });

  std::string altitude_csv = "t,height_m,tof_cm\n", state_log, tracking_jsonl;
  std::vector<double> decode_ms;
  std::vector<people::Box2d> people_boxes;        // the last detection's
  std::deque<std::pair<double, double>> heights;  // the last 5 s of (time, tof height)
  double last_state_time = 0;
  double last_sent = -1e9, last_picture = watch.ElapsedS();
  int tracked_window = 0;
  double window_start = watch.ElapsedS();
  double fps = 0;
  Status failure;
  while (!m.ended) {
    if (stop != nullptr && *stop) {
      m.EmergencyLand("stopped by the user", &report);
      m.flying = false;
      break;
    }
    const std::optional<TimedState> state = m.link->LatestState();
    if (state && state->time_s != last_state_time) {
      last_state_time = state->time_s;
      heights.push_back({state->time_s, TelloTofHeightM(state->state.tof_cm)});
      while (heights.size() > 2 && heights.back().first - heights.front().first > 5.0)
        heights.pop_front();
      altitude_csv += fmt::format("{:.6f},{:.3f},{}\n", state->time_s,
                                  TelloTofHeightM(state->state.tof_cm), state->state.tof_cm);
      std::string text = FormatTelloState(state->state);
      state_log += fmt::format("{:.6f} {}\n", state->time_s, text.substr(0, text.size() - 2));
    }
    if (m.flying && m.link->StateAge() > m.options.link_loss_s) {
      m.EmergencyLand(fmt::format("no state from the Tello for {:.1f} s", m.link->StateAge()),
                      &report);
      m.flying = false;
      break;
    }
    if (m.flying && state && state->state.battery_percent < m.options.low_battery_percent) {
      m.EmergencyLand(fmt::format("battery at {} %", state->state.battery_percent), &report);
      std::this_thread::sleep_for(std::chrono::milliseconds(3000));
      m.flying = false;
      break;
    }
    std::optional<TelloPicture> picture = m.link->NextPicture(std::chrono::milliseconds(100));
    if (!picture) {
      if (watch.ElapsedS() - last_picture > m.options.video_timeout_s) {
        failure = IoError(fmt::format("no video from the Tello for {:g} s after streamon",
                                      m.options.video_timeout_s));
        m.EmergencyLand("no video", &report);
        m.flying = false;
        break;
      }
      continue;
    }
    last_picture = watch.ElapsedS();
    ++report.pictures;
    decode_ms.push_back(picture->decode_ms);
    if (picture->damaged) {  // a lost datagram: not streamed until the next clean key frame
      ++report.damaged;
      if (!m.options.track_damaged) continue;
    }
    ColorImage image = std::move(picture->rgb);
    if (m.undistorter) {
      StatusOr<ColorImage> u = m.undistorter->Apply(image);
      if (!u.ok()) {
        failure = u.status().WithContext("the Tello's video does not match the calibration");
        m.EmergencyLand("the video does not match the calibration", &report);
        m.flying = false;
        break;
      }
      image = std::move(*u);
    } else if (image.width() != m.camera.width || image.height() != m.camera.height) {
      failure = InvalidArgumentError(
          fmt::format("the Tello's video is {}x{}, the calibration {}x{}", image.width(),
                      image.height(), m.camera.width, m.camera.height));
      m.EmergencyLand("the video does not match the calibration", &report);
      m.flying = false;
      break;
    }
    // The picture the tracker sees (track_scale), and the people's boxes kept out of it.
    ColorImage small;
    if (m.tracker_camera.width != image.width()) {
      small = ColorImage(m.tracker_camera.width, m.tracker_camera.height);
      const cv::Mat src(image.height(), image.width(), CV_8UC3, image.data());
      cv::Mat dst(small.height(), small.width(), CV_8UC3, small.data());
      cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
    }
    const ColorImage& seen = small.empty() ? image : small;
    if (m.people && (report.pictures - 1) % m.options.people_every == 0) {
      people::DetectorFrame d;
      d.color = &seen;
      d.camera = m.tracker_camera;
      StatusOr<std::vector<people::DetectedPerson>> found = m.people->Detect(d);
      if (found.ok()) {
        people_boxes.clear();
        for (const people::DetectedPerson& p : *found) people_boxes.push_back(p.image.box_px);
        report.people_detections += static_cast<int>(people_boxes.size());
      } else {
        HM_LOG_WARN("drone: people detection: {}", found.status().message());
      }
    }
    std::optional<Mask> exclude;
    if (!people_boxes.empty()) {
      ++report.pictures_with_people;
      exclude.emplace(seen.width(), seen.height(), 0);
      for (const people::Box2d& b : people_boxes) {
        const double gx = m.options.people_margin * b.width(),
                     gy = m.options.people_margin * b.height();
        const int x0 = std::max(0, static_cast<int>(b.min_x - gx));
        const int y0 = std::max(0, static_cast<int>(b.min_y - gy));
        const int x1 = std::min(seen.width() - 1, static_cast<int>(b.max_x + gx));
        const int y1 = std::min(seen.height() - 1, static_cast<int>(b.max_y + gy));
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) (*exclude)(x, y) = kMaskOn;
        }
      }
    }
    StatusOr<tracking::TrackResult> r = m.tracker->Track(seen, exclude ? &*exclude : nullptr);
    if (!r.ok()) {
      failure = r.status();
      m.EmergencyLand("the tracker failed", &report);
      m.flying = false;
      break;
    }
    if (m.training_request.exchange(false)) m.trainer.StartTraining();
    if (m.metric_request.exchange(false)) {
      if (Status s = m.trainer.FinishTraining(); !s.ok()) {
        HM_LOG_WARN("drone: {}", s.message());
        report.metric_refused = s.message();
      }
    }
    const double captured = picture->capture_time_s.value_or(picture->time_s);
    std::optional<double> altitude;
    if (r->has_pose) {
      ++report.tracked;
      ++tracked_window;
      altitude = HeightAt(heights, captured, m.options.altitude_max_age_s);
      const FlightPhase before = m.trainer.phase();
      m.trainer.Observe(r->world_from_camera.translation(), altitude);
      if (before != FlightPhase::kMetric && m.trainer.phase() == FlightPhase::kMetric)
        HM_LOG_INFO("drone: metric after {:.1f} s: {:.4f} m per unit (sigma {:.2f} %)",
                    watch.ElapsedS(), m.trainer.fit()->scale, 100 * m.trainer.fit()->scale_sigma);
    } else if (r->state == tracking::TrackingState::kLost) {
      ++report.lost;
    }
    if (m.trainer.phase() == FlightPhase::kMetric && report.metric_after_s < 0)
      report.metric_after_s = watch.ElapsedS();
    std::optional<Rigid3d> world;
    if (r->has_pose)
      world = m.trainer.Follow(captured, r->world_from_camera,
                               r->keyframe ? &r->keyframe_points : nullptr, altitude);
    tracking_jsonl += fmt::format(
        "{{\"t\": {:.6f}, \"picture\": {}, \"state\": \"{}\", \"quality\": {:.3f}, "
        "\"tracks\": {}, \"phase\": \"{}\"}}\n",
        captured, picture->index, tracking::TrackingStateName(r->state), r->quality, r->tracks,
        FlightPhaseName(m.trainer.phase()));
    if (world) report.trajectory.push_back({captured, *world});
    if (world && !picture->damaged && captured - last_sent >= 1.0 / m.options.send_rate_hz - 1e-3) {
      Frame frame;
      frame.index = picture->capture_index >= 0 ? picture->capture_index : picture->index;
      frame.timestamp_s = captured;
      frame.color = std::move(image);
      frame.color_camera = m.camera;
      frame.world_from_camera = *world;
      m.Offer(std::move(frame), captured);
      last_sent = captured;
    }
    if (status) {
      if (watch.ElapsedS() - window_start > 1.0) {
        fps = tracked_window / (watch.ElapsedS() - window_start);
        tracked_window = 0;
        window_start = watch.ElapsedS();
      }
      DroneStatus st;
      st.phase = m.trainer.phase();
      st.tracking = std::string(tracking::TrackingStateName(r->state));
      st.quality = r->quality;
      if (state) {
        st.battery_percent = state->state.battery_percent;
        st.height_m = TelloTofHeightM(state->state.tof_cm);
      }
      if (m.trainer.fit()) {
        st.scale = m.trainer.CurrentScale();
        st.scale_sigma = m.trainer.fit()->scale_sigma;
      }
      st.missing = m.trainer.Missing();
      st.fps = fps;
      {
        std::lock_guard<std::mutex> lock(m.slot_mutex);
        st.sent = m.sent;
      }
      if (m.server) {
        st.queued = m.server->queued();
        st.dropped = m.server->dropped();
      }
      status(st);
    }
  }
  // Wind down: the script, the control (a landing in flight finishes first), the sender.
  m.done = true;
  m.action_cv.notify_all();
  scripter.join();
  control.join();
  heartbeat.join();
  sender.join();
  // No wait for its reply: a Tello that stopped answering must not hold the wind-down.
  if (m.streamed) (void)m.link->SendNow("streamoff");
  report.phase = m.trainer.phase();
  report.fit = m.trainer.fit();
  report.final_scale = m.trainer.CurrentScale();
  if (m.trainer.phase() != FlightPhase::kMetric) report.training_missing = m.trainer.Missing();
  report.floors = m.trainer.floors();
  report.sent = m.sent;
  report.replaced = m.replaced;
  report.stream_error = m.stream_error;
  report.send_latency_median_ms = Percentile(m.latencies_ms, 0.5);
  report.send_latency_p95_ms = Percentile(m.latencies_ms, 0.95);
  report.decode_median_ms = Percentile(decode_ms, 0.5);
  report.decode_p95_ms = Percentile(decode_ms, 0.95);
  if (m.server) {
    if (m.stream_error.empty()) {
      StatusOr<net::native::EndAck> end = m.server->Finish();
      if (end.ok()) {
        report.server_fused = end->frames_fused;
      } else {
        report.stream_error = end.status().message();
      }
    }
    report.session_id = m.server->session_id();
    report.queued = m.server->queued();
    report.dropped = m.server->dropped();
    report.rejected = m.server->rejected();
  }
  if (m.recorder) {
    const auto& dir = m.recorder->dir();
    HM_RETURN_IF_ERROR(m.record_status);
    HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "altitude.csv", altitude_csv));
    HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "state.log", state_log));
    HM_RETURN_IF_ERROR(WriteTumTrajectory(dir / "trajectory.tum", report.trajectory));
    HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "tracking.jsonl", tracking_jsonl));
  }
  report.link = m.link->stats();
  report.seconds = watch.ElapsedS();
  if (m.recorder)
    HM_RETURN_IF_ERROR(
        WriteJsonFile(m.recorder->dir() / "flight.json", DroneFlightReportJson(report)));
  if (!failure.ok()) return failure;
  return report;
}

}  // namespace hybridmap::drone
