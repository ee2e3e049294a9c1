#include "hybridmap/depth/plane_sweep.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace hybridmap {

namespace {

constexpr int kGroupPlanes = 8;  // planes swept by one task (one cache line of costs per pixel)
constexpr float kNoMatchCost = 1.0f;   // 1 - ZNCC for an uncorrelated (or unseen) match
constexpr float kQuantScale = 100.0f;  // source costs are stored as uint8 cost * 100

/// out = box sum over (2r + 1)^2 of `in` for pixels at least r from the border (others 0).
void BoxSum(const float* __restrict in, float* __restrict tmp, float* __restrict out, int w, int h,
            int r) {
  for (int y = r; y < h - r; ++y) {
    float* t = tmp + static_cast<size_t>(y) * w;
    const float* first = in + static_cast<size_t>(y - r) * w;
    for (int x = 0; x < w; ++x) t[x] = first[x];
    for (int dy = -r + 1; dy <= r; ++dy) {
      const float* row = in + static_cast<size_t>(y + dy) * w;
      for (int x = 0; x < w; ++x) t[x] += row[x];
    }
  }
  for (int y = 0; y < h; ++y) {
    float* o = out + static_cast<size_t>(y) * w;
    if (y < r || y >= h - r) {
      std::fill(o, o + w, 0.0f);
      continue;
    }
    const float* t = tmp + static_cast<size_t>(y) * w;
    std::fill(o, o + w, 0.0f);
    for (int dx = -r; dx <= r; ++dx) {
      for (int x = r; x < w - r; ++x) o[x] += t[x + dx];
    }
  }
}

/// One step of a semi-global path: cur = c + min(prev, prev(d +- 1) + p1, min(prev) + p2)
/// - min(prev). Returns min(cur).
inline float PathStep(const float* c, const float* prev, float prev_min, float* cur, int n,
                      float p1, float p2) {
  const float jump = prev_min + p2;
  cur[0] = c[0] + std::min(std::min(prev[0], prev[1] + p1), jump) - prev_min;
  for (int d = 1; d < n - 1; ++d) {
    const float step = std::min(prev[d - 1], prev[d + 1]) + p1;
    cur[d] = c[d] + std::min(std::min(prev[d], step), jump) - prev_min;
  }
  cur[n - 1] = c[n - 1] + std::min(std::min(prev[n - 1], prev[n - 2] + p1), jump) - prev_min;
  float m = cur[0];
  for (int d = 1; d < n; ++d) m = std::min(m, cur[d]);
  return m;
}

}  // namespace

struct PlaneSweepStereo::GroupScratch {
  std::vector<float> warped, ww, rw, tmp, sum_w, sum_ww, sum_rw;
  std::vector<std::uint8_t> valid;
  std::vector<float> source_cost;  // [source][pixel] for the current plane
  std::vector<float> plane_cost;   // [plane in group][pixel]
};

Status PlaneSweepOptions::Validate() const {
  if (num_planes < 3 || num_planes > 1024) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.num_planes = {} must be in [3, 1024]", num_planes));
  }
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m)) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep depth range [{}, {}] m must satisfy 0 < min < max", min_depth_m, max_depth_m));
  }
  if (window_radius_px < 1 || window_radius_px > 10) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.window_radius_px = {} must be in [1, 10]", window_radius_px));
  }
  if (best_k_sources < 1) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.best_k_sources = {} must be >= 1", best_k_sources));
  }
  if (sgm_paths != 0 && sgm_paths != 4) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.sgm_paths = {} must be 0 or 4", sgm_paths));
  }
  if (!(sgm_p1 >= 0) || !(sgm_p2 >= sgm_p1)) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.sgm_p1 = {}, sgm_p2 = {}: need 0 <= p1 <= p2", sgm_p1, sgm_p2));
  }
  if (!(max_matching_cost >= 0) || !(min_margin >= 0) || min_consistent_views < 0 ||
      !(consistency_max_cost >= 0 && consistency_max_cost <= 2.5) || !(min_texture_std >= 0)) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep thresholds out of range: max_matching_cost {}, min_margin {}, "
        "min_consistent_views {}, consistency_max_cost {} (in [0, 2.5]), min_texture_std {}",
        max_matching_cost, min_margin, min_consistent_views, consistency_max_cost,
        min_texture_std));
  }
  return Status::Ok();
}

