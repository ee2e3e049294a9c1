#pragma once
/// 2D keypoint accuracy in the image (pixels), for data with only 2D ground truth: PCK against
/// the person's box size, COCO's object keypoint similarity (OKS), and COCO's keypoint AP and AR
/// computed the way pycocotools' COCOeval (iouType "keypoints") computes them.
///
/// Skeletons are COCO-17 arrays of pixel points (the caller maps keypoint sets; eval knows
/// none). Pure functions; thread-safe.
///
/// - OKS of a detection d with a ground-truth person g (COCOeval.computeOks): with g's labelled
///   keypoints L (v > 0), s^2 = g's area (COCO: the segment area) and k_i = 2 sigma_i (COCO's
///   per-keypoint sigmas), OKS = mean over i in L of exp(-d_i^2 / (2 s^2 k_i^2)), d_i the
///   pixel distance of d's keypoint i to g's. A keypoint the detection lacks adds 0. Without
///   a labelled keypoint (a crowd region), d_i is the distance of d's keypoint i outside g's box
///   grown by its size on each side ([x - w, x + 2w] x [y - h, y + 2h]), over all 17.
/// - PCK@alpha of a detection against g: the share of g's labelled keypoints whose detected
///   keypoint lies within alpha * max(w, h) of g's box (x, y, w, h); a keypoint the detection
///   lacks is incorrect.
/// - Per image, one-to-one matching for PCK and the OKS of the matches: the Hungarian algorithm
///   (core/assignment.h, GatedAssignment) on 1 - OKS over the pairs with OKS >= min_oks, with
///   every ground-truth person, scored or ignored (crowd, no labelled keypoint): a detection
///   matched to an ignored person is neither a hit nor a false positive.
/// - COCO keypoint AP (CocoEvaluateImage, CocoAccumulate): per image the detections ranked by
///   score (the top max_detections, COCO's 20), and, at each OKS threshold 0.50:0.05:0.95,
///   each in turn greedily matched to the unmatched ground-truth person of highest OKS (at
///   least the threshold; scored people before ignored ones; a crowd region can take several);
///   over all images the detections ranked by score, precision at 101 recall points (0:0.01:1),
///   each the best precision at that recall or above; AP the mean over the thresholds and
///   points; AR the mean over the thresholds of the recall with every detection.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <vector>

namespace hybridmap {

/// COCO's per-keypoint OKS sigmas, in COCO-17 order (nose, eyes, ears, shoulders, elbows,
/// wrists, hips, knees, ankles; left before right).
inline constexpr std::array<double, 17> kCocoKeypointSigmas = {
    0.026, 0.025, 0.025, 0.035, 0.035, 0.079, 0.079, 0.072, 0.072,
    0.062, 0.062, 0.107, 0.107, 0.087, 0.087, 0.089, 0.089};

/// The OKS thresholds of COCO's AP: 0.50, 0.55, ..., 0.95.
inline constexpr int kCocoOksThresholds = 10;
double CocoOksThreshold(int index);

/// A ground-truth person in one image.
struct Keypoints2dTruth {
  std::vector<Eigen::Vector2d> points_px;  // COCO-17, pixels
  std::vector<bool> labelled;              // per keypoint: COCO's v > 0
  Eigen::Vector4d box_px{0, 0, 0, 0};      // x, y, width, height (COCO's bbox)
  double area_px2 = 0.0;                   // OKS's s^2 (COCO: the segment area)
  bool crowd = false;                      // COCO's iscrowd
  /// Not scored (crowd, or no labelled keypoint): takes part in the matching only.
  bool Ignored() const;
};

/// A detected person in one image.
struct Keypoints2dDetection {
  std::vector<Eigen::Vector2d> points_px;  // COCO-17, pixels
  std::vector<bool> valid;                 // per keypoint: the detector gives it
  double score = 0.0;                      // the person's score (ranks the detections)
};

double ObjectKeypointSimilarity(const Keypoints2dDetection& detection,
                                const Keypoints2dTruth& truth);

/// PCK@alpha of one detection against one person, in [0, 1]; nullopt without a labelled
/// keypoint or with an empty box.
std::optional<double> PckOfPerson(const Keypoints2dDetection& detection,
                                  const Keypoints2dTruth& truth, double alpha);

struct Keypoints2dOptions {
  double pck_alpha = 0.2;  // of max(box width, box height)
  /// One-to-one matches below this OKS do not count (miss and false positive).
  double min_oks = 0.1;
  int max_detections = 20;  // per image, for AP (COCO's maxDets for keypoints)
};

/// The one-to-one matches of one image.
struct Image2dMetrics {
  int frame = -1;
  int truth_people = 0;    // scored ground-truth people (not ignored)
  int ignored_people = 0;  // crowd regions and people without labelled keypoints
  int detections = 0;
  int matched = 0;          // scored people matched with OKS >= min_oks
  int false_positives = 0;  // detections matched to nobody
  double sum_pck = 0.0;     // PCK of each matched scored person, summed
  double sum_oks = 0.0;     // OKS of each matched scored person, summed
  /// Per ground-truth person (order given): the matched detection, or -1.
  std::vector<int> detection_of_truth;
};

Image2dMetrics EvaluateImage2d(const std::vector<Keypoints2dDetection>& detections,
                               const std::vector<Keypoints2dTruth>& truth,
                               const Keypoints2dOptions& options);

/// COCOeval.evaluateImg of one image: its kept detections (the top max_detections by score,
/// in that order) and, per OKS threshold, whether each matched a person and whether that
/// person was ignored.
struct CocoImageResult {
  std::vector<double> scores;
  std::vector<std::array<bool, kCocoOksThresholds>> matched, ignored;
  int truth_people = 0;  // not ignored
};

CocoImageResult CocoEvaluateImage(const std::vector<Keypoints2dDetection>& detections,
                                  const std::vector<Keypoints2dTruth>& truth, int max_detections);

/// COCOeval.accumulate and summarize over images (area range "all").
struct CocoKeypointAp {
  int truth_people = 0;  // scored (not ignored), over the images
  int detections = 0;    // kept, over the images
  /// Without a scored person, COCO gives -1; here the figures are then empty.
  std::optional<double> ap, ap50, ap75, ar, ar50, ar75;
  std::array<double, kCocoOksThresholds> ap_at{}, ar_at{};  // per threshold (valid with ap)
};

CocoKeypointAp CocoAccumulate(const std::vector<CocoImageResult>& images);

}  // namespace hybridmap
