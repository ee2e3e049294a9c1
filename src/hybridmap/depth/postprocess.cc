#include "hybridmap/depth/postprocess.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace hybridmap {

Status PostProcessOptions::Validate() const {
  if (border_px < 0)
    return InvalidArgumentError(fmt::format("postprocess.border_px = {} must be >= 0", border_px));
  if (!(temporal_max_distance_m > 0)) {
    return InvalidArgumentError(fmt::format("postprocess.temporal_max_distance_m = {} must be > 0",
                                            temporal_max_distance_m));
  }
  if (temporal_previous != "raw" && temporal_previous != "filtered") {
    return InvalidArgumentError("postprocess.temporal_previous = '" + temporal_previous +
                                "' must be raw or filtered");
  }
  if (temporal_frames < 1 || temporal_frames > 16 || temporal_min_consistent < 1 ||
      temporal_min_consistent > temporal_frames) {
    return InvalidArgumentError(fmt::format(
        "postprocess.temporal_frames = {} must be in [1, 16] and temporal_min_consistent = {} in "
        "[1, temporal_frames]",
        temporal_frames, temporal_min_consistent));
  }
  if (!(max_depth_m > 0))
    return InvalidArgumentError(
        fmt::format("postprocess.max_depth_m = {} must be > 0", max_depth_m));
  if (!(min_valid_fraction >= 0 && min_valid_fraction <= 1)) {
    return InvalidArgumentError(
        fmt::format("postprocess.min_valid_fraction = {} must be in [0, 1]", min_valid_fraction));
  }
  if (region_window_px < 3 || region_window_px % 2 == 0) {
    return InvalidArgumentError(
        fmt::format("postprocess.region_window_px = {} must be odd and >= 3", region_window_px));
  }
  if (!(region_edge_threshold_m > 0) || min_region_px < 0 || min_region_reference_pixels < 0) {
    return InvalidArgumentError(
        fmt::format("postprocess: region_edge_threshold_m = {} must be > 0, min_region_px = {} and "
                    "min_region_reference_pixels = {} >= 0",
                    region_edge_threshold_m, min_region_px, min_region_reference_pixels));
  }
  if (median_px != 3 && median_px != 5) {
    return InvalidArgumentError(fmt::format(
        "postprocess.median_px = {} must be 3 or 5 (OpenCV's float median)", median_px));
  }
  return Status::Ok();
}

PostProcessOptions PostProcessOptions::Original() {
  PostProcessOptions o;
  o.border_px = 40;
  o.temporal_drop_first = true;
  o.invalid_neighbours_are_edges = true;
  o.min_region_reference_pixels = 0;
  o.remove_small_regions = true;
  o.median_valid_only = false;
  return o;
}

PostProcessOptions PostProcessOptions::SpatialOnly() {
  PostProcessOptions o;
  o.temporal_filter = false;
  o.remove_small_regions = true;
  return o;
}

PostProcessOptions PostProcessOptions::None() {
  PostProcessOptions o;
  o.temporal_filter = false;
  o.truncate = false;
  o.remove_small_regions = false;
  o.median = false;
  return o;
}

void ZeroBorder(int border_px, DepthImage* depth) {
  const int w = depth->width(), h = depth->height();
  for (int y = 0; y < h; ++y) {
    float* row = depth->Row(y);
    if (y < border_px || y >= h - border_px) {
      std::fill(row, row + w, 0.0f);
      continue;
    }
    for (int x = 0; x < std::min(border_px, w); ++x) row[x] = 0.0f;
    for (int x = std::max(0, w - border_px); x < w; ++x) row[x] = 0.0f;
  }
}

void TruncateDepth(double max_depth_m, DepthImage* depth) {
  const float m = static_cast<float>(max_depth_m);
  for (size_t i = 0; i < depth->size(); ++i)
    if (depth->data()[i] > m) depth->data()[i] = 0.0f;
}

void CountTemporalConsistency(const DepthImage& previous, const Rigid3d& world_from_previous,
                              const Rigid3d& world_from_current, const PinholeCamera& camera,
                              double max_distance_m, const DepthImage& depth,
                              std::vector<std::uint8_t>* counts) {
  const Rigid3d previous_from_current = world_from_previous.Inverse() * world_from_current;
  const Eigen::Matrix3d r = previous_from_current.RotationMatrix();
  const Eigen::Vector3d t = previous_from_current.translation();
  const double max_sq = max_distance_m * max_distance_m;
  counts->resize(depth.size(), 0);
  for (int y = 0; y < depth.height(); ++y) {
    const float* row = depth.Row(y);
    std::uint8_t* count = counts->data() + static_cast<size_t>(y) * depth.width();
    for (int x = 0; x < depth.width(); ++x) {
      if (row[x] <= 0.0f) continue;
      // Distances are the same in the previous camera's frame as in the world frame.
      const Eigen::Vector3d p = r * camera.Unproject(x, y, row[x]) + t;
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.Project(p);
      const int u = static_cast<int>(std::lround(uv.x()));
      const int v = static_cast<int>(std::lround(uv.y()));
      if (!previous.Contains(u, v) || !(previous(u, v) > 0.0f)) continue;
      if ((camera.Unproject(u, v, previous(u, v)) - p).squaredNorm() <= max_sq) ++count[x];
    }
  }
}

