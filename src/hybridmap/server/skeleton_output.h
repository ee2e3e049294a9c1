#pragma once
/// The people of one frame as JSON, as skeletons.jsonl lines and the Skeletons channel carry
/// them: [{"track_id", "keypoint_set", "keypoints": [[x, y, z, score], ...], "placement",
/// "distance_sigma", "evidence": [...], "posture", "image": {...}, "body": {...}}] (world,
/// metres). "placement": what set the distance from the camera (people::PlacementName);
/// "distance_sigma": its uncertainty (the standard deviation of its log; absent when measured
/// by depth); "evidence": each piece fused, {"source", "distance_m" (of the mid-hip),
/// "sigma"}; "posture": standing, sitting, bending or crouching, where estimated. "image" (for a
/// person seen in this frame): the detection it was placed from, {"keypoint_set", "keypoints": [[u,
/// v, score], ...] (pixels of the colour image), "box": [min_x, min_y, max_x, max_y], "score"}.
/// "body" (with body fitting on; absent for a person who could not be fitted):
/// {"root": [x, y, z], "shape": s, "torso_stretch_m": t, "rotations": [[w, x, y, z], ...]}, the
/// pose parameters of people/body_fitting.h: one rotation per model joint in the model's order
/// (BodyModelJson lists them), each relative to its parent, the root's world_from_model.

#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/io/body_model.h"
#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/body_plausibility.h"
#include "hybridmap/people/skeleton.h"
#include "hybridmap/pipeline/frame_pipeline.h"

