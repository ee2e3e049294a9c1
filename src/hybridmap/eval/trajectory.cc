#include "hybridmap/eval/trajectory.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"

namespace hybridmap {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// Matches each estimated pose to the reference pose nearest in time within max_dt, each
// reference pose used once (the closest pairs first, as TUM's associate.py), in time order.
std::vector<std::pair<TimedPose, TimedPose>> Associate(const Trajectory& estimate,
                                                       const Trajectory& reference, double max_dt) {
  struct Candidate {
    double dt;
    size_t e, r;
  };
  std::vector<Candidate> candidates;
  for (size_t e = 0; e < estimate.size(); ++e) {
    const double t = estimate[e].t;
    const auto it = std::lower_bound(reference.begin(), reference.end(), t,
                                     [](const TimedPose& p, double time) { return p.t < time; });
    for (auto c : {it, it == reference.begin() ? reference.end() : it - 1}) {
      if (c == reference.end()) continue;
      const double dt = std::abs(c->t - t);
      if (dt <= max_dt) candidates.push_back({dt, e, static_cast<size_t>(c - reference.begin())});
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.dt < b.dt; });
  std::vector<bool> estimate_used(estimate.size()), reference_used(reference.size());
  std::vector<std::pair<size_t, size_t>> chosen;
  for (const Candidate& c : candidates) {
    if (estimate_used[c.e] || reference_used[c.r]) continue;
    estimate_used[c.e] = reference_used[c.r] = true;
    chosen.emplace_back(c.e, c.r);
  }
  std::sort(chosen.begin(), chosen.end());
  std::vector<std::pair<TimedPose, TimedPose>> pairs;
  for (const auto& [e, r] : chosen) pairs.emplace_back(estimate[e], reference[r]);
  return pairs;
}

// The relative motion a_from_b of two poses, its translation scaled by `scale`.
Rigid3d Relative(const Rigid3d& a, const Rigid3d& b, double scale) {
  const Rigid3d r = a.Inverse() * b;
  return Rigid3d(r.rotation(), scale * r.translation());
}

// RPE over pairs (i, j) where `distance(i, j)` first reaches `delta`: translation and rotation
// errors divided by that distance.
void RelativeErrors(const std::vector<std::pair<TimedPose, TimedPose>>& pairs, double scale,
                    const std::vector<double>& along, double delta, ErrorStats* translation,
                    ErrorStats* rotation_deg) {
  std::vector<double> t_errors, r_errors;
  size_t j = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < pairs.size() && along[j] - along[i] < delta) ++j;
    if (j >= pairs.size()) break;
    const double span = along[j] - along[i];
    const Rigid3d ref = Relative(pairs[i].second.pose, pairs[j].second.pose, 1.0);
    const Rigid3d est = Relative(pairs[i].first.pose, pairs[j].first.pose, scale);
    const Rigid3d error = ref.Inverse() * est;
    t_errors.push_back(error.translation().norm() / span);
    r_errors.push_back(error.rotation().angularDistance(Eigen::Quaterniond::Identity()) *
                       kRadToDeg / span);
  }
  *translation = ComputeErrorStats(std::move(t_errors));
  *rotation_deg = ComputeErrorStats(std::move(r_errors));
}

nlohmann::json StatsJson(const ErrorStats& s) {
  return {
      {"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"max", s.max}};
}

nlohmann::json AlignmentJson(const Similarity3& a) {
  nlohmann::json rotation = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    rotation.push_back({a.rotation(r, 0), a.rotation(r, 1), a.rotation(r, 2)});
  return {{"rotation", rotation},
          {"translation", {a.translation.x(), a.translation.y(), a.translation.z()}},
          {"scale", a.scale}};
}

}  // namespace

Status TrajectoryEvalOptions::Validate() const {
  if (!(max_time_difference_s > 0))
    return InvalidArgumentError(
        fmt::format("max_time_difference_s must be > 0, got {}", max_time_difference_s));
  if (!(rpe_delta_m > 0))
    return InvalidArgumentError(fmt::format("rpe_delta_m must be > 0, got {}", rpe_delta_m));
  if (!(rpe_delta_s > 0))
    return InvalidArgumentError(fmt::format("rpe_delta_s must be > 0, got {}", rpe_delta_s));
  if (!(max_gap_s > 0))
    return InvalidArgumentError(fmt::format("max_gap_s must be > 0, got {}", max_gap_s));
  return Status::Ok();
}

StatusOr<Similarity3> ReadSimilarityFile(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const nlohmann::json file, ReadJsonFile(path));
  const nlohmann::json& a = file.contains("se3_alignment") ? file["se3_alignment"] : file;
  Similarity3 s;
  try {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) s.rotation(i, j) = a.at("rotation").at(i).at(j).get<double>();
      s.translation(i) = a.at("translation").at(i).get<double>();
    }
    if (a.contains("scale")) s.scale = a["scale"].get<double>();
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgumentError(
        fmt::format("'{}': no similarity (rotation: 3 x 3, translation: 3, scale) in it: {}",
                    path.string(), e.what()));
  }
  if (!s.rotation.allFinite() || !s.translation.allFinite() || !(s.scale > 0) ||
      (s.rotation.transpose() * s.rotation - Eigen::Matrix3d::Identity()).norm() > 1e-3 ||
      s.rotation.determinant() < 0)
    return InvalidArgumentError(
        fmt::format("'{}': its rotation is not a rotation or its scale not > 0", path.string()));
  return s;
}

