#include "hybridmap/eval/skeleton_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "hybridmap/core/check.h"

namespace hybridmap {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Rows <= cols. Shortest augmenting paths with row/column potentials (the O(n^2 m) form of
// the Hungarian algorithm): row i is added, then Dijkstra-like steps over reduced costs find
// the cheapest way to free a column for it.
std::vector<int> AssignRowsToColumns(const std::vector<std::vector<double>>& cost) {
  const int n = static_cast<int>(cost.size());
  const int m = n == 0 ? 0 : static_cast<int>(cost[0].size());
  // 1-based; column 0 is the virtual start of each augmenting path.
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> row_of_col(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    row_of_col[0] = i;
    int col = 0;
    std::vector<double> min_to(m + 1, kInf);
    std::vector<bool> used(m + 1, false);
    do {
      used[col] = true;
      const int row = row_of_col[col];
      double delta = kInf;
      int next = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double reduced = cost[row - 1][j - 1] - u[row] - v[j];
        if (reduced < min_to[j]) {
          min_to[j] = reduced;
          way[j] = col;
        }
        if (min_to[j] < delta) {
          delta = min_to[j];
          next = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[row_of_col[j]] += delta;
          v[j] -= delta;
        } else {
          min_to[j] -= delta;
        }
      }
      col = next;
    } while (row_of_col[col] != 0);
    do {  // flip the path
      const int prev = way[col];
      row_of_col[col] = row_of_col[prev];
      col = prev;
    } while (col != 0);
  }
  std::vector<int> col_of_row(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (row_of_col[j] != 0) col_of_row[row_of_col[j] - 1] = j - 1;
  }
  return col_of_row;
}

}  // namespace

std::vector<int> HungarianAssignment(const std::vector<std::vector<double>>& cost) {
  const size_t rows = cost.size();
  if (rows == 0) return {};
  const size_t cols = cost[0].size();
  for (const auto& r : cost) {
    HM_CHECK(r.size() == cols) << "HungarianAssignment: ragged cost matrix";
    for (double c : r) HM_CHECK(std::isfinite(c)) << "HungarianAssignment: non-finite cost";
  }
  if (cols == 0) return std::vector<int>(rows, -1);
  if (rows <= cols) return AssignRowsToColumns(cost);
  std::vector<std::vector<double>> transposed(cols, std::vector<double>(rows));
  for (size_t i = 0; i < rows; ++i) {
    for (size_t j = 0; j < cols; ++j) transposed[j][i] = cost[i][j];
  }
  const std::vector<int> row_of_col = AssignRowsToColumns(transposed);
  std::vector<int> out(rows, -1);
  for (size_t j = 0; j < cols; ++j) {
    if (row_of_col[j] >= 0) out[static_cast<size_t>(row_of_col[j])] = static_cast<int>(j);
  }
  return out;
}

double MeanJointDistance(const SkeletonPose& a, const SkeletonPose& b) {
  const size_t n = std::min({a.points.size(), b.points.size(), a.valid.size(), b.valid.size()});
  double sum = 0.0;
  int count = 0;
  for (size_t k = 0; k < n; ++k) {
    if (!a.valid[k] || !b.valid[k]) continue;
    sum += (a.points[k] - b.points[k]).norm();
    ++count;
  }
  return count > 0 ? sum / count : kInf;
}

