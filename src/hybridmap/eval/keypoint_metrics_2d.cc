#include "hybridmap/eval/keypoint_metrics_2d.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "hybridmap/core/assignment.h"

namespace hybridmap {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// numpy's np.spacing(1), which COCOeval adds to the area and to the precision's denominator.
constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr int kRecallPoints = 101;

// The detections' indices by score, highest first, ties in the given order (COCOeval's stable
// mergesort), the first `max_detections`.
std::vector<size_t> RankByScore(const std::vector<Keypoints2dDetection>& detections,
                                int max_detections) {
  std::vector<size_t> order(detections.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return detections[a].score > detections[b].score; });
  if (max_detections >= 0 && order.size() > static_cast<size_t>(max_detections)) {
    order.resize(static_cast<size_t>(max_detections));
  }
  return order;
}

}  // namespace

// As numpy's linspace(0.5, 0.95, 10), which COCOeval uses: start + i * step, the last exactly
// the end.
double CocoOksThreshold(int index) {
  if (index == kCocoOksThresholds - 1) return 0.95;
  return index * ((0.95 - 0.5) / (kCocoOksThresholds - 1)) + 0.5;
}

bool Keypoints2dTruth::Ignored() const {
  return crowd || std::none_of(labelled.begin(), labelled.end(), [](bool b) { return b; });
}

double ObjectKeypointSimilarity(const Keypoints2dDetection& d, const Keypoints2dTruth& g) {
  const size_t n = std::min({kCocoKeypointSigmas.size(), g.points_px.size(), g.labelled.size()});
  const bool any_labelled =
      std::any_of(g.labelled.begin(), g.labelled.end(), [](bool b) { return b; });
  const double x0 = g.box_px[0] - g.box_px[2], x1 = g.box_px[0] + 2.0 * g.box_px[2];
  const double y0 = g.box_px[1] - g.box_px[3], y1 = g.box_px[1] + 2.0 * g.box_px[3];
  double sum = 0.0;
  int count = 0;
  for (size_t k = 0; k < n; ++k) {
    if (any_labelled && !g.labelled[k]) continue;
    ++count;
    if (k >= d.points_px.size() || k >= d.valid.size() || !d.valid[k]) continue;
    const Eigen::Vector2d& p = d.points_px[k];
    double dx, dy;
    if (any_labelled) {
      dx = p.x() - g.points_px[k].x(), dy = p.y() - g.points_px[k].y();
    } else {
      dx = std::max(0.0, x0 - p.x()) + std::max(0.0, p.x() - x1);
      dy = std::max(0.0, y0 - p.y()) + std::max(0.0, p.y() - y1);
    }
    const double kappa = 2.0 * kCocoKeypointSigmas[k];
    sum += std::exp(-(dx * dx + dy * dy) / (kappa * kappa) / (g.area_px2 + kEps) / 2.0);
  }
  return count > 0 ? sum / count : 0.0;
}

std::optional<double> PckOfPerson(const Keypoints2dDetection& d, const Keypoints2dTruth& g,
                                  double alpha) {
  const double size_px = std::max(g.box_px[2], g.box_px[3]);
  if (!(size_px > 0.0)) return std::nullopt;
  const double radius = alpha * size_px;
  int labelled = 0, correct = 0;
  for (size_t k = 0; k < g.points_px.size() && k < g.labelled.size(); ++k) {
    if (!g.labelled[k]) continue;
    ++labelled;
    if (k >= d.points_px.size() || k >= d.valid.size() || !d.valid[k]) continue;
    correct += (d.points_px[k] - g.points_px[k]).norm() <= radius ? 1 : 0;
  }
  if (labelled == 0) return std::nullopt;
  return static_cast<double>(correct) / labelled;
}

Image2dMetrics EvaluateImage2d(const std::vector<Keypoints2dDetection>& detections,
                               const std::vector<Keypoints2dTruth>& truth,
                               const Keypoints2dOptions& options) {
  Image2dMetrics out;
  out.detections = static_cast<int>(detections.size());
  out.detection_of_truth.assign(truth.size(), -1);
  std::vector<std::vector<double>> oks(truth.size(), std::vector<double>(detections.size()));
  std::vector<std::vector<double>> cost(truth.size(), std::vector<double>(detections.size()));
  for (size_t t = 0; t < truth.size(); ++t) {
    for (size_t d = 0; d < detections.size(); ++d) {
      oks[t][d] = ObjectKeypointSimilarity(detections[d], truth[t]);
      cost[t][d] = oks[t][d] >= options.min_oks ? 1.0 - oks[t][d] : kInf;
    }
  }
  const std::vector<int> assignment = truth.empty() || detections.empty()
                                          ? std::vector<int>(truth.size(), -1)
                                          : GatedAssignment(cost);
  std::vector<bool> used(detections.size(), false);
  for (size_t t = 0; t < truth.size(); ++t) {
    const bool ignored = truth[t].Ignored();
    (ignored ? out.ignored_people : out.truth_people) += 1;
    const int d = assignment[t];
    if (d < 0) continue;
    used[static_cast<size_t>(d)] = true;
    if (ignored) continue;
    const std::optional<double> pck =
        PckOfPerson(detections[static_cast<size_t>(d)], truth[t], options.pck_alpha);
    out.detection_of_truth[t] = d;
    ++out.matched;
    out.sum_pck += pck.value_or(0.0);
    out.sum_oks += oks[t][static_cast<size_t>(d)];
  }
  for (bool u : used) out.false_positives += u ? 0 : 1;
  return out;
}