StatusOr<Similarity3> AlignUmeyama(const std::vector<Eigen::Vector3d>& from,
                                   const std::vector<Eigen::Vector3d>& to, bool with_scale) {
  if (from.size() != to.size())
    return InvalidArgumentError(
        fmt::format("alignment of {} points onto {}", from.size(), to.size()));
  if (from.size() < 3)
    return InvalidArgumentError(
        fmt::format("alignment needs 3 points or more, got {}", from.size()));
  const double n = static_cast<double>(from.size());
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    mean_from += from[i];
    mean_to += to[i];
  }
  mean_from /= n;
  mean_to /= n;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance_from = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    covariance += (to[i] - mean_to) * (from[i] - mean_from).transpose();
    variance_from += (from[i] - mean_from).squaredNorm();
  }
  covariance /= n;
  variance_from /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (!(variance_from > 1e-18) || d(1) <= 1e-12 * std::max(d(0), 1e-300)) {
    return InvalidArgumentError(
        "the positions to align are degenerate (all at one point or on one line)");
  }
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;
  Similarity3 a;
  a.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  a.scale = with_scale ? (d.asDiagonal() * s).trace() / variance_from : 1.0;
  a.translation = mean_to - a.scale * a.rotation * mean_from;
  return a;
}

ErrorStats ComputeErrorStats(std::vector<double> values) {
  ErrorStats s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0, sum2 = 0;
  for (const double v : values) {
    sum += v;
    sum2 += v * v;
    s.max = std::max(s.max, v);
  }
  s.mean = sum / values.size();
  s.rmse = std::sqrt(sum2 / values.size());
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  s.median = values[mid];
  if (values.size() % 2 == 0) {
    s.median = 0.5 * (s.median + *std::max_element(values.begin(), values.begin() + mid));
  }
  return s;
}

StatusOr<TrajectoryEval> EvaluateTrajectory(const Trajectory& estimate, const Trajectory& reference,
                                            const TrajectoryEvalOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  TrajectoryEval eval;
  eval.estimate_poses = estimate.size();
  eval.reference_poses = reference.size();
  eval.pairs = Associate(estimate, reference, options.max_time_difference_s);
  eval.matched = eval.pairs.size();
  if (eval.matched < 3) {
    return InvalidArgumentError(
        fmt::format("only {} of the estimate's {} poses have a reference pose within {} s (are the "
                    "timestamps of both in the same clock and unit?)",
                    eval.matched, estimate.size(), options.max_time_difference_s));
  }
  {
    // Coverage of the reference's span by the estimate's poses within it.
    const double start = reference.front().t, end = reference.back().t;
    std::vector<double> times = {start};
    for (const TimedPose& e : estimate) {
      if (e.t > start && e.t < end) times.push_back(e.t);
    }
    times.push_back(end);
    double covered = 0;
    for (size_t i = 1; i < times.size(); ++i) {
      const double gap = times[i] - times[i - 1];
      eval.longest_gap_s = std::max(eval.longest_gap_s, gap);
      if (gap <= options.max_gap_s) covered += gap;
    }
    eval.tracked_fraction = end > start ? covered / (end - start) : 1.0;
  }
  std::vector<Eigen::Vector3d> from, to;
  for (const auto& [e, r] : eval.pairs) {
    from.push_back(e.pose.translation());
    to.push_back(r.pose.translation());
  }
  HM_ASSIGN_OR_RETURN(eval.se3, AlignUmeyama(from, to, false));
  HM_ASSIGN_OR_RETURN(eval.sim3, AlignUmeyama(from, to, true));
  std::vector<double> se3_errors, sim3_errors;
  std::vector<double> along(eval.pairs.size(), 0.0), times(eval.pairs.size(), 0.0);
  for (size_t i = 0; i < from.size(); ++i) {
    se3_errors.push_back((eval.se3.Apply(from[i]) - to[i]).norm());
    sim3_errors.push_back((eval.sim3.Apply(from[i]) - to[i]).norm());
    if (i > 0) along[i] = along[i - 1] + (to[i] - to[i - 1]).norm();
    times[i] = eval.pairs[i].second.t;
  }
  eval.path_length_m = along.back();
  eval.ate_se3_m = ComputeErrorStats(se3_errors);
  eval.ate_sim3_m = ComputeErrorStats(sim3_errors);
  eval.ate_sim3_percent_of_path =
      eval.path_length_m > 0 ? 100.0 * eval.ate_sim3_m.rmse / eval.path_length_m : 0.0;
  eval.scale = eval.sim3.scale;
  eval.scale_error = 1.0 / eval.scale - 1.0;
  // Gravity: the angle between the estimate's and the reference's world z seen from each
  // camera, without alignment (a gravity-aligned estimate against a z-up reference).
  std::vector<double> up_errors;
  for (const auto& [e, r] : eval.pairs) {
    const Eigen::Vector3d a = e.pose.rotation().conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d b = r.pose.rotation().conjugate() * Eigen::Vector3d::UnitZ();
    up_errors.push_back(std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI);
  }
  eval.up_error_deg = ComputeErrorStats(std::move(up_errors));
  RelativeErrors(eval.pairs, eval.scale, along, options.rpe_delta_m, &eval.rpe_translation_per_m,
                 &eval.rpe_rotation_deg_per_m);
  RelativeErrors(eval.pairs, eval.scale, times, options.rpe_delta_s, &eval.rpe_translation_m_per_s,
                 &eval.rpe_rotation_deg_per_s);
  return eval;
}