size_t FilterTemporalInconsistencies(const DepthImage& previous, const Rigid3d& world_from_previous,
                                     const Rigid3d& world_from_current, const PinholeCamera& camera,
                                     double max_distance_m, DepthImage* depth) {
  std::vector<std::uint8_t> counts(depth->size(), 0);
  CountTemporalConsistency(previous, world_from_previous, world_from_current, camera,
                           max_distance_m, *depth, &counts);
  size_t removed = 0;
  for (size_t i = 0; i < depth->size(); ++i) {
    if (depth->data()[i] > 0.0f && counts[i] == 0) {
      depth->data()[i] = 0.0f;
      ++removed;
    }
  }
  return removed;
}

int ScaledMinRegionPx(const PostProcessOptions& o, size_t pixels) {
  if (o.min_region_reference_pixels <= 0) return o.min_region_px;
  return static_cast<int>(
      std::lround(static_cast<double>(o.min_region_px) * pixels / o.min_region_reference_pixels));
}

Status RemoveSmallRegions(int window_px, double edge_threshold_m, int min_region_px,
                          bool invalid_neighbours_are_edges, DepthImage* depth) {
  const int w = depth->width(), h = depth->height(), r = window_px / 2;
  const float thr = static_cast<float>(edge_threshold_m);
  // 255 = interior (kept if its component is large enough), 0 = edge or invalid.
  cv::Mat edges(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    const float* row = depth->Row(y);
    std::uint8_t* e = edges.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const float d = row[x];
      bool edge = d <= 0.0f;
      for (int dy = -r; dy <= r && !edge; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= h) continue;
        const float* nrow = depth->Row(yy);
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = x + dx;
          if (xx < 0 || xx >= w || (dx == 0 && dy == 0)) continue;
          const float n = nrow[xx];
          if (n <= 0.0f && !invalid_neighbours_are_edges) continue;
          if (std::abs(n - d) > thr) {
            edge = true;
            break;
          }
        }
      }
      e[x] = edge ? 0 : 255;
    }
  }
  try {
    cv::Mat labels, stats, centroids;
    cv::connectedComponentsWithStats(edges, labels, stats, centroids, 8, CV_32S);
    for (int y = 0; y < h; ++y) {
      const int* l = labels.ptr<int>(y);
      float* row = depth->Row(y);
      for (int x = 0; x < w; ++x) {
        if (l[x] == 0 || stats.at<int>(l[x], cv::CC_STAT_AREA) < min_region_px) row[x] = 0.0f;
      }
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("small-region removal: OpenCV failed: ") + e.what());
  }
  return Status::Ok();
}

Status MedianFilter(int window_px, bool valid_only, DepthImage* depth) {
  if (valid_only) {
    const DepthImage in = *depth;
    const int r = window_px / 2, w = in.width(), h = in.height();
    float values[49];
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (in(x, y) <= 0.0f) continue;
        int n = 0;
        for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
          const float* row = in.Row(yy);
          for (int xx = std::max(0, x - r); xx <= std::min(w - 1, x + r); ++xx)
            if (row[xx] > 0.0f) values[n++] = row[xx];
        }
        std::nth_element(values, values + n / 2, values + n);
        (*depth)(x, y) = values[n / 2];
      }
    }
    return Status::Ok();
  }
  try {
    cv::Mat m(depth->height(), depth->width(), CV_32FC1, depth->data());
    cv::Mat out;
    cv::medianBlur(m, out, window_px);
    out.copyTo(m);
  } catch (const cv::Exception& e) {
    return InternalError(std::string("median filter: OpenCV failed: ") + e.what());
  }
  return Status::Ok();
}

void DepthPostProcessor::PushHistory(Previous&& previous) {
  history_.push_back(std::move(previous));
  while (static_cast<int>(history_.size()) > options_.temporal_frames) history_.pop_front();
}

StatusOr<bool> DepthPostProcessor::Process(const Rigid3d& world_from_camera,
                                           const PinholeCamera& camera, DepthImage* depth) {
  if (options_.border_px > 0) ZeroBorder(options_.border_px, depth);
  bool keep = true;
  if (options_.temporal_filter) {
    std::optional<Previous> raw;
    if (options_.temporal_previous == "raw") raw = Previous{*depth, world_from_camera, camera};
    int compared = 0;
    counts_.assign(depth->size(), 0);
    for (const Previous& p : history_) {
      if (p.depth.width() != depth->width() || p.depth.height() != depth->height()) continue;
      CountTemporalConsistency(p.depth, p.world_from_camera, world_from_camera, camera,
                               options_.temporal_max_distance_m, *depth, &counts_);
      ++compared;
    }
    if (compared > 0) {
      const int need = std::min(options_.temporal_min_consistent, compared);
      for (size_t i = 0; i < depth->size(); ++i)
        if (counts_[i] < need) depth->data()[i] = 0.0f;
    } else if (options_.temporal_drop_first) {
      keep = false;
    }
    if (raw.has_value()) PushHistory(std::move(*raw));
  }
  if (options_.truncate) TruncateDepth(options_.max_depth_m, depth);
  if (options_.min_valid_fraction > 0 &&
      CountValid(*depth) < options_.min_valid_fraction * static_cast<double>(depth->size())) {
    keep = false;
  }
  if (options_.remove_small_regions) {
    HM_RETURN_IF_ERROR(RemoveSmallRegions(
        options_.region_window_px, options_.region_edge_threshold_m,
        ScaledMinRegionPx(options_, depth->size()), options_.invalid_neighbours_are_edges, depth));
  }
  if (options_.median) {
    HM_RETURN_IF_ERROR(MedianFilter(options_.median_px, options_.median_valid_only, depth));
  }
  if (options_.temporal_filter && options_.temporal_previous == "filtered")
    PushHistory(Previous{*depth, world_from_camera, camera});
  if (!keep) depth->Fill(0.0f);
  return keep;
}

}  // namespace hybridmap
