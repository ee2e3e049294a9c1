// hybridmap eval-skeletons: 3D skeleton accuracy (MPJPE, 3DPCK, recall, precision) of a run's
// skeletons.jsonl against a simulator sequence's skeletons.json; with --2d, the image keypoints
// (PCK, OKS, COCO's keypoint AP and AR) against COCO's keypoint annotations or a sim sequence's
// 2D keypoints.

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/eval/keypoint_evaluation_2d.h"
#include "hybridmap/eval/skeleton_evaluation.h"

namespace hybridmap {

void AddEvalSkeletonsCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "eval-skeletons",
      "MPJPE, 3DPCK, recall and precision of detected 3D skeletons (a run's skeletons.jsonl) "
      "against ground truth (a sim sequence's skeletons.json), per frame, per sequence and "
      "over sequences (JSON on stdout); with --2d, the image keypoints: PCK, OKS and COCO's "
      "keypoint AP and AR against COCO's keypoint annotations or a sim sequence's 2D keypoints");
  auto detections = std::make_shared<std::vector<std::string>>();
  auto truth = std::make_shared<std::vector<std::string>>();
  auto options = std::make_shared<SkeletonEvaluationOptions>();
  auto options_2d = std::make_shared<Keypoint2dEvaluationOptions>();
  auto mode_2d = std::make_shared<bool>(false);
  auto image_lists = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--detections,-d", *detections,
                  "skeletons.jsonl of `hybridmap run` (repeat for several sequences)")
      ->required();
  cmd->add_option(
         "--ground-truth,-g", *truth,
         "skeletons.json of the sim sequence (one per --detections, same order); with --2d also "
         "COCO's keypoint annotation JSON")
      ->required();
  cmd->add_flag("--2d", *mode_2d,
                "score the detections' 2D image keypoints (pixels) instead of the 3D skeletons "
                "(docs/evaluation/keypoints-2d.md); the 3D options do not apply");
  cmd->add_option("--pck-alpha", options_2d->metrics.pck_alpha,
                  "--2d: PCK threshold, a share of the person's box size (max of its width and "
                  "height)")
      ->capture_default_str();
  cmd->add_option("--min-oks", options_2d->metrics.min_oks,
                  "--2d: a one-to-one match below this OKS is a miss and a false positive (PCK, "
                  "OKS mean, recall, precision; not AP)")
      ->capture_default_str();
  cmd->add_option("--max-detections", options_2d->metrics.max_detections,
                  "--2d: the highest-scored detections per image that AP ranks (COCO's 20)")
      ->capture_default_str();
  cmd->add_option("--images", *image_lists,
                  "--2d with COCO ground truth: the file names (comma-separated) of the images of "
                  "the detections' frames 0, 1, ... (one list per --detections, same order; '-' "
                  "for the default: the images in the natural order of their file names)");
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
  auto align = std::make_shared<std::string>();
  cmd->add_option("--align", *align,
                  "move the detections first: a JSON similarity (rotation, translation, scale) "
                  "or eval-trajectory's output (its se3_alignment)");
  cmd->callback([detections, truth, options, options_2d, mode_2d, image_lists, align, exit_code] {
    if (!align->empty()) {
      StatusOr<Similarity3> a = ReadSimilarityFile(*align);
      if (!a.ok()) {
        *exit_code = Fail(a.status());
        return;
      }
      options->align = *a;
    }
    std::vector<std::filesystem::path> d(detections->begin(), detections->end());
    std::vector<std::filesystem::path> g(truth->begin(), truth->end());
    StatusOr<nlohmann::json> j = nlohmann::json();
    if (*mode_2d) {
      std::vector<std::vector<std::string>> lists;
      for (const std::string& list : *image_lists) {
        std::vector<std::string> names;
        if (list != "-") {
          size_t start = 0;
          while (start <= list.size()) {
            const size_t comma = std::min(list.find(',', start), list.size());
            if (comma > start) names.push_back(list.substr(start, comma - start));
            start = comma + 1;
          }
        }
        lists.push_back(std::move(names));
      }
      options_2d->min_score = options->min_score;
      options_2d->per_frame = options->per_frame;
      j = EvaluateKeypoints2dFilesJson(d, g, lists, *options_2d);
    } else if (!image_lists->empty()) {
      j = InvalidArgumentError("--images needs --2d");
    } else {
      j = EvaluateSkeletonFilesJson(d, g, *options);
    }
    if (!j.ok()) {
      *exit_code = Fail(j.status());
      return;
    }
    std::cout << j->dump(2) << std::endl;
    *exit_code = 0;
  });
}

}  // namespace hybridmap
