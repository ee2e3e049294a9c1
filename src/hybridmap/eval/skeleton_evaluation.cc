#include "hybridmap/eval/skeleton_evaluation.h"

#include <algorithm>
#include <map>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/eval/eval_internal.h"
#include "hybridmap/eval/skeleton_files.h"

namespace hybridmap {
namespace {

// COCO-17 indices scored by each evaluation set.
StatusOr<std::vector<int>> EvaluatedCocoJoints(const std::string& name) {
  std::vector<int> joints;
  if (name == "coco17") {
    for (int k = 0; k < people::coco17::kCount; ++k) joints.push_back(k);
  } else if (name == "body12") {
    for (int k = people::coco17::kLeftShoulder; k < people::coco17::kCount; ++k) {
      joints.push_back(k);
    }
  } else {
    return InvalidArgumentError("keypoint set '" + name +
                                "' cannot be evaluated (known: coco17, body12)");
  }
  return joints;
}

}  // namespace

StatusOr<SkeletonSequenceEvaluation> EvaluateSkeletonFiles(
    const std::filesystem::path& detections_path, const std::filesystem::path& truth_path,
    const SkeletonEvaluationOptions& options) {
  if (!(options.metrics.pck_threshold_m > 0.0) || !(options.metrics.match_gate_m > 0.0)) {
    return InvalidArgumentError("the PCK threshold and the match gate must be > 0");
  }
  if (options.min_visible < 0 || options.min_visible > people::coco17::kCount) {
    return InvalidArgumentError("min_visible must be in [0, 17], got " +
                                std::to_string(options.min_visible));
  }
  HM_ASSIGN_OR_RETURN(const std::vector<int> coco_joints,
                      EvaluatedCocoJoints(options.keypoint_set));
  HM_ASSIGN_OR_RETURN(const std::vector<FileSkeletonFrame> detected,
                      ReadDetectionsJsonl(detections_path));
  HM_ASSIGN_OR_RETURN(const std::vector<FileSkeletonFrame> truth,
                      ReadGroundTruthSkeletons(truth_path));
  std::map<int, const FileSkeletonFrame*> truth_by_frame;
  for (const FileSkeletonFrame& f : truth) truth_by_frame[f.frame] = &f;
  eval_internal::JointMapper mapper(coco_joints);
  SkeletonSequenceEvaluation out;
  for (const FileSkeletonFrame& det_frame : detected) {
    const std::string where = detections_path.string() + ":" + std::to_string(det_frame.line) +
                              " (frame " + std::to_string(det_frame.frame) + ")";
    const auto t = truth_by_frame.find(det_frame.frame);
    if (t == truth_by_frame.end()) {
      return NotFoundError(where + ": the frame is not in " + truth_path.string());
    }
    std::vector<SkeletonPose> gt_poses;
    std::vector<const std::string*> gt_activity;
    for (const FilePerson& p : t->second->people) {
      const auto set = p.sets.find("coco17");
      if (set == p.sets.end()) {
        return DataLossError(truth_path.string() + ": frame " + std::to_string(det_frame.frame) +
                             ", person " + std::to_string(p.id) + ": no coco17 keypoints");
      }
      const KeypointList& k = set->second;
      if (k.points.size() != people::coco17::kCount) {
        return DataLossError(truth_path.string() + ": frame " + std::to_string(det_frame.frame) +
                             ", person " + std::to_string(p.id) + ": coco17 has " +
                             std::to_string(k.points.size()) + " keypoints, not 17");
      }
      int visible = 0;
      for (float c : k.confidence) visible += c > 0.5f ? 1 : 0;
      if (visible == 0) continue;  // out of view
      SkeletonPose pose;
      pose.evaluate = visible >= options.min_visible;
      pose.id = p.id;
      for (int j : coco_joints) {
        pose.points.push_back(k.points[static_cast<size_t>(j)]);
        pose.valid.push_back(!options.visible_joints_only ||
                             k.confidence[static_cast<size_t>(j)] > 0.5f);
      }
      gt_poses.push_back(std::move(pose));
      gt_activity.push_back(&p.activity);
    }
    std::vector<SkeletonPose> det_poses;
    for (const FilePerson& p : det_frame.people) {
      for (const auto& [set_name, k] : p.sets) {
        StatusOr<const std::vector<int>*> index = mapper.For(set_name);
        if (!index.ok()) {
          return index.status().WithContext(where);
        }
        const int size =
            static_cast<int>(people::GetKeypointSet(*people::ParseKeypointSet(set_name)).size());
        if (static_cast<int>(k.points.size()) != size) {
          return DataLossError(where + ": a " + set_name + " person has " +
                               std::to_string(k.points.size()) + " keypoints, not " +
                               std::to_string(size));
        }
        SkeletonPose pose;
        pose.id = p.id;
        for (int src : **index) {
          const bool ok = src >= 0 && k.confidence[static_cast<size_t>(src)] >= options.min_score;
          Eigen::Vector3d point =
              src >= 0 ? k.points[static_cast<size_t>(src)] : Eigen::Vector3d::Zero();
          if (options.align && src >= 0) point = options.align->Apply(point);
          pose.points.push_back(point);
          pose.valid.push_back(ok);
        }
        det_poses.push_back(std::move(pose));
      }
    }
    FrameSkeletonMetrics m = EvaluateSkeletonFrame(det_poses, gt_poses, options.metrics);
    m.frame = det_frame.frame;
    for (size_t i = 0; i < gt_poses.size(); ++i) {
      if (!gt_poses[i].evaluate || gt_activity[i]->empty()) continue;
      CaseFigures& c = out.by_activity[*gt_activity[i]];
      ++c.person_frames;
      const int d = i < m.detection_of_truth.size() ? m.detection_of_truth[i] : -1;
      if (d < 0) continue;
      const SkeletonPose& det = det_poses[static_cast<size_t>(d)];
      double sum = 0.0;
      int both = 0, correct = 0, joints = 0;
      for (size_t j = 0; j < gt_poses[i].points.size(); ++j) {
        if (!gt_poses[i].valid[j]) continue;
        ++joints;
        if (!det.valid[j]) continue;
        const double e = (det.points[j] - gt_poses[i].points[j]).norm();
        sum += e, ++both;
        correct += e <= options.metrics.pck_threshold_m ? 1 : 0;
      }
      if (both == 0 || joints == 0) continue;
      ++c.matched;
      c.sum_mpjpe_m += sum / both;
      c.sum_pck_matched += static_cast<double>(correct) / joints;
    }
    out.frames.push_back(std::move(m));
  }
  if (out.frames.empty()) {
    return DataLossError(detections_path.string() + ": no frames (an empty skeletons.jsonl)");
  }
  out.summary = SummariseFrames(out.frames);
  return out;
}

nlohmann::json ToJson(const SkeletonSummary& s) {
  return {{"frames", s.frames},
          {"scored_frames", s.scored_frames},
          {"truth_people", s.truth_people},
          {"detections", s.detections},
          {"matched", s.matched},
          {"false_positives", s.false_positives},
          {"recall", s.recall},
          {"precision", s.precision},
          {"mpjpe_m", s.mpjpe_m},
          {"pck_matched", s.pck_matched},
          {"pck_all", s.pck_all},
          {"identity", ToJson(s.identity)}};
}

nlohmann::json ToJson(const CaseFigures& c) {
  const double n = std::max(1, c.person_frames), m = std::max(1, c.matched);
  return {{"person_frames", c.person_frames},
          {"recall", c.matched / n},
          {"mpjpe_m", c.sum_mpjpe_m / m},
          {"pck_matched", c.sum_pck_matched / m},
          {"pck_all", c.sum_pck_matched / n}};
}

nlohmann::json ToJson(const SkeletonIdentity& id) {
  return {{"people", id.people},
          {"matches", id.matches},
          {"id_switches", id.id_switches},
          {"tracks_per_person", id.tracks_per_person},
          {"main_track_share", id.main_track_share},
          {"idf1", id.idf1}};
}

StatusOr<nlohmann::json> EvaluateSkeletonFilesJson(
    const std::vector<std::filesystem::path>& detections,
    const std::vector<std::filesystem::path>& ground_truth,
    const SkeletonEvaluationOptions& options) {
  if (detections.empty() || detections.size() != ground_truth.size()) {
    return InvalidArgumentError("give one ground-truth file per detections file (got " +
                                std::to_string(detections.size()) + " and " +
                                std::to_string(ground_truth.size()) + ")");
  }
  nlohmann::json sequences = nlohmann::json::array();
  std::vector<SkeletonSummary> summaries;
  std::map<std::string, CaseFigures> by_activity;
  for (size_t i = 0; i < detections.size(); ++i) {
    HM_ASSIGN_OR_RETURN(const SkeletonSequenceEvaluation e,
                        EvaluateSkeletonFiles(detections[i], ground_truth[i], options));
    nlohmann::json j = ToJson(e.summary);
    j["detections_file"] = detections[i].string();
    j["ground_truth_file"] = ground_truth[i].string();
    if (!e.by_activity.empty()) {
      nlohmann::json cases = nlohmann::json::object();
      for (const auto& [label, c] : e.by_activity) {
        cases[label] = ToJson(c);
        by_activity[label].Add(c);
      }
      j["by_activity"] = std::move(cases);
    }
    if (options.per_frame) {
      nlohmann::json frames = nlohmann::json::array();
      for (const FrameSkeletonMetrics& f : e.frames) {
        nlohmann::json fj = {{"frame", f.frame},
                             {"truth_people", f.truth_people},
                             {"detections", f.detections},
                             {"matched", f.matched},
                             {"false_positives", f.false_positives},
                             {"matched_joints", f.matched_joints},
                             {"truth_joints", f.truth_joints},
                             {"pck_all", f.pck_all}};
        if (f.matched_joints > 0) {
          fj["mpjpe_m"] = f.mpjpe_m;
          fj["pck_matched"] = f.pck_matched;
        }
        frames.push_back(std::move(fj));
      }
      j["per_frame"] = std::move(frames);
    }
    sequences.push_back(std::move(j));
    summaries.push_back(e.summary);
  }
  nlohmann::json overall = ToJson(SummariseSequences(summaries));
  overall.erase("frames");
  overall.erase("scored_frames");
  overall["sequences"] = summaries.size();
  if (!by_activity.empty()) {
    nlohmann::json cases = nlohmann::json::object();
    for (const auto& [label, c] : by_activity) cases[label] = ToJson(c);
    overall["by_activity"] = std::move(cases);
  }
  return nlohmann::json{{"options",
                         {{"keypoint_set", options.keypoint_set},
                          {"pck_threshold_m", options.metrics.pck_threshold_m},
                          {"match_gate_m", options.metrics.match_gate_m},
                          {"min_visible", options.min_visible},
                          {"visible_joints_only", options.visible_joints_only},
                          {"min_score", options.min_score}}},
                        {"sequences", std::move(sequences)},
                        {"overall", std::move(overall)}};
}

}  // namespace hybridmap