PlaneSweepStereo::PlaneSweepStereo(const PlaneSweepOptions& options, ThreadPool* pool)
    : options_(options), pool_(pool) {
  HM_CHECK(options_.Validate().ok()) << options_.Validate().ToString();
}

PlaneSweepStereo::~PlaneSweepStereo() = default;

double PlaneSweepStereo::PlaneInverseDepth(double i) const {
  const double far = 1.0 / options_.max_depth_m, near = 1.0 / options_.min_depth_m;
  return far + i * (near - far) / (options_.num_planes - 1);
}

void PlaneSweepStereo::Resize(int width, int height, int num_sources) {
  const size_t n = static_cast<size_t>(width) * height, d = options_.num_planes;
  const int num_groups = (options_.num_planes + kGroupPlanes - 1) / kGroupPlanes;
  const bool consistency = options_.min_consistent_views > 0;
  if (width == width_ && height == height_ && num_sources == num_sources_ &&
      static_cast<int>(groups_.size()) == num_groups) {
    return;
  }
  width_ = width;
  height_ = height;
  num_sources_ = num_sources;
  ref_mean_.assign(n, 0.0f);
  ref_inv_std_.assign(n, 0.0f);
  cost_.assign(n * d, 0.0f);
  aggregated_.assign(options_.sgm_paths > 0 ? n * d : 0, 0.0f);
  source_cost_.assign(consistency ? num_sources * n * d : 0, 0);
  path_prev_.assign(static_cast<size_t>(width) * d, 0.0f);
  path_cur_.assign(static_cast<size_t>(width) * d, 0.0f);
  path_min_.assign(width, 0.0f);
  groups_.resize(num_groups);
  for (GroupScratch& g : groups_) {
    for (auto* v : {&g.warped, &g.ww, &g.rw, &g.tmp, &g.sum_w, &g.sum_ww, &g.sum_rw})
      v->assign(n, 0.0f);
    g.valid.assign(n, 0);
    g.source_cost.assign(num_sources * n, 0.0f);
    g.plane_cost.assign(kGroupPlanes * n, 0.0f);
  }
  a_.resize(num_sources);
  b_.resize(num_sources);
}

