// hybridmap eval-skeletons: 3D skeleton accuracy (MPJPE, 3DPCK, recall, precision) of a run's
// skeletons.jsonl against a simulator sequence's skeletons.json.

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/eval/skeleton_evaluation.h"

namespace hybridmap {

void AddEvalSkeletonsCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "eval-skeletons",
      "MPJPE, 3DPCK, recall and precision of detected 3D skeletons (a run's skeletons.jsonl) "
      "against ground truth (a sim sequence's skeletons.json), per frame, per sequence and "
      "over sequences (JSON on stdout)");
  auto detections = std::make_shared<std::vector<std::string>>();
  auto truth = std::make_shared<std::vector<std::string>>();
  auto options = std::make_shared<SkeletonEvaluationOptions>();
  cmd->add_option("--detections,-d", *detections,
                  "skeletons.jsonl of `hybridmap run` (repeat for several sequences)")
      ->required();
  cmd->add_option("--ground-truth,-g", *truth,
                  "skeletons.json of the sim sequence (one per --detections, same order)")
      ->required();
  cmd->add_option("--threshold-m", options->metrics.pck_threshold_m, "3DPCK threshold (m)")
      ->capture_default_str();
  cmd->add_option("--gate-m", options->metrics.match_gate_m,
                  "a match with a larger mean joint distance is a miss and a false positive (m)")
      ->capture_default_str();
  cmd->add_option("--keypoint-set", options->keypoint_set,
                  "joints compared: coco17, or body12 (COCO-17 without the face)")
      ->capture_default_str();
  cmd->add_option("--min-visible", options->min_visible,
                  "visible COCO-17 keypoints that put a ground-truth person in view (scored)")
      ->capture_default_str();
  cmd->add_flag("--visible-joints-only", options->visible_joints_only,
                "score only the ground-truth joints visible in the image (default: all joints "
                "of a person in view, as the paper)");
  cmd->add_option("--min-score", options->min_score,
                  "detected keypoints below this score do not count (0 = all)")
      ->capture_default_str();
  cmd->add_flag("--per-frame", options->per_frame, "also list every frame's figures");
  cmd->callback([detections, truth, options, exit_code] {
    std::vector<std::filesystem::path> d(detections->begin(), detections->end());
    std::vector<std::filesystem::path> g(truth->begin(), truth->end());
    StatusOr<nlohmann::json> j = EvaluateSkeletonFilesJson(d, g, *options);
    if (!j.ok()) {
      *exit_code = Fail(j.status());
      return;
    }
    std::cout << j->dump(2) << std::endl;
    *exit_code = 0;
  });
}

}  // namespace hybridmap
