#pragma once
/// `hybridmap drone`: the paper's drone client, made robust. Video and state from a Tello (or the
/// emulator) through the SDK link -> undistortion -> the monocular tracker -> the flight phases
/// with the continuous metric-scale estimator (flight.h) -> scaled, gravity-aligned frames to a
/// mapping server on the native protocol. Control from a script (flight.h) or posted actions
/// (the keyboard). Safety: `rc` clamped, a landing when the state stops for `link_loss_s` or the
/// battery falls below `low_battery_percent`, nothing sent before the scale is known, no
/// damaged picture streamed, no frame sent with a pose that is not its own.
///
/// Threads: the caller's (pictures, tracking, phases), control (actions, one Tello command at a
/// time), the `rc` heartbeat, and the sender (one frame slot: a frame the server is too slow for
/// is replaced by the newer one and counted); the link's own three.

#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/drone/flight.h"
#include "hybridmap/drone/tello_link.h"
#include "hybridmap/io/trajectory_io.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/tracking/monocular_tracker.h"

namespace hybridmap::drone {

struct DroneClientOptions {
  TelloLinkOptions tello;
  /// The mapping server (native protocol); an empty host: fly and record without streaming.
  std::string server_host = "127.0.0.1";
  int server_port = 0;  // 0: the native protocol's default
  std::string access_token;
  std::string client_name = "hybridmap-drone";
  /// The camera: a calibration file or preset (io/camera_calibration.h), the Tello's by default.
  std::string calibration = "tello";
  tracking::TrackerOptions tracker;
  /// The tracker sees each picture at this share of its size (0.5 at the Tello's 960x720: some
  /// four times faster); the frames streamed keep their size, the poses are the same.
  double track_scale = 1.0;
  MetricTrainerOptions scale;
  /// Metric frames are streamed at most this often (Hz; the server maps at some 5 Hz).
  double send_rate_hz = 10;
  int jpeg_quality = 90;
  /// A folder to record the flight in: the frames streamed with their poses (a sequence that
  /// `run` and `replay` take), trajectory.tum (every metric pose), tracking.jsonl (each
  /// picture's tracking state and flight phase), altitude.csv, state.log, flight.json (the
  /// report).
  std::string record_dir;
  /// Safety.
  double link_loss_s = 1.0;
  int low_battery_percent = 10;
  double rc_rate_hz = 20;
  /// An altitude older than this (s) is not used for the scale.
  double altitude_max_age_s = 0.3;
  /// People-aware tracking: "movenet" finds the people (the people models' MoveNet, one
  /// thread) in every `people_every`-th picture the tracker sees, and no feature is taken inside
  /// their boxes (grown by `people_margin` of their size) until the next detection; "none"
  /// leaves it to PnP-RANSAC's rigidity test.
  std::string people_mask = "movenet";
  int people_every = 3;
  double people_margin = 0.15;
  /// Pictures damaged by lost datagrams (concealed by the decoder, every one up to the next
  /// clean key frame) are tracked (their damage is local, and RANSAC takes it) but never
  /// streamed; false: skipped altogether.
  bool track_damaged = true;
  /// After `streamon`, no picture for this long ends the flight (land).
  double video_timeout_s = 10;
  Status Validate() const;
};

/// What the status line shows, after every picture.
struct DroneStatus {
  FlightPhase phase = FlightPhase::kInitial;
  std::string tracking = "initialising";
  double quality = 0;
  int battery_percent = -1;
  double height_m = 0;
  std::optional<double> scale;        // metres per tracker unit
  std::optional<double> scale_sigma;  // its share
  std::string missing;                // what the training still needs
  double fps = 0;                     // pictures tracked per second
  int sent = 0, queued = 0, dropped = 0;
};

struct DroneFlightReport {
  int pictures = 0, damaged = 0, tracked = 0, lost = 0;  // damaged: tracked, not sent
  int people_detections = 0, pictures_with_people = 0;   // people_mask movenet
  int sent = 0, replaced = 0;  // replaced: a newer frame took the slot before it went out
  int queued = 0, dropped = 0, rejected = 0;  // the server's acks
  FlightPhase phase = FlightPhase::kInitial;
  std::optional<tracking::AltitudeFit> fit;
  /// The scale at the end (the fit's, followed by the floors) and the floors seen.
  std::optional<double> final_scale;
  int floors = 0;
  double metric_after_s = -1;  // from the start to the metric phase
  /// What the training still needed when the flight ended ("" once metric).
  std::string training_missing;
  /// What it needed when the script's `metric` action came, if it came too early.
  std::string metric_refused;
  std::string landing_reason;  // why the client landed by itself, if it did
  std::string stream_error;    // why streaming stopped early (the server went away)
  std::uint64_t session_id = 0;
  std::uint64_t server_fused = 0;
  /// From a picture's capture (the emulator's stamp; else its receipt) to its frame being
  /// handed to the server's socket (ms), median and 95th percentile.
  double send_latency_median_ms = 0, send_latency_p95_ms = 0;
  /// From a picture's last datagram to its decoded picture (ms), median and 95th percentile.
  double decode_median_ms = 0, decode_p95_ms = 0;
  TelloLinkStats link;
  double seconds = 0;
  /// Every metric pose (each tracked picture once metric, sent or not), at capture times.
  Trajectory trajectory;
};

/// The report as JSON (the trajectory left out): what `--record` writes as flight.json.
nlohmann::json DroneFlightReportJson(const DroneFlightReport& report);

class DroneClient {
 public:
  /// Connects the Tello link (SDK mode) and the server; loads the calibration.
  static StatusOr<std::unique_ptr<DroneClient>> Connect(const DroneClientOptions& options);
  ~DroneClient();

  /// Queues an action: a Tello command, `rc a b c d`, or `training`, `metric`, `end`
  /// (flight.h). Thread-safe.
  void Post(const std::string& action);
  /// Flies: `streamon`, then the script's steps at their times (and posted actions), tracking
  /// every picture, until `end` (or the script's last step) and the landing, or `stop`. Lands
  /// when it must; the stream to the server is finished and the recording written either way.
  StatusOr<DroneFlightReport> Fly(const std::vector<ScriptStep>& script,
                                  const std::function<void(const DroneStatus&)>& status = {},
                                  const std::atomic<bool>* stop = nullptr);

 private:
  explicit DroneClient(const DroneClientOptions& options);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hybridmap::drone