void PlaneSweepStereo::SweepGroup(int group, const StereoView& reference,
                                  std::span<const StereoView> sources) {
  GroupScratch& g = groups_[group];
  const int w = width_, h = height_, r = options_.window_radius_px;
  const size_t n = static_cast<size_t>(w) * h;
  const int num_planes = options_.num_planes, s_count = static_cast<int>(sources.size());
  const float inv_area = 1.0f / static_cast<float>((2 * r + 1) * (2 * r + 1));
  const int k_best = std::min(options_.best_k_sources, s_count);
  const bool consistency = options_.min_consistent_views > 0;
  const float* ref = reference.grey->data();
  const int first = group * kGroupPlanes, last = std::min(num_planes, first + kGroupPlanes);
  for (int plane = first; plane < last; ++plane) {
    const float rho = static_cast<float>(PlaneInverseDepth(plane));
    for (int s = 0; s < s_count; ++s) {
      const GreyImage& src = *sources[s].grey;
      const Eigen::Matrix3f& a = a_[s];
      const Eigen::Vector3f c = a.col(2) + rho * b_[s];
      const float max_u = static_cast<float>(w - 1), max_v = static_cast<float>(h - 1);
      // Warp the source onto the reference by the plane's homography (bilinear).
      for (int y = 0; y < h; ++y) {
        const float hy0 = a(0, 1) * y + c.x(), hy1 = a(1, 1) * y + c.y(), hy2 = a(2, 1) * y + c.z();
        float* out = g.warped.data() + static_cast<size_t>(y) * w;
        std::uint8_t* valid = g.valid.data() + static_cast<size_t>(y) * w;
        for (int x = 0; x < w; ++x) {
          const float hz = a(2, 0) * x + hy2;
          const float iz = 1.0f / std::max(hz, 1e-6f);
          const float u = (a(0, 0) * x + hy0) * iz, v = (a(1, 0) * x + hy1) * iz;
          valid[x] = hz > 1e-6f && u >= 0.0f && v >= 0.0f && u <= max_u && v <= max_v;
          const float uc = std::clamp(u, 0.0f, max_u - 1e-3f),
                      vc = std::clamp(v, 0.0f, max_v - 1e-3f);
          const int x0 = static_cast<int>(uc), y0 = static_cast<int>(vc);
          const float fx = uc - x0, fy = vc - y0;
          const float* p = src.Row(y0) + x0;
          const float top = p[0] + fx * (p[1] - p[0]);
          const float bottom = p[w] + fx * (p[w + 1] - p[w]);
          out[x] = top + fy * (bottom - top);
        }
      }
      {
        const float* __restrict wp = g.warped.data();
        const float* __restrict rp = ref;
        float* __restrict ww = g.ww.data();
        float* __restrict rw = g.rw.data();
        for (size_t i = 0; i < n; ++i) {
          ww[i] = wp[i] * wp[i];
          rw[i] = wp[i] * rp[i];
        }
      }
      BoxSum(g.warped.data(), g.tmp.data(), g.sum_w.data(), w, h, r);
      BoxSum(g.ww.data(), g.tmp.data(), g.sum_ww.data(), w, h, r);
      BoxSum(g.rw.data(), g.tmp.data(), g.sum_rw.data(), w, h, r);
      {
        float* __restrict cost = g.source_cost.data() + static_cast<size_t>(s) * n;
        const float* __restrict sw = g.sum_w.data();
        const float* __restrict sww = g.sum_ww.data();
        const float* __restrict srw = g.sum_rw.data();
        const float* __restrict mean = ref_mean_.data();
        const float* __restrict inv_std = ref_inv_std_.data();
        const std::uint8_t* __restrict valid = g.valid.data();
        for (size_t i = 0; i < n; ++i) {
          const float mw = sw[i] * inv_area;
          const float var_w = std::max(sww[i] * inv_area - mw * mw, 0.0f);
          const float cov = srw[i] * inv_area - mean[i] * mw;
          const float ncc = cov * inv_std[i] / std::sqrt(var_w + 1.0f);
          const float c_val = std::min(std::max(1.0f - ncc, 0.0f), 2.0f);
          cost[i] = valid[i] != 0 ? c_val : -1.0f;  // -1: the source does not see this pixel
        }
      }
    }
    // Combine the sources: mean of the best k costs among the sources that see the pixel.
    const int j = plane - first;
    float* __restrict out = g.plane_cost.data() + static_cast<size_t>(j) * n;
    if (k_best >= s_count) {
      // Every source counts: the mean over the sources that see the pixel (vectorisable).
      float* __restrict sum = g.tmp.data();
      float* __restrict count = g.ww.data();
      std::fill(sum, sum + n, 0.0f);
      std::fill(count, count + n, 0.0f);
      for (int s = 0; s < s_count; ++s) {
        const float* __restrict cost = g.source_cost.data() + static_cast<size_t>(s) * n;
        for (size_t i = 0; i < n; ++i) {
          const bool seen = cost[i] >= 0.0f;
          sum[i] += seen ? cost[i] : 0.0f;
          count[i] += seen ? 1.0f : 0.0f;
        }
      }
      for (size_t i = 0; i < n; ++i)
        out[i] = count[i] > 0.0f ? sum[i] / std::max(count[i], 1.0f) : kNoMatchCost;
    } else if (k_best == 1) {
      // The best source alone: the minimum over the sources that see the pixel (vectorisable).
      constexpr float kUnseen = 1e9f;
      std::fill(out, out + n, kUnseen);
      for (int s = 0; s < s_count; ++s) {
        const float* __restrict cost = g.source_cost.data() + static_cast<size_t>(s) * n;
        for (size_t i = 0; i < n; ++i)
          out[i] = std::min(out[i], cost[i] >= 0.0f ? cost[i] : kUnseen);
      }
      for (size_t i = 0; i < n; ++i) out[i] = out[i] < kUnseen ? out[i] : kNoMatchCost;
    } else {
      for (size_t i = 0; i < n; ++i) {
        float best[8];
        int m = 0;
        for (int s = 0; s < s_count && s < 8; ++s) {
          const float c_val = g.source_cost[static_cast<size_t>(s) * n + i];
          if (c_val < 0) continue;
          int k = m++;
          while (k > 0 && best[k - 1] > c_val) {
            best[k] = best[k - 1];
            --k;
          }
          best[k] = c_val;
        }
        float total = 0;
        const int used = std::min(m, k_best);
        for (int k = 0; k < used; ++k) total += best[k];
        out[i] = used > 0 ? total / used : kNoMatchCost;
      }
    }
    if (consistency) {
      for (int s = 0; s < s_count; ++s) {
        const float* __restrict cost = g.source_cost.data() + static_cast<size_t>(s) * n;
        std::uint8_t* __restrict q =
            source_cost_.data() + (static_cast<size_t>(s) * num_planes + plane) * n;
        for (size_t i = 0; i < n; ++i) {
          const float c_val = std::min(cost[i] * kQuantScale, 254.0f);
          q[i] = cost[i] < 0 ? 255 : static_cast<std::uint8_t>(c_val);
        }
      }
    }
  }
  // Transpose the group's planes into the [pixel][plane] volumes.
  const int count = last - first;
  for (size_t i = 0; i < n; ++i) {
    float* dst = cost_.data() + i * num_planes + first;
    for (int j = 0; j < count; ++j) dst[j] = g.plane_cost[static_cast<size_t>(j) * n + i];
  }
}

