#include "hybridmap/tracking/sequence_tracking.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/sequence_writer.h"

namespace hybridmap::tracking {

namespace fs = std::filesystem;

Status SequenceTrackingOptions::Validate() const {
  HM_RETURN_IF_ERROR(tracker.Validate());
  HM_RETURN_IF_ERROR(floor.Validate());
  return config::CheckDeclared(*this);
}

namespace {

// The paper's scale, with the up axis from the position changes that went with rising
// altitude and the floor from the first sample; as an AltitudeFit so that it applies alike.
StatusOr<AltitudeFit> PaperFit(const std::vector<Eigen::Vector3d>& positions,
                               const std::vector<double>& altitudes, double min_step_m) {
  HM_ASSIGN_OR_RETURN(const double scale, PaperScale(positions, altitudes, min_step_m));
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  size_t last = 0;
  for (size_t i = 1; i < positions.size(); ++i) {
    const double dh = altitudes[i] - altitudes[last];
    if (std::abs(dh) < min_step_m) continue;
    up += (dh > 0 ? 1.0 : -1.0) * (positions[i] - positions[last]);
    last = i;
  }
  AltitudeFit fit;
  fit.scale = scale;
  fit.up = up.norm() > 0 ? Eigen::Vector3d(up.normalized()) : Eigen::Vector3d::UnitZ();
  fit.floor_offset_m = altitudes.front() - scale * fit.up.dot(positions.front());
  fit.samples = static_cast<int>(positions.size());
  double sum = 0;
  for (size_t i = 0; i < positions.size(); ++i) {
    const double r = scale * fit.up.dot(positions[i]) + fit.floor_offset_m - altitudes[i];
    sum += r * r;
  }
  fit.residual_rms_m = std::sqrt(sum / positions.size());
  fit.determined = true;  // the paper's estimator does not know its uncertainty
  return fit;
}

// The fit's scale holds where the altitude changed: the time its changes centre on.
double AnchorTime(const SequenceTracking& tracking) {
  double sum_w = 0, sum_wt = 0;
  std::optional<double> last;
  for (const int i : tracking.posed) {
    const TrackedFrame& f = tracking.frames[static_cast<size_t>(i)];
    if (!f.altitude_m) continue;
    if (last) {
      const double w = std::abs(*f.altitude_m - *last);
      sum_w += w;
      sum_wt += w * f.t;
    }
    last = f.altitude_m;
  }
  return sum_w > 0 ? sum_wt / sum_w : tracking.frames[static_cast<size_t>(tracking.posed[0])].t;
}

// Poses into the world with the scale of their time: each step of the path scaled by the
// scale at its time, the up axis from the floors when they give one, and the heights put on
// the floor by the altitudes (their median offset from the path's).
void FollowDrift(const ScaleDriftOptions& options, AltitudeFit* fit, SequenceTracking* out) {
  ScaleDrift drift(AnchorTime(*out), fit->scale, fit->scale_sigma, fit->up, options);
  for (const TrackedFrame& f : out->frames) {
    if (!f.result.has_pose || !f.result.keyframe || !f.altitude_m) continue;
    drift.AddKeyframe(f.t, f.result.world_from_camera.translation(), f.result.keyframe_points,
                      *f.altitude_m);
  }
  out->floor_observations = static_cast<int>(drift.observations().size());
  out->floor_rejected = drift.rejected();
  if (const std::optional<Eigen::Vector3d> up = drift.FloorUp()) {
    fit->up = *up;
    out->up_source = "floor";
  }
  std::vector<double> times;
  for (const TimedPose& p : out->poses) times.push_back(p.t);
  out->pose_scale = drift.Smoothed(times);
  const Rigid3d rotation = fit->WorldRotation();
  Eigen::Vector3d previous_tracker = Eigen::Vector3d::Zero(), previous_world;
  std::vector<double> offsets;  // altitude - the path's height
  for (size_t k = 0; k < out->poses.size(); ++k) {
    TimedPose& p = out->poses[k];
    const Eigen::Vector3d tracker = p.pose.translation();
    const Eigen::Vector3d world =
        k == 0
            ? Eigen::Vector3d(out->pose_scale[0] * (rotation * tracker))
            : Eigen::Vector3d(previous_world + 0.5 * (out->pose_scale[k - 1] + out->pose_scale[k]) *
                                                   (rotation * (tracker - previous_tracker)));
    previous_tracker = tracker;
    previous_world = world;
    p.pose = Rigid3d(rotation.rotation() * p.pose.rotation(), world);
    const TrackedFrame& f = out->frames[static_cast<size_t>(out->posed[k])];
    if (f.altitude_m) offsets.push_back(*f.altitude_m - world.z());
  }
  if (offsets.empty()) return;
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
  const double floor = offsets[offsets.size() / 2];
  for (TimedPose& p : out->poses) {
    p.pose = Rigid3d(p.pose.rotation(), p.pose.translation() + Eigen::Vector3d(0, 0, floor));
  }
}

}  // namespace

StatusOr<SequenceTracking> TrackSequence(const FrameSource& source,
                                         const std::vector<AltitudeSample>* altitude,
                                         const SequenceTrackingOptions& options,
                                         const std::function<void(int, int, double)>& progress,
                                         const ExclusionMasks& exclude) {
  HM_RETURN_IF_ERROR(options.Validate());
  if (source.size() == 0) return InvalidArgumentError(source.name() + " has no frames");
  HM_ASSIGN_OR_RETURN(const Frame first, source.Read(0));
  MonocularTracker tracker(first.color_camera, options.tracker);
  SequenceTracking out;
  const auto start = std::chrono::steady_clock::now();
  double tracking_s = 0;
  double lost_since = -1;
  for (int i = 0; i < source.size(); ++i) {
    HM_ASSIGN_OR_RETURN(const Frame frame, source.Read(i));
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<Mask> mask;
    if (exclude) {
      StatusOr<std::optional<Mask>> m = exclude(frame);
      if (!m.ok()) {
        return m.status().WithContext(
            fmt::format("{} frame {}: its exclusion mask", source.name(), frame.index));
      }
      mask = std::move(*m);
      out.masked_frames += mask.has_value();
    }
    StatusOr<TrackResult> tracked = tracker.Track(frame.color, mask ? &*mask : nullptr);
    if (!tracked.ok()) {
      return tracked.status().WithContext(fmt::format("{} frame {}", source.name(), frame.index));
    }
    const TrackResult& r = *tracked;
    tracking_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    TrackedFrame f{i, frame.index, frame.timestamp_s, r, std::nullopt};
    if (altitude != nullptr)
      f.altitude_m = AltitudeAt(*altitude, frame.timestamp_s, options.altitude_max_gap_s);
    if (r.has_pose) {
      if (out.first_tracked < 0) out.first_tracked = i;
      ++out.tracked;
      out.poses.push_back({frame.timestamp_s, r.world_from_camera});
      out.posed.push_back(i);
      if (lost_since >= 0) out.longest_loss_s = std::max(out.longest_loss_s, f.t - lost_since);
      lost_since = -1;
    } else if (out.first_tracked >= 0) {
      ++out.lost;
      if (lost_since < 0) lost_since = out.frames.back().t;
    }
    out.frames.push_back(std::move(f));
    if (progress) {
      progress(i + 1, source.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
  }
  if (lost_since >= 0) {
    out.longest_loss_s = std::max(out.longest_loss_s, out.frames.back().t - lost_since);
  }
  out.seconds = tracking_s;
  // The poses of the keyframes were refined after they were reported; the per-frame poses are
  // what an online user had, and are kept.

  // Scale and gravity.
  out.scale_method = options.scale;
  std::vector<Eigen::Vector3d> positions;
  std::vector<double> altitudes;
  for (size_t k = 0; k < out.posed.size(); ++k) {
    const TrackedFrame& f = out.frames[static_cast<size_t>(out.posed[k])];
    if (!f.altitude_m) continue;
    positions.push_back(out.poses[k].pose.translation());
    altitudes.push_back(*f.altitude_m);
  }
  out.altitude_samples = static_cast<int>(positions.size());
  if (out.tracked == 0) {
    out.scale_note = "the tracker never initialised: no poses";
    return out;
  }
  if (options.scale == "none") {
    out.scale_note = "scale none: the tracker's own frame and unit";
    return out;
  }
  if (altitude == nullptr || altitude->empty()) {
    out.scale_note = "no altitude: the poses are in the tracker's own frame and unit";
    return out;
  }
  if (positions.size() < 5) {
    out.scale_note = fmt::format(
        "only {} tracked frames have an altitude within {} s: the poses are in the tracker's "
        "own frame and unit",
        positions.size(), options.altitude_max_gap_s);
    return out;
  }
  StatusOr<AltitudeFit> fit = options.scale == "paper"
                                  ? PaperFit(positions, altitudes, options.paper_min_step_m)
                                  : FitAltitude(positions, altitudes, options.fit);
  if (!fit.ok()) {
    out.scale_note = "the altitude does not give a scale: " + fit.status().message();
    return out;
  }
  out.fit = *fit;
  if (!fit->determined) {
    out.scale_note = "the altitude does not determine the scale: " + fit->why;
    return out;
  }
  if (options.drift == "floor" && options.scale == "fit") {
    FollowDrift(options.floor, &*out.fit, &out);
  } else {
    const Rigid3d rotation = fit->WorldRotation();
    for (TimedPose& p : out.poses) {
      p.pose = Rigid3d(rotation.rotation() * p.pose.rotation(), fit->ToWorld(p.pose.translation()));
    }
  }
  out.metric = true;
  return out;
}

void TransformPoses(double scale, const Rigid3d& rotation_translation, SequenceTracking* tracking) {
  for (TimedPose& p : tracking->poses) {
    p.pose = Rigid3d(rotation_translation.rotation() * p.pose.rotation(),
                     rotation_translation.rotation() * (scale * p.pose.translation()) +
                         rotation_translation.translation());
  }
}

Status WriteTrackedSequence(const FrameSource& source, const SequenceTracking& tracking,
                            const fs::path& dir) {
  if (tracking.poses.empty()) {
    return FailedPreconditionError(fmt::format(
        "{}: the tracker never initialised (no frame has a pose), so there is no sequence to "
        "write; {}",
        source.name(), tracking.scale_note));
  }
  HM_ASSIGN_OR_RETURN(const Frame first, source.Read(tracking.posed.front()));
  HM_ASSIGN_OR_RETURN(SequenceWriter writer,
                      SequenceWriter::Create(dir, first.color_camera, std::nullopt));
  std::string altitude_csv = "t,height_m\n";
  for (size_t k = 0; k < tracking.posed.size(); ++k) {
    HM_ASSIGN_OR_RETURN(Frame frame, source.Read(tracking.posed[k]));
    frame.depth.reset();
    frame.world_from_camera = tracking.poses[k].pose;
    HM_RETURN_IF_ERROR(writer.Write(frame));
    const TrackedFrame& f = tracking.frames[static_cast<size_t>(tracking.posed[k])];
    if (f.altitude_m) altitude_csv += fmt::format("{:.6f},{:.4f}\n", f.t, *f.altitude_m);
  }
  HM_RETURN_IF_ERROR(WriteTumTrajectory(dir / "trajectory.tum", tracking.poses));
  if (tracking.altitude_samples > 0)
    HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "altitude.csv", altitude_csv));
  std::string lines;
  int pose = 0;  // index into tracking.poses
  for (const TrackedFrame& f : tracking.frames) {
    nlohmann::json j = {{"index", f.index},
                        {"t", f.t},
                        {"state", TrackingStateName(f.result.state)},
                        {"tracks", f.result.tracks},
                        {"inliers", f.result.inliers},
                        {"quality", std::round(f.result.quality * 1000) / 1000},
                        {"keyframe", f.result.keyframe}};
    if (f.altitude_m) j["altitude_m"] = *f.altitude_m;
    if (f.result.has_pose && static_cast<size_t>(pose) < tracking.pose_scale.size())
      j["metres_per_unit"] = tracking.pose_scale[static_cast<size_t>(pose)];
    pose += f.result.has_pose ? 1 : 0;
    lines += j.dump() + "\n";
  }
  HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "tracking.jsonl", lines));
  nlohmann::json summary = {
      {"source", source.name()},
      {"frames", tracking.frames.size()},
      {"tracked", tracking.tracked},
      {"lost", tracking.lost},
      {"first_tracked_index", tracking.frames[static_cast<size_t>(tracking.first_tracked)].index},
      {"longest_loss_s", tracking.longest_loss_s},
      {"tracking_s", tracking.seconds},
      {"metric", tracking.metric},
      {"altitude_samples", tracking.altitude_samples},
      {"masked_frames", tracking.masked_frames}};
  nlohmann::json scale = {{"method", tracking.scale_method}};
  if (!tracking.scale_note.empty()) scale["note"] = tracking.scale_note;
  if (tracking.fit) {
    const AltitudeFit& f = *tracking.fit;
    scale["metres_per_unit"] = f.scale;
    scale["sigma"] = f.scale_sigma;
    scale["up_in_tracker_frame"] = {f.up.x(), f.up.y(), f.up.z()};
    scale["up_sigma_deg"] = f.up_sigma_deg;
    scale["floor_offset_m"] = f.floor_offset_m;
    scale["residual_rms_m"] = f.residual_rms_m;
    scale["determined"] = f.determined;
    scale["up_assumed"] = f.up_assumed;
    if (!f.why.empty()) scale["why"] = f.why;
  }
  if (!tracking.pose_scale.empty()) {
    const auto [lo, hi] =
        std::minmax_element(tracking.pose_scale.begin(), tracking.pose_scale.end());
    scale["drift"] = {{"method", "floor"},
                      {"up_from", tracking.up_source},
                      {"floors", tracking.floor_observations},
                      {"floors_dropped", tracking.floor_rejected},
                      {"metres_per_unit_min", *lo},
                      {"metres_per_unit_max", *hi}};
  }
  summary["scale"] = scale;
  summary["frame"] = tracking.metric ? "metres, z up, z = 0 the floor"
                                     : "the tracker's: the first camera, its first baseline 1";
  return WriteJsonFile(dir / "tracking.json", summary);
}

}  // namespace hybridmap::tracking