nlohmann::json TrajectoryEvalJson(const TrajectoryEval& e) {
  return {{"estimate_poses", e.estimate_poses},
          {"reference_poses", e.reference_poses},
          {"matched", e.matched},
          {"tracked_fraction", e.tracked_fraction},
          {"longest_gap_s", e.longest_gap_s},
          {"path_length_m", e.path_length_m},
          {"ate_se3_m", StatsJson(e.ate_se3_m)},
          {"ate_sim3_m", StatsJson(e.ate_sim3_m)},
          {"ate_sim3_percent_of_path", e.ate_sim3_percent_of_path},
          {"scale", e.scale},
          {"scale_error", e.scale_error},
          {"up_error_deg", StatsJson(e.up_error_deg)},
          {"rpe_translation_per_m", StatsJson(e.rpe_translation_per_m)},
          {"rpe_rotation_deg_per_m", StatsJson(e.rpe_rotation_deg_per_m)},
          {"rpe_translation_m_per_s", StatsJson(e.rpe_translation_m_per_s)},
          {"rpe_rotation_deg_per_s", StatsJson(e.rpe_rotation_deg_per_s)},
          {"se3_alignment", AlignmentJson(e.se3)},
          {"sim3_alignment", AlignmentJson(e.sim3)}};
}

Status WriteTrajectoryPlot(const TrajectoryEval& eval, const Similarity3& alignment,
                           const std::filesystem::path& path, int width_px, int height_px) {
  if (width_px < 200 || height_px < 100)
    return InvalidArgumentError(fmt::format("plot size {}x{} is too small", width_px, height_px));
  cv::Mat image(height_px, width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  const int panel_w = width_px / 2;
  const struct {
    int a, b;
    const char* title;
  } panels[2] = {{0, 1, "from above (x, y)"}, {0, 2, "from the side (x, z)"}};
  for (int k = 0; k < 2; ++k) {
    const int a = panels[k].a, b = panels[k].b;
    std::vector<Eigen::Vector2d> ref, est;
    for (const auto& [e, r] : eval.pairs) {
      const Eigen::Vector3d p = alignment.Apply(e.pose.translation());
      const Eigen::Vector3d q = r.pose.translation();
      est.emplace_back(p(a), p(b));
      ref.emplace_back(q(a), q(b));
    }
    Eigen::Vector2d lo = ref.front(), hi = ref.front();
    for (const auto* list : {&ref, &est}) {
      for (const Eigen::Vector2d& v : *list) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
    }
    const double margin = 40, extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-3});
    const double scale = std::min(panel_w - 2 * margin, height_px - 2 * margin) / extent;
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    const auto pixel = [&](const Eigen::Vector2d& v) {
      return cv::Point(static_cast<int>(k * panel_w + panel_w / 2 + scale * (v.x() - centre.x())),
                       static_cast<int>(height_px / 2 - scale * (v.y() - centre.y())));
    };
    for (const auto& [list, colour] :
         {std::pair(&ref, cv::Scalar(0, 0, 0)), std::pair(&est, cv::Scalar(40, 40, 220))}) {
      std::vector<cv::Point> points;
      for (const Eigen::Vector2d& v : *list) points.push_back(pixel(v));
      cv::polylines(image, points, false, colour, 2, cv::LINE_AA);
    }
    cv::putText(image, panels[k].title, cv::Point(k * panel_w + 12, 24), cv::FONT_HERSHEY_SIMPLEX,
                0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    // A scale bar of a round length.
    const double bar_m = std::pow(10.0, std::floor(std::log10(extent / 2)));
    const cv::Point bar0(k * panel_w + 12, height_px - 16);
    cv::line(image, bar0, bar0 + cv::Point(static_cast<int>(scale * bar_m), 0), cv::Scalar(0, 0, 0),
             2);
    cv::putText(image, fmt::format("{:g} m", bar_m), bar0 + cv::Point(0, -8),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::line(image, cv::Point(panel_w, 0), cv::Point(panel_w, height_px), cv::Scalar(200, 200, 200));
  cv::putText(image,
              fmt::format("reference (black), estimate aligned (red): ATE {:.3f} m, scale {:.3f}",
                          eval.ate_sim3_m.rmse, eval.scale),
              cv::Point(12, 48), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", image, png))
    return InternalError("cannot encode the trajectory plot for '" + path.string() + "'");
  return WriteFileAtomic(path,
                         std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace hybridmap