void PlaneSweepStereo::Aggregate() {
  const int w = width_, h = height_, d = options_.num_planes;
  const float p1 = static_cast<float>(options_.sgm_p1), p2 = static_cast<float>(options_.sgm_p2);
  auto parallel = [this](int count, const std::function<void(int, int)>& body) {
    if (pool_ != nullptr) {
      pool_->ParallelFor(count, body);
    } else {
      body(0, count);
    }
  };
  // Horizontal paths, one row per task: left to right writes, right to left adds.
  parallel(h, [&](int y0, int y1) {
    float prev_buf[1024], cur_buf[1024];
    for (int y = y0; y < y1; ++y) {
      for (int dir = 0; dir < 2; ++dir) {
        float* prev = prev_buf;
        float* cur = cur_buf;
        const int x_start = dir == 0 ? 0 : w - 1, step = dir == 0 ? 1 : -1;
        size_t p = (static_cast<size_t>(y) * w + x_start) * d;
        const float* c = cost_.data() + p;
        std::copy(c, c + d, prev);
        float prev_min = *std::min_element(prev, prev + d);
        float* agg = aggregated_.data() + p;
        for (int k = 0; k < d; ++k) agg[k] = dir == 0 ? prev[k] : agg[k] + prev[k];
        for (int x = x_start + step; x >= 0 && x < w; x += step) {
          p = (static_cast<size_t>(y) * w + x) * d;
          prev_min = PathStep(cost_.data() + p, prev, prev_min, cur, d, p1, p2);
          agg = aggregated_.data() + p;
          if (dir == 0) {
            std::copy(cur, cur + d, agg);
          } else {
            for (int k = 0; k < d; ++k) agg[k] += cur[k];
          }
          std::swap(prev, cur);
        }
      }
    }
  });
  // Vertical paths, column bands per task, top to bottom then bottom to top.
  const int band = 8, bands = (w + band - 1) / band;
  parallel(bands, [&](int b0, int b1) {
    float* mins = path_min_.data();
    for (int dir = 0; dir < 2; ++dir) {
      const int x0 = b0 * band, x1 = std::min(w, b1 * band);
      const int y_start = dir == 0 ? 0 : h - 1, step = dir == 0 ? 1 : -1;
      float* prev_row = path_prev_.data();
      float* cur_row = path_cur_.data();
      for (int x = x0; x < x1; ++x) {
        const size_t p = (static_cast<size_t>(y_start) * w + x) * d;
        float* prev = prev_row + static_cast<size_t>(x) * d;
        std::copy(cost_.data() + p, cost_.data() + p + d, prev);
        mins[x] = *std::min_element(prev, prev + d);
        for (int k = 0; k < d; ++k) aggregated_[p + k] += prev[k];
      }
      for (int y = y_start + step; y >= 0 && y < h; y += step) {
        for (int x = x0; x < x1; ++x) {
          const size_t p = (static_cast<size_t>(y) * w + x) * d;
          float* prev = prev_row + static_cast<size_t>(x) * d;
          float* cur = cur_row + static_cast<size_t>(x) * d;
          mins[x] = PathStep(cost_.data() + p, prev, mins[x], cur, d, p1, p2);
          float* agg = aggregated_.data() + p;
          for (int k = 0; k < d; ++k) agg[k] += cur[k];
          std::copy(cur, cur + d, prev);
        }
      }
    }
  });
}

