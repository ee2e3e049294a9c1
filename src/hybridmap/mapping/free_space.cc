#include "hybridmap/mapping/free_space.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

namespace hybridmap {

Status FreeSpaceOptions::Validate() const {
  if (!(behind_m >= 0.0 && behind_m <= 2.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.behind_m = {} must be in [0, 2] m", behind_m));
  }
  if (!(max_log_odds < 0.0 && max_log_odds >= -10.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.max_log_odds = {} must be in [-10, 0)", max_log_odds));
  }
  if (stride_px < 1 || stride_px > 64) {
    return InvalidArgumentError(
        fmt::format("free_space.stride_px = {} must be in [1, 64]", stride_px));
  }
  if (min_neighbours < 0 || min_neighbours > 8) {
    return InvalidArgumentError(
        fmt::format("free_space.min_neighbours = {} must be in [0, 8]", min_neighbours));
  }
  if (!(depth_tolerance_m >= 0.0 && depth_tolerance_m <= 2.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.depth_tolerance_m = {} must be in [0, 2] m", depth_tolerance_m));
  }
  if (!(max_edge_spread > 0.0 && max_edge_spread <= 10.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.max_edge_spread = {} must be in (0, 10]", max_edge_spread));
  }
  if (!(veto_log_odds >= 0.0 && veto_log_odds <= 10.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.veto_log_odds = {} must be in [0, 10] (0 = off)", veto_log_odds));
  }
  if (!(veto_piece_share >= 0.0 && veto_piece_share <= 1.0)) {
    return InvalidArgumentError(fmt::format(
        "free_space.veto_piece_share = {} must be in [0, 1] (0 = off)", veto_piece_share));
  }
  if (!(grow_m >= 0.0 && grow_m <= 10.0)) {
    return InvalidArgumentError(fmt::format("free_space.grow_m = {} must be in [0, 10] m", grow_m));
  }
  if (!(grow_step > 0.0 && grow_step <= 1.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.grow_step = {} must be in (0, 1]", grow_step));
  }
  if (!(max_incidence_deg > 0.0 && max_incidence_deg <= 90.0)) {
    return InvalidArgumentError(
        fmt::format("free_space.max_incidence_deg = {} must be in (0, 90]", max_incidence_deg));
  }
  if (own_hits < 0 || own_hits > 3) {
    return InvalidArgumentError(
        fmt::format("free_space.own_hits = {} must be in [0, 3]", own_hits));
  }
  if (cell_neighbours != 0 && cell_neighbours != 6 && cell_neighbours != 26) {
    return InvalidArgumentError(
        fmt::format("free_space.cell_neighbours = {} must be 0, 6 or 26", cell_neighbours));
  }
  return Status::Ok();
}

namespace {

// The leaf's log-odds in `map` plus those in `also` (may be null); nullopt where neither has it.
std::optional<float> SummedLogOdds(const OctreeMap& map, const OctreeMap* also,
                                   const Eigen::Vector3d& q) {
  const std::optional<float> a = map.LogOdds(q);
  if (also == nullptr) return a;
  const std::optional<float> b = also->LogOdds(q);
  if (!a.has_value()) return b;
  return b.has_value() ? *a + *b : *a;
}

}  // namespace

Mask FreeSpaceMask(const OctreeMap& map, const DepthImage& depth, const PinholeCamera& depth_camera,
                   const Rigid3d& world_from_camera, const FreeSpaceOptions& options,
                   int mask_width, int mask_height, const OctreeMap* also) {
  const auto log_odds = [&map, also](const Eigen::Vector3d& q) {
    return SummedLogOdds(map, also, q);
  };
  Mask mask(mask_width, mask_height, 0);
  if (depth.empty() || mask.empty()) return mask;
  const int s = options.stride_px;
  const int gw = (depth.width() + s - 1) / s, gh = (depth.height() + s - 1) / s;
  const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
  const Eigen::Vector3d t = world_from_camera.translation();
  const double step = map.resolution_m();
  const int behind_steps = static_cast<int>(std::floor(options.behind_m / step + 1e-9));
  // The frame's own hits, if the map holds them, do not count against the free space.
  const auto max_log_odds =
      static_cast<float>(options.max_log_odds + options.own_hits * map.hit_log_odds());
  const auto max_spread = static_cast<float>(options.max_edge_spread);
  const double min_cos = std::cos(options.max_incidence_deg * M_PI / 180.0);
  std::vector<Eigen::Vector3i> offsets = {Eigen::Vector3i::Zero()};
  for (int z = -1; z <= 1; ++z) {
    for (int y = -1; y <= 1; ++y) {
      for (int x = -1; x <= 1; ++x) {
        const int n = std::abs(x) + std::abs(y) + std::abs(z);
        if (n == 0 || options.cell_neighbours == 0) continue;
        if (n == 1 || options.cell_neighbours == 26) offsets.emplace_back(x, y, z);
      }
    }
  }
  // The tested pixels (the middle of each s x s cell) in free space, and their depth.
  std::vector<std::uint8_t> free(static_cast<size_t>(gw) * gh, 0);
  std::vector<float> sample_depth(free.size(), 0.0f);
  for (int gy = 0; gy < gh; ++gy) {
    const int y = std::min(gy * s + s / 2, depth.height() - 1);
    for (int gx = 0; gx < gw; ++gx) {
      const int x = std::min(gx * s + s / 2, depth.width() - 1);
      const float d = depth(x, y);
      if (!(d > 0.0f) || !std::isfinite(d)) continue;
      float lo = d, hi = d;
      for (int ny = std::max(y - 1, 0); ny <= std::min(y + 1, depth.height() - 1); ++ny) {
        for (int nx = std::max(x - 1, 0); nx <= std::min(x + 1, depth.width() - 1); ++nx) {
          const float e = depth(nx, ny);
          if (!(e > 0.0f)) continue;  // holes are no edge
          lo = std::min(lo, e), hi = std::max(hi, e);
        }
      }
      if (hi - lo > max_spread * d) continue;
      const Eigen::Vector3d pc = depth_camera.Unproject(x, y, d);
      if (x > 0 && y > 0 && x + 1 < depth.width() && y + 1 < depth.height()) {
        const float xl = depth(x - 1, y), xr = depth(x + 1, y);
        const float yu = depth(x, y - 1), yd = depth(x, y + 1);
        if (xl > 0.0f && xr > 0.0f && yu > 0.0f && yd > 0.0f) {
          const Eigen::Vector3d du =
              depth_camera.Unproject(x + 1, y, xr) - depth_camera.Unproject(x - 1, y, xl);
          const Eigen::Vector3d dv =
              depth_camera.Unproject(x, y + 1, yd) - depth_camera.Unproject(x, y - 1, yu);
          const Eigen::Vector3d n = du.cross(dv);
          if (std::abs(n.dot(pc)) < min_cos * n.norm() * pc.norm()) continue;
        }
      }
      const Eigen::Vector3d p = r * pc + t;
      const Eigen::Vector3d dir = (p - t).normalized();
      const auto is_free = [&](const Eigen::Vector3d& q) {
        const std::optional<float> l = log_odds(q);
        return l.has_value() && *l <= max_log_odds;
      };
      bool all_free = true;
      for (int k = 1; k <= behind_steps && all_free; ++k) all_free = is_free(p + dir * (k * step));
      for (const Eigen::Vector3i& o : offsets) {
        if (!all_free) break;
        all_free = is_free(p + o.cast<double>() * step);
      }
      free[static_cast<size_t>(gy) * gw + gx] = all_free;
      sample_depth[static_cast<size_t>(gy) * gw + gx] = d;
    }
  }
  // Counted: with enough free neighbours.
  std::vector<std::uint8_t> counted(free.size(), 0);
  bool any = false;
  for (int gy = 0; gy < gh; ++gy) {
    for (int gx = 0; gx < gw; ++gx) {
      if (!free[static_cast<size_t>(gy) * gw + gx]) continue;
      int n = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = gx + dx, ny = gy + dy;
          if ((dx != 0 || dy != 0) && nx >= 0 && ny >= 0 && nx < gw && ny < gh)
            n += free[static_cast<size_t>(ny) * gw + nx];
        }
      }
      if (n >= options.min_neighbours) {
        counted[static_cast<size_t>(gy) * gw + gx] = 1;
        any = true;
      }
    }
  }
  if (!any) return mask;
  // Every depth pixel near a counted one in its cell's neighbourhood, in depth and in the image.
  Mask at_depth(depth.width(), depth.height(), 0);
  const auto tolerance = static_cast<float>(options.depth_tolerance_m);
  for (int y = 0; y < depth.height(); ++y) {
    const int gy = y / s;
    for (int x = 0; x < depth.width(); ++x) {
      const float d = depth(x, y);
      if (!(d > 0.0f) || !std::isfinite(d)) continue;
      const int gx = x / s;
      bool on = false;
      for (int dy = -1; dy <= 1 && !on; ++dy) {
        for (int dx = -1; dx <= 1 && !on; ++dx) {
          const int nx = gx + dx, ny = gy + dy;
          if (nx < 0 || ny < 0 || nx >= gw || ny >= gh) continue;
          const size_t i = static_cast<size_t>(ny) * gw + nx;
          on = counted[i] && std::abs(sample_depth[i] - d) <= tolerance;
        }
      }
      at_depth(x, y) = on ? kMaskOn : 0;
    }
  }
  if (options.grow_m > 0.0) {
    // Breadth-first from every masked pixel; each grown pixel keeps the pixel it grew from.
    const int w = depth.width();
    const auto world_point = [&](int i) {
      const int x = i % w, y = i / w;
      return Eigen::Vector3d(r * depth_camera.Unproject(x, y, depth(x, y)) + t);
    };
    // Not into static surfaces: the point's leaf or the next one behind it along its ray seen
    // occupied (a noisy floor's points spread over two layers of leaves, the upper one carved
    // free by the rays grazing it).
    const auto static_surface = [&](const Eigen::Vector3d& p) {
      for (const Eigen::Vector3d& q : {p, Eigen::Vector3d(p + (p - t).normalized() * step)}) {
        const std::optional<float> l = log_odds(q);
        if (l.has_value() && *l > 0.0f) return true;
      }
      return false;
    };
    std::vector<int> origin(at_depth.size(), -1);
    std::deque<int> queue;
    for (int i = 0; i < static_cast<int>(at_depth.size()); ++i) {
      if (at_depth.data()[i] == 0) continue;
      origin[static_cast<size_t>(i)] = i;
      queue.push_back(i);
    }
    const double grow2 = options.grow_m * options.grow_m;
    const auto max_step = static_cast<float>(options.grow_step);
    while (!queue.empty()) {
      const int i = queue.front();
      queue.pop_front();
      const int x = i % w, y = i / w;
      const float d = depth(x, y);
      const Eigen::Vector3d from = world_point(origin[static_cast<size_t>(i)]);
      constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const int nx = x + kDx[k], ny = y + kDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= depth.height() || at_depth(nx, ny) != 0) continue;
        const float e = depth(nx, ny);
        if (!(e > 0.0f) || std::abs(e - d) > max_step * d) continue;
        const int j = ny * w + nx;
        const Eigen::Vector3d q = world_point(j);
        if ((q - from).squaredNorm() > grow2 || static_surface(q)) continue;
        at_depth(nx, ny) = kMaskOn;
        origin[static_cast<size_t>(j)] = origin[static_cast<size_t>(i)];
        queue.push_back(j);
      }
    }
  }
  if (at_depth.width() == mask_width && at_depth.height() == mask_height) return at_depth;
  for (int y = 0; y < mask_height; ++y) {
    const int dy = NearestIndex(y, mask_height, depth.height());
    for (int x = 0; x < mask_width; ++x)
      mask(x, y) = at_depth(NearestIndex(x, mask_width, depth.width()), dy);
  }
  return mask;
}

FreeSpaceChange AddFreeSpace(const OctreeMap* map, const DepthImage& depth,
                             const PinholeCamera& depth_camera, const Rigid3d& world_from_camera,
                             const FreeSpaceOptions& options, Mask* mask, const Mask* keep,
                             const OctreeMap* also) {
  FreeSpaceChange change;
  if (!options.enabled || map == nullptr || mask == nullptr || mask->empty() || depth.empty())
    return change;
  if (keep != nullptr && (keep->width() != mask->width() || keep->height() != mask->height()))
    keep = nullptr;
  if (options.veto_log_odds > 0.0) {
    const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
    const Eigen::Vector3d t = world_from_camera.translation();
    const auto veto = static_cast<float>(options.veto_log_odds);
    // Per mask pixel: 2 vetoed (its leaf seen occupied, not spared), 1 other depth, 0 none.
    const int w = mask->width(), h = mask->height();
    std::vector<std::uint8_t> state(static_cast<size_t>(w) * h, 0);
    for (int y = 0; y < h; ++y) {
      const std::uint8_t* row = mask->Row(y);
      const std::uint8_t* spared = keep != nullptr ? keep->Row(y) : nullptr;
      const int dy = NearestIndex(y, h, depth.height());
      for (int x = 0; x < w; ++x) {
        if (row[x] == 0) continue;
        const int dx = NearestIndex(x, w, depth.width());
        const float d = depth(dx, dy);
        if (!(d > 0.0f) || !std::isfinite(d)) continue;
        if (spared != nullptr && spared[x] != 0) {
          state[static_cast<size_t>(y) * w + x] = 1;
          continue;
        }
        const std::optional<float> l =
            SummedLogOdds(*map, also, r * depth_camera.Unproject(dx, dy, d) + t);
        state[static_cast<size_t>(y) * w + x] = l.has_value() && *l >= veto ? 2 : 1;
      }
    }
    if (options.veto_piece_share > 0.0) {
      // A connected piece of the mask mostly on the room goes whole.
      std::vector<std::uint8_t> seen(state.size(), 0);
      std::vector<int> pixels, queue;
      for (int start = 0; start < w * h; ++start) {
        if (mask->data()[start] == 0 || seen[static_cast<size_t>(start)] != 0) continue;
        pixels.clear();
        queue.assign(1, start);
        seen[static_cast<size_t>(start)] = 1;
        size_t with_depth = 0, vetoed = 0;
        while (!queue.empty()) {
          const int i = queue.back();
          queue.pop_back();
          pixels.push_back(i);
          with_depth += state[static_cast<size_t>(i)] != 0;
          vetoed += state[static_cast<size_t>(i)] == 2;
          const int x = i % w, y = i / w;
          constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
          for (int k = 0; k < 4; ++k) {
            const int nx = x + kDx[k], ny = y + kDy[k];
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const int j = ny * w + nx;
            if (mask->data()[j] == 0 || seen[static_cast<size_t>(j)] != 0) continue;
            seen[static_cast<size_t>(j)] = 1;
            queue.push_back(j);
          }
        }
        if (with_depth > 0 && vetoed >= options.veto_piece_share * with_depth) {
          for (int i : pixels) state[static_cast<size_t>(i)] = 2;
        }
      }
    }
    for (size_t i = 0; i < state.size(); ++i) {
      if (state[i] == 2 && mask->data()[i] != 0) {
        mask->data()[i] = 0;
        ++change.removed;
      }
    }
  }
  const Mask add = FreeSpaceMask(*map, depth, depth_camera, world_from_camera, options,
                                 mask->width(), mask->height(), also);
  for (int y = 0; y < mask->height(); ++y) {
    std::uint8_t* row = mask->Row(y);
    const std::uint8_t* a = add.Row(y);
    for (int x = 0; x < mask->width(); ++x) {
      if (a[x] != 0 && row[x] == 0) {
        row[x] = kMaskOn;
        ++change.added;
      }
    }
  }
  return change;
}

}  // namespace hybridmap