namespace hybridmap {

inline nlohmann::json BodyPoseJson(const people::BodyPose& pose) {
  nlohmann::json rotations = nlohmann::json::array();
  for (const Eigen::Quaterniond& q : pose.local_rotations)
    rotations.push_back({q.w(), q.x(), q.y(), q.z()});
  return {{"root", {pose.root_world.x(), pose.root_world.y(), pose.root_world.z()}},
          {"shape", pose.shape},
          {"torso_stretch_m", pose.torso_stretch_m},
          {"rotations", rotations}};
}

/// The body model the "body" entries refer to: {"kind": "mpfb2" | "smpl", "source", "joints":
/// [{"name", "parent"}, ...]}.
inline nlohmann::json BodyModelJson(const BodyModel& model) {
  nlohmann::json joints = nlohmann::json::array();
  for (const BodyJoint& j : model.joints)
    joints.push_back({{"name", j.name}, {"parent", j.parent}});
  return {{"kind", model.kind == BodyModelKind::kSmpl ? "smpl" : "mpfb2"},
          {"source", model.source},
          {"joints", joints}};
}

/// Counts of skeletons that got no body for being implausible, per reason (indexed by
/// people::Implausibility): {"total": n, "keypoints": n, "not_upright": n, "bone_length": n,
/// "proportions": n, "joint_angle": n}.
template <typename Count>
nlohmann::json BodiesRejectedJson(const std::array<Count, people::kImplausibilityCount>& counts) {
  nlohmann::json j = nlohmann::json::object();
  Count total = 0;
  for (size_t i = 1; i < counts.size(); ++i) total += counts[i];
  j["total"] = total;
  for (size_t i = 1; i < counts.size(); ++i)
    j[people::ImplausibilityName(static_cast<people::Implausibility>(i))] = counts[i];
  return j;
}

/// Counts of frames not fused, per reason (indexed by NotFused): {"no_sensor_depth": n, ...}.
template <typename Count>
nlohmann::json NotFusedJson(const std::array<Count, kNotFusedCount>& counts) {
  nlohmann::json j = nlohmann::json::object();
  for (size_t r = 1; r < counts.size(); ++r) j[NotFusedName(static_cast<NotFused>(r))] = counts[r];
  return j;
}

/// A detection in the image: {"keypoint_set", "keypoints": [[u, v, score], ...], "box", "score"}.
inline nlohmann::json ImageSkeletonJson(const people::Skeleton2d& s) {
  nlohmann::json points = nlohmann::json::array();
  for (size_t k = 0; k < s.points_px.size(); ++k) {
    points.push_back(
        {s.points_px[k].x(), s.points_px[k].y(), k < s.scores.size() ? s.scores[k] : 1.0f});
  }
  return {{"keypoint_set", std::string(people::GetKeypointSet(s.keypoint_set).name)},
          {"keypoints", points},
          {"box", {s.box_px.min_x, s.box_px.min_y, s.box_px.max_x, s.box_px.max_y}},
          {"score", s.score}};
}

/// One world skeleton's own fields: {"keypoint_set", "keypoints": [[x, y, z, score], ...],
/// and where known "placement", "distance_sigma", "evidence", "posture"}.
inline nlohmann::json SkeletonPointsJson(const people::Skeleton& s) {
  nlohmann::json points = nlohmann::json::array();
  for (size_t k = 0; k < s.points_world.size(); ++k) {
    const Eigen::Vector3d& q = s.points_world[k];
    points.push_back({q.x(), q.y(), q.z(), k < s.scores.size() ? s.scores[k] : 1.0f});
  }
  nlohmann::json person = {
      {"keypoint_set", std::string(people::GetKeypointSet(s.keypoint_set).name)},
      {"keypoints", std::move(points)}};
  if (s.placement != people::Placement::kUnknown)
    person["placement"] = people::PlacementName(s.placement);
  if (s.distance_sigma > 0.0) person["distance_sigma"] = s.distance_sigma;
  if (!s.evidence.empty()) {
    nlohmann::json evidence = nlohmann::json::array();
    for (const people::DistanceEvidence& e : s.evidence) {
      evidence.push_back({{"source", people::PlacementName(e.source)},
                          {"distance_m", e.distance_m},
                          {"sigma", e.sigma}});
    }
    person["evidence"] = std::move(evidence);
  }
  if (s.posture != people::Posture::kUnknown) person["posture"] = people::PostureName(s.posture);
  return person;
}

/// `bodies` is empty or parallel to `skeletons`.
inline nlohmann::json SkeletonsJson(
    const std::vector<people::Skeleton>& skeletons,
    const std::vector<std::optional<people::BodyPose>>& bodies = {}) {
  nlohmann::json list = nlohmann::json::array();
  for (size_t i = 0; i < skeletons.size(); ++i) {
    const people::Skeleton& s = skeletons[i];
    nlohmann::json person = {{"track_id", s.track_id}};
    person.update(SkeletonPointsJson(s));
    if (s.image) person["image"] = ImageSkeletonJson(*s.image);
    if (i < bodies.size() && bodies[i]) person["body"] = BodyPoseJson(*bodies[i]);
    list.push_back(std::move(person));
  }
  return list;
}

/// The frame's detections that could not be placed in the world (no depth, the floor not
/// known), as ImageSkeletonJson each: seen, but not tracked nor published in 3D.
inline nlohmann::json UnplacedJson(const std::vector<people::DetectedPerson>& detections) {
  nlohmann::json list = nlohmann::json::array();
  for (const people::DetectedPerson& p : detections) {
    if (!p.world && !p.mask_only) list.push_back(ImageSkeletonJson(p.image));
  }
  return list;
}

/// One skeletons.jsonl line: {"frame", "timestamp_s", "people": SkeletonsJson} (`serve` adds
/// "session"), and "unplaced": UnplacedJson when `detections` holds people not placed.
inline nlohmann::json SkeletonsLine(const Frame& frame,
                                    const std::vector<people::Skeleton>& skeletons,
                                    const std::vector<std::optional<people::BodyPose>>& bodies,
                                    const std::vector<people::DetectedPerson>& detections = {}) {
  nlohmann::json line = {{"frame", frame.index},
                         {"timestamp_s", frame.timestamp_s},
                         {"people", SkeletonsJson(skeletons, bodies)}};
  nlohmann::json unplaced = UnplacedJson(detections);
  if (!unplaced.empty()) line["unplaced"] = std::move(unplaced);
  return line;
}

}  // namespace hybridmap