void PlaneSweepStereo::SelectDepth(int y_begin, int y_end, int num_sources, DepthImage* depth,
                                   Image<float>* confidence) const {
  const int w = width_, h = height_, d = options_.num_planes, r = options_.window_radius_px;
  const size_t n = static_cast<size_t>(w) * h;
  const float* volume = options_.sgm_paths > 0 ? aggregated_.data() : cost_.data();
  const float paths = static_cast<float>(std::max(options_.sgm_paths, 1));
  const int need_views = std::min(options_.min_consistent_views, num_sources);
  const int q_max = static_cast<int>(options_.consistency_max_cost * kQuantScale);
  const float min_inv_std = options_.min_texture_std > 0
                                ? 1.0f / static_cast<float>(options_.min_texture_std)
                                : std::numeric_limits<float>::infinity();
  for (int y = y_begin; y < y_end; ++y) {
    for (int x = 0; x < w; ++x) {
      (*depth)(x, y) = 0.0f;
      (*confidence)(x, y) = 0.0f;
      if (x < r || y < r || x >= w - r || y >= h - r) continue;
      const size_t i = static_cast<size_t>(y) * w + x;
      if (!(ref_inv_std_[i] <= min_inv_std)) continue;  // textureless
      const float* a = volume + i * d;
      int best = 0;
      for (int k = 1; k < d; ++k)
        if (a[k] < a[best]) best = k;
      if (best == 0 || best == d - 1) continue;  // at the end of the range: unreliable
      float second = std::numeric_limits<float>::infinity();
      for (int k = 0; k < d; ++k)
        if (std::abs(k - best) > 1) second = std::min(second, a[k]);
      const float margin = (second - a[best]) / paths;
      const float match = cost_[i * d + best];
      if (margin < options_.min_margin || match > options_.max_matching_cost) continue;
      if (need_views > 0) {
        int agree = 0;
        for (int s = 0; s < num_sources; ++s)
          agree += source_cost_[(static_cast<size_t>(s) * d + best) * n + i] <= q_max;
        if (agree < need_views) continue;
      }
      double offset = 0;
      if (options_.subpixel) {
        const double denom = a[best - 1] - 2.0 * a[best] + a[best + 1];
        if (denom > 1e-9) offset = std::clamp(0.5 * (a[best - 1] - a[best + 1]) / denom, -0.5, 0.5);
      }
      (*depth)(x, y) = static_cast<float>(1.0 / PlaneInverseDepth(best + offset));
      (*confidence)(x, y) = std::clamp(1.0f - match, 0.0f, 1.0f);
    }
  }
}