FrameSkeletonMetrics EvaluateSkeletonFrame(const std::vector<SkeletonPose>& detections,
                                           const std::vector<SkeletonPose>& truth,
                                           const SkeletonMetricsOptions& options) {
  FrameSkeletonMetrics out;
  out.detections = static_cast<int>(detections.size());
  out.detection_of_truth.assign(truth.size(), -1);
  // Pairs without a common joint get a cost above any gated match, so that the assignment
  // never prefers them, and are rejected below.
  const double no_match = 1e6 + 10.0 * options.match_gate_m;
  std::vector<std::vector<double>> cost(truth.size(),
                                        std::vector<double>(detections.size(), no_match));
  for (size_t t = 0; t < truth.size(); ++t) {
    for (size_t d = 0; d < detections.size(); ++d) {
      const double c = MeanJointDistance(truth[t], detections[d]);
      if (std::isfinite(c)) cost[t][d] = std::min(c, no_match);
    }
  }
  const std::vector<int> assignment = HungarianAssignment(cost);
  std::vector<bool> detection_used(detections.size(), false);  // matched to any truth person
  double error_sum = 0.0;
  int correct = 0;
  for (size_t t = 0; t < truth.size(); ++t) {
    const SkeletonPose& gt = truth[t];
    int joints = 0;
    for (size_t k = 0; k < gt.valid.size(); ++k) joints += gt.valid[k] ? 1 : 0;
    if (gt.evaluate) {
      ++out.truth_people;
      out.truth_joints += joints;
    }
    const int d = assignment.empty() ? -1 : assignment[t];
    if (d < 0 || !(cost[t][static_cast<size_t>(d)] <= options.match_gate_m)) continue;
    detection_used[static_cast<size_t>(d)] = true;
    if (!gt.evaluate) continue;  // a detection of an unscored person: ignored
    out.detection_of_truth[t] = d;
    ++out.matched;
    const SkeletonPose& det = detections[static_cast<size_t>(d)];
    for (size_t k = 0; k < gt.valid.size(); ++k) {
      if (!gt.valid[k] || k >= det.valid.size() || !det.valid[k]) continue;
      const double e = (gt.points[k] - det.points[k]).norm();
      error_sum += e;
      correct += e <= options.pck_threshold_m ? 1 : 0;
      ++out.matched_joints;
    }
  }
  for (bool used : detection_used) out.false_positives += used ? 0 : 1;
  if (out.matched_joints > 0) {
    out.mpjpe_m = error_sum / out.matched_joints;
    out.pck_matched = static_cast<double>(correct) / out.matched_joints;
  }
  // A matched person's joints that the detection lacks count as incorrect too.
  if (out.truth_joints > 0) out.pck_all = static_cast<double>(correct) / out.truth_joints;
  return out;
}

SkeletonSummary SummariseFrames(const std::vector<FrameSkeletonMetrics>& frames) {
  SkeletonSummary s;
  s.frames = static_cast<int>(frames.size());
  int all_frames = 0;
  for (const FrameSkeletonMetrics& f : frames) {
    s.truth_people += f.truth_people;
    s.detections += f.detections;
    s.matched += f.matched;
    s.false_positives += f.false_positives;
    if (f.matched_joints > 0) {
      ++s.scored_frames;
      s.mpjpe_m += f.mpjpe_m;
      s.pck_matched += f.pck_matched;
    }
    if (f.truth_joints > 0) {
      ++all_frames;
      s.pck_all += f.pck_all;
    }
  }
  if (s.scored_frames > 0) {
    s.mpjpe_m /= s.scored_frames;
    s.pck_matched /= s.scored_frames;
  }
  if (all_frames > 0) s.pck_all /= all_frames;
  if (s.truth_people > 0) s.recall = static_cast<double>(s.matched) / s.truth_people;
  if (s.matched + s.false_positives > 0) {
    s.precision = static_cast<double>(s.matched) / (s.matched + s.false_positives);
  }
  return s;
}

SkeletonSummary SummariseSequences(const std::vector<SkeletonSummary>& sequences) {
  SkeletonSummary s;
  s.frames = static_cast<int>(sequences.size());
  int with_truth = 0, with_detections = 0;
  for (const SkeletonSummary& q : sequences) {
    s.truth_people += q.truth_people;
    s.detections += q.detections;
    s.matched += q.matched;
    s.false_positives += q.false_positives;
    if (q.scored_frames > 0) {
      ++s.scored_frames;
      s.mpjpe_m += q.mpjpe_m;
      s.pck_matched += q.pck_matched;
    }
    if (q.truth_people > 0) {
      ++with_truth;
      s.pck_all += q.pck_all;
      s.recall += q.recall;
    }
    if (q.matched + q.false_positives > 0) {
      ++with_detections;
      s.precision += q.precision;
    }
  }
  if (s.scored_frames > 0) {
    s.mpjpe_m /= s.scored_frames;
    s.pck_matched /= s.scored_frames;
  }
  if (with_truth > 0) {
    s.pck_all /= with_truth;
    s.recall /= with_truth;
  }
  if (with_detections > 0) s.precision /= with_detections;
  return s;
}

}  // namespace hybridmap
