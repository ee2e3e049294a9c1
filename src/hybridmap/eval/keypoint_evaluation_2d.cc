#include "hybridmap/eval/keypoint_evaluation_2d.h"

#include <map>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/eval/eval_internal.h"
#include "hybridmap/eval/keypoint_files_2d.h"

namespace hybridmap {
namespace {

Keypoints2dTruth ToTruth(const TruthPerson2d& p) {
  Keypoints2dTruth t;
  t.points_px = p.points_px;
  t.labelled = p.labelled;
  t.box_px = p.box_px;
  t.area_px2 = p.area_px2;
  t.crowd = p.crowd;
  return t;
}

nlohmann::json OrNull(double numerator, int denominator) {
  if (denominator <= 0) return nullptr;
  return numerator / denominator;
}

nlohmann::json OrNull(const std::optional<double>& v) {
  if (!v) return nullptr;
  return *v;
}

}  // namespace

StatusOr<Keypoint2dSequenceEvaluation> EvaluateKeypoints2dFiles(
    const std::filesystem::path& detections_path, const std::filesystem::path& truth_path,
    const std::vector<std::string>& image_names, const Keypoint2dEvaluationOptions& options) {
  const Keypoints2dOptions& m = options.metrics;
  if (!(m.pck_alpha > 0.0) || !(m.min_oks >= 0.0 && m.min_oks <= 1.0) || m.max_detections < 1) {
    return InvalidArgumentError(
        "the PCK alpha must be > 0, the minimum OKS in [0, 1] and the detections per image >= 1 "
        "(got " +
        std::to_string(m.pck_alpha) + ", " + std::to_string(m.min_oks) + ", " +
        std::to_string(m.max_detections) + ")");
  }
  HM_ASSIGN_OR_RETURN(const std::vector<ImageDetectionFrame> detected,
                      ReadImageDetectionsJsonl(detections_path));
  HM_ASSIGN_OR_RETURN(const std::vector<TruthImage2d> truth, ReadTruth2d(truth_path));
  std::map<int, const TruthImage2d*> truth_by_frame;
  if (image_names.empty()) {
    for (const TruthImage2d& t : truth) truth_by_frame[t.frame] = &t;
  } else {
    std::map<std::string, const TruthImage2d*> by_name;
    for (const TruthImage2d& t : truth) {
      if (!t.name.empty()) by_name[t.name] = &t;
    }
    if (by_name.empty()) {
      return InvalidArgumentError(truth_path.string() +
                                  ": an image list needs COCO's annotations (file names)");
    }
    for (size_t i = 0; i < image_names.size(); ++i) {
      const auto it = by_name.find(image_names[i]);
      if (it == by_name.end()) {
        return NotFoundError(truth_path.string() + ": no image with file_name '" + image_names[i] +
                             "'");
      }
      truth_by_frame[static_cast<int>(i)] = it->second;
    }
  }
  std::vector<int> all(people::coco17::kCount);
  for (int k = 0; k < people::coco17::kCount; ++k) all[static_cast<size_t>(k)] = k;
  eval_internal::JointMapper mapper(std::move(all));
  Keypoint2dSequenceEvaluation out;
  for (const ImageDetectionFrame& frame : detected) {
    const std::string where = detections_path.string() + ":" + std::to_string(frame.line) +
                              " (frame " + std::to_string(frame.frame) + ")";
    const auto t = truth_by_frame.find(frame.frame);
    if (t == truth_by_frame.end()) {
      return NotFoundError(where + ": the frame has no image in " + truth_path.string() +
                           (image_names.empty() ? "" : " (by the image list)"));
    }
    std::vector<Keypoints2dTruth> gt;
    for (const TruthPerson2d& p : t->second->people) gt.push_back(ToTruth(p));
    std::vector<Keypoints2dDetection> dets;
    for (const ImageDetection& d : frame.people) {
      StatusOr<const std::vector<int>*> index = mapper.For(d.keypoint_set);
      if (!index.ok()) return index.status().WithContext(where);
      const int size = people::GetKeypointSet(*people::ParseKeypointSet(d.keypoint_set)).size();
      if (static_cast<int>(d.points_px.size()) != size) {
        return DataLossError(where + ": a " + d.keypoint_set + " detection has " +
                             std::to_string(d.points_px.size()) + " keypoints, not " +
                             std::to_string(size));
      }
      Keypoints2dDetection k;
      k.score = d.score;
      for (int src : **index) {
        const size_t s = static_cast<size_t>(src);
        k.points_px.push_back(src >= 0 ? d.points_px[s] : Eigen::Vector2d::Zero());
        k.valid.push_back(src >= 0 && d.scores[s] >= options.min_score);
      }
      dets.push_back(std::move(k));
    }
    Image2dMetrics im = EvaluateImage2d(dets, gt, m);
    im.frame = frame.frame;
    out.images.push_back(std::move(im));
    out.image_names.push_back(t->second->name);
    out.coco.push_back(CocoEvaluateImage(dets, gt, m.max_detections));
  }
  if (out.images.empty()) {
    return DataLossError(detections_path.string() + ": no frames (an empty skeletons.jsonl)");
  }
  return out;
}

nlohmann::json Keypoints2dFiguresJson(const std::vector<const Image2dMetrics*>& images,
                                      const std::vector<const CocoImageResult*>& coco) {
  int truth = 0, ignored = 0, detections = 0, matched = 0, fp = 0;
  double pck = 0.0, oks = 0.0;
  for (const Image2dMetrics* i : images) {
    truth += i->truth_people, ignored += i->ignored_people, detections += i->detections;
    matched += i->matched, fp += i->false_positives;
    pck += i->sum_pck, oks += i->sum_oks;
  }
  std::vector<CocoImageResult> results;
  for (const CocoImageResult* c : coco) results.push_back(*c);
  const CocoKeypointAp ap = CocoAccumulate(results);
  return {{"images", images.size()},
          {"truth_people", truth},
          {"ignored_people", ignored},
          {"detections", detections},
          {"matched", matched},
          {"false_positives", fp},
          {"recall", OrNull(matched, truth)},
          {"precision", OrNull(matched, matched + fp)},
          {"pck_matched", OrNull(pck, matched)},
          {"pck_all", OrNull(pck, truth)},
          {"oks_mean", OrNull(oks, matched)},
          {"ap", OrNull(ap.ap)},
          {"ap50", OrNull(ap.ap50)},
          {"ap75", OrNull(ap.ap75)},
          {"ar", OrNull(ap.ar)},
          {"ar50", OrNull(ap.ar50)},
          {"ar75", OrNull(ap.ar75)}};
}

StatusOr<nlohmann::json> EvaluateKeypoints2dFilesJson(
    const std::vector<std::filesystem::path>& detections,
    const std::vector<std::filesystem::path>& ground_truth,
    const std::vector<std::vector<std::string>>& image_names,
    const Keypoint2dEvaluationOptions& options) {
  if (detections.empty() || detections.size() != ground_truth.size()) {
    return InvalidArgumentError("give one ground-truth file per detections file (got " +
                                std::to_string(detections.size()) + " and " +
                                std::to_string(ground_truth.size()) + ")");
  }
  if (!image_names.empty() && image_names.size() != detections.size()) {
    return InvalidArgumentError("give one image list per detections file, or none (got " +
                                std::to_string(image_names.size()) + " for " +
                                std::to_string(detections.size()) + ")");
  }
  std::vector<Keypoint2dSequenceEvaluation> evaluations;
  nlohmann::json sequences = nlohmann::json::array();
  for (size_t i = 0; i < detections.size(); ++i) {
    const std::vector<std::string> none;
    HM_ASSIGN_OR_RETURN(
        Keypoint2dSequenceEvaluation e,
        EvaluateKeypoints2dFiles(detections[i], ground_truth[i],
                                 image_names.empty() ? none : image_names[i], options));
    std::vector<const Image2dMetrics*> images;
    std::vector<const CocoImageResult*> coco;
    for (size_t k = 0; k < e.images.size(); ++k) {
      images.push_back(&e.images[k]);
      coco.push_back(&e.coco[k]);
    }
    nlohmann::json j = Keypoints2dFiguresJson(images, coco);
    j["detections_file"] = detections[i].string();
    j["ground_truth_file"] = ground_truth[i].string();
    if (options.per_frame) {
      nlohmann::json frames = nlohmann::json::array();
      for (size_t k = 0; k < e.images.size(); ++k) {
        nlohmann::json f = Keypoints2dFiguresJson({&e.images[k]}, {&e.coco[k]});
        f.erase("images");
        f["frame"] = e.images[k].frame;
        if (!e.image_names[k].empty()) f["image"] = e.image_names[k];
        frames.push_back(std::move(f));
      }
      j["per_frame"] = std::move(frames);
    }
    sequences.push_back(std::move(j));
    evaluations.push_back(std::move(e));
  }
  std::vector<const Image2dMetrics*> all_images;
  std::vector<const CocoImageResult*> all_coco;
  for (const Keypoint2dSequenceEvaluation& e : evaluations) {
    for (size_t k = 0; k < e.images.size(); ++k) {
      all_images.push_back(&e.images[k]);
      all_coco.push_back(&e.coco[k]);
    }
  }
  nlohmann::json overall = Keypoints2dFiguresJson(all_images, all_coco);
  overall["sequences"] = evaluations.size();
  return nlohmann::json{{"mode", "2d"},
                        {"options",
                         {{"pck_alpha", options.metrics.pck_alpha},
                          {"pck_size", "max(box width, box height)"},
                          {"min_oks", options.metrics.min_oks},
                          {"max_detections", options.metrics.max_detections},
                          {"min_score", options.min_score}}},
                        {"sequences", std::move(sequences)},
                        {"overall", std::move(overall)}};
}

}  // namespace hybridmap