Status PlaneSweepStereo::Compute(const StereoView& reference, std::span<const StereoView> sources,
                                 DepthImage* depth, Image<float>* confidence) {
  if (reference.grey == nullptr || reference.grey->empty()) {
    return InvalidArgumentError("plane sweep: empty reference image");
  }
  if (sources.empty()) return InvalidArgumentError("plane sweep: no source views");
  if (sources.size() > 8) {
    return InvalidArgumentError(
        fmt::format("plane sweep: {} source views, at most 8 are supported", sources.size()));
  }
  const int w = reference.grey->width(), h = reference.grey->height();
  const int r = options_.window_radius_px;
  if (w < 2 * r + 3 || h < 2 * r + 3) {
    return InvalidArgumentError(fmt::format("plane sweep: image {}x{} is too small", w, h));
  }
  if (reference.camera.width != w || reference.camera.height != h) {
    return InvalidArgumentError(
        fmt::format("plane sweep: reference camera {} does not match its "
                    "{}x{} image",
                    reference.camera.ToString(), w, h));
  }
  for (size_t s = 0; s < sources.size(); ++s) {
    const StereoView& v = sources[s];
    if (v.grey == nullptr || v.grey->width() != w || v.grey->height() != h || v.camera.width != w ||
        v.camera.height != h) {
      return InvalidArgumentError(fmt::format(
          "plane sweep: source {} must be a {}x{} image with a camera of that size", s, w, h));
    }
  }
  const int s_count = static_cast<int>(sources.size());
  Resize(w, h, s_count);
  if (depth->width() != w || depth->height() != h) *depth = DepthImage(w, h);
  if (confidence->width() != w || confidence->height() != h) *confidence = Image<float>(w, h);

  // Homographies: a source pixel is A (x, y, 1) + rho b (homogeneous) for inverse depth rho.
  const Eigen::Matrix3d k_ref_inv = reference.camera.K().inverse();
  for (int s = 0; s < s_count; ++s) {
    const Rigid3d source_from_ref =
        sources[s].world_from_camera.Inverse() * reference.world_from_camera;
    const Eigen::Matrix3d k = sources[s].camera.K();
    a_[s] = (k * source_from_ref.RotationMatrix() * k_ref_inv).cast<float>();
    b_[s] = (k * source_from_ref.translation()).cast<float>();
  }
  // Reference window statistics.
  {
    GroupScratch& g = groups_[0];
    const size_t n = static_cast<size_t>(w) * h;
    const float* ref = reference.grey->data();
    for (size_t i = 0; i < n; ++i) g.ww[i] = ref[i] * ref[i];
    BoxSum(ref, g.tmp.data(), g.sum_w.data(), w, h, r);
    BoxSum(g.ww.data(), g.tmp.data(), g.sum_ww.data(), w, h, r);
    const float inv_area = 1.0f / static_cast<float>((2 * r + 1) * (2 * r + 1));
    for (size_t i = 0; i < n; ++i) {
      const float m = g.sum_w[i] * inv_area;
      const float var = std::max(g.sum_ww[i] * inv_area - m * m, 0.0f);
      ref_mean_[i] = m;
      ref_inv_std_[i] = 1.0f / std::sqrt(var + 1.0f);
    }
  }
  const int num_groups = static_cast<int>(groups_.size());
  auto sweep = [&](int g0, int g1) {
    for (int g = g0; g < g1; ++g) SweepGroup(g, reference, sources);
  };
  if (pool_ != nullptr) {
    pool_->ParallelFor(num_groups, sweep);
  } else {
    sweep(0, num_groups);
  }
  if (options_.sgm_paths > 0) Aggregate();
  auto select = [&](int y0, int y1) { SelectDepth(y0, y1, s_count, depth, confidence); };
  if (pool_ != nullptr) {
    pool_->ParallelFor(h, select);
  } else {
    select(0, h);
  }
  return Status::Ok();
}

}  // namespace hybridmap