CocoImageResult CocoEvaluateImage(const std::vector<Keypoints2dDetection>& detections,
                                  const std::vector<Keypoints2dTruth>& truth, int max_detections) {
  CocoImageResult out;
  const std::vector<size_t> dt = RankByScore(detections, max_detections);
  // The ground truth with the scored people first (COCOeval's stable sort on _ignore).
  std::vector<size_t> gt(truth.size());
  std::iota(gt.begin(), gt.end(), size_t{0});
  std::stable_sort(gt.begin(), gt.end(),
                   [&](size_t a, size_t b) { return !truth[a].Ignored() && truth[b].Ignored(); });
  for (size_t g : gt) out.truth_people += truth[g].Ignored() ? 0 : 1;
  std::vector<std::vector<double>> oks(dt.size(), std::vector<double>(gt.size()));
  for (size_t i = 0; i < dt.size(); ++i) {
    out.scores.push_back(detections[dt[i]].score);
    for (size_t j = 0; j < gt.size(); ++j) {
      oks[i][j] = ObjectKeypointSimilarity(detections[dt[i]], truth[gt[j]]);
    }
  }
  out.matched.assign(dt.size(), {});
  out.ignored.assign(dt.size(), {});
  for (int t = 0; t < kCocoOksThresholds; ++t) {
    std::vector<bool> taken(gt.size(), false);
    for (size_t i = 0; i < dt.size(); ++i) {
      double best = std::min(CocoOksThreshold(t), 1.0 - 1e-10);
      int m = -1;
      for (size_t j = 0; j < gt.size(); ++j) {
        const Keypoints2dTruth& g = truth[gt[j]];
        if (taken[j] && !g.crowd) continue;
        // Once matched to a scored person, stop at the ignored ones.
        if (m >= 0 && !truth[gt[static_cast<size_t>(m)]].Ignored() && g.Ignored()) break;
        if (oks[i][j] < best) continue;
        best = oks[i][j];
        m = static_cast<int>(j);
      }
      if (m < 0) continue;
      out.ignored[i][static_cast<size_t>(t)] = truth[gt[static_cast<size_t>(m)]].Ignored();
      out.matched[i][static_cast<size_t>(t)] = true;
      taken[static_cast<size_t>(m)] = true;
    }
  }
  return out;
}

CocoKeypointAp CocoAccumulate(const std::vector<CocoImageResult>& images) {
  CocoKeypointAp out;
  struct Ranked {
    double score;
    const CocoImageResult* image;
    size_t index;
  };
  std::vector<Ranked> ranked;
  for (const CocoImageResult& r : images) {
    out.truth_people += r.truth_people;
    for (size_t i = 0; i < r.scores.size(); ++i) ranked.push_back({r.scores[i], &r, i});
  }
  out.detections = static_cast<int>(ranked.size());
  if (out.truth_people == 0) return out;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Ranked& a, const Ranked& b) { return a.score > b.score; });
  double ap_sum = 0.0, ar_sum = 0.0;
  for (int t = 0; t < kCocoOksThresholds; ++t) {
    const size_t ts = static_cast<size_t>(t);
    std::vector<double> recall, precision;
    double tp = 0.0, fp = 0.0;
    for (const Ranked& r : ranked) {
      const bool matched = r.image->matched[r.index][ts], ignored = r.image->ignored[r.index][ts];
      if (!ignored) (matched ? tp : fp) += 1.0;
      recall.push_back(tp / out.truth_people);
      precision.push_back(tp / (tp + fp + kEps));
    }
    // Each precision the best at its recall or above.
    for (size_t i = precision.size(); i-- > 1;) {
      precision[i - 1] = std::max(precision[i - 1], precision[i]);
    }
    double q_sum = 0.0;
    for (int p = 0; p < kRecallPoints; ++p) {
      const double at = p == kRecallPoints - 1 ? 1.0 : p * (1.0 / (kRecallPoints - 1));
      const auto it = std::lower_bound(recall.begin(), recall.end(), at);
      if (it != recall.end()) q_sum += precision[static_cast<size_t>(it - recall.begin())];
    }
    out.ap_at[ts] = q_sum / kRecallPoints;
    out.ar_at[ts] = recall.empty() ? 0.0 : recall.back();
    ap_sum += out.ap_at[ts];
    ar_sum += out.ar_at[ts];
  }
  out.ap = ap_sum / kCocoOksThresholds;
  out.ar = ar_sum / kCocoOksThresholds;
  out.ap50 = out.ap_at[0];
  out.ap75 = out.ap_at[5];
  out.ar50 = out.ar_at[0];
  out.ar75 = out.ar_at[5];
  return out;
}

}  // namespace hybridmap
