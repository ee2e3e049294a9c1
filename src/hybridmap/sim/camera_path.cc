#include "hybridmap/sim/camera_path.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "hybridmap/sim/texture.h"

namespace hybridmap::sim {
namespace {

// Avoidance::kFly: the time the camera takes to come back to its plan, and its speed beyond the
// plan's.
constexpr double kReturnTimeS = 1.0;
constexpr double kMaxAvoidSpeedMps = 1.5;

struct Key {
  double t;
  Eigen::Vector3d p, look;
};

Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * s3);
}

// Interpolates keys (sorted by time) at time t.
void Interpolate(const std::vector<Key>& keys, double t, Eigen::Vector3d* p,
                 Eigen::Vector3d* look) {
  if (t <= keys.front().t) {
    *p = keys.front().p;
    *look = keys.front().look;
    return;
  }
  size_t i = 0;
  while (i + 2 < keys.size() && keys[i + 1].t < t) ++i;
  const Key& a = keys[i];
  const Key& b = keys[std::min(i + 1, keys.size() - 1)];
  const Key& prev = keys[i == 0 ? 0 : i - 1];
  const Key& next = keys[std::min(i + 2, keys.size() - 1)];
  const double s = std::clamp((t - a.t) / std::max(b.t - a.t, 1e-9), 0.0, 1.0);
  *p = CatmullRom(prev.p, a.p, b.p, next.p, s);
  *look = CatmullRom(prev.look, a.look, b.look, next.look, s);
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace

StatusOr<TrajectoryKind> ParseTrajectoryKind(std::string_view name) {
  if (name == "drone") return TrajectoryKind::kDrone;
  if (name == "handheld") return TrajectoryKind::kHandheld;
  if (name == "orbit") return TrajectoryKind::kOrbit;
  return InvalidArgumentError("unknown trajectory '" + std::string(name) +
                              "' (expected drone, handheld or orbit)");
}

StatusOr<Avoidance> ParseAvoidance(std::string_view name) {
  if (name == "push") return Avoidance::kPush;
  if (name == "fly") return Avoidance::kFly;
  return InvalidArgumentError("unknown avoidance '" + std::string(name) +
                              "' (expected push or fly)");
}

std::vector<Rigid3d> MakeTrajectory(TrajectoryKind kind, const Room& room, int frames, double fps,
                                    const PeopleAt& people, std::mt19937_64& rng,
                                    const PeopleAt& avoid, Avoidance avoidance) {
  const PeopleAt& keep_from = avoid ? avoid : people;
  std::vector<Rigid3d> poses;
  poses.reserve(static_cast<size_t>(std::max(frames, 0)));
  const double duration = frames / fps + 1.0;
  const Eigen::Vector3d centre(room.width_m / 2, room.depth_m / 2, 0.9);
  const std::uint32_t jitter_seed = static_cast<std::uint32_t>(rng());
  FloorGrid grid(room, 0.1, 0.5);
  // Keeps the camera at least 1.2 m (horizontally) from every person: pushed straight away,
  // inside the room, again until no person is that close (a push away from one person can
  // bring it close to another, or the walls push it back).
  auto avoid_people = [&](double t, Eigen::Vector3d p) {
    if (!keep_from) return p;
    const std::vector<Eigen::Vector2d> where = keep_from(t);
    for (int pass = 0; pass < 20; ++pass) {
      bool moved = false;
      for (const Eigen::Vector2d& q : where) {
        Eigen::Vector2d d = p.head<2>() - q;
        const double n = d.norm();
        if (n >= 1.2 - 1e-9) continue;
        d = n > 1e-6 ? Eigen::Vector2d(d / n) : Eigen::Vector2d(1, 0);
        p.head<2>() += (1.2 - n) * d;
        moved = true;
      }
      p.x() = std::clamp(p.x(), 0.2, room.width_m - 0.2);
      p.y() = std::clamp(p.y(), 0.2, room.depth_m - 0.2);
      if (!moved) break;
    }
    return p;
  };
  // kFly: the camera's state from frame to frame (the kinds call this in time order).
  std::optional<Eigen::Vector3d> flown, planned_before;
  auto keep_away = [&](double t, const Eigen::Vector3d& plan) {
    if (avoidance == Avoidance::kPush || !keep_from) return avoid_people(t, plan);
    if (!flown) {
      flown = avoid_people(t, plan);
      planned_before = plan;
      return *flown;
    }
    const double dt = 1.0 / fps;
    Eigen::Vector3d next = *flown + (plan - *planned_before);
    next += (1 - std::exp(-dt / kReturnTimeS)) * (plan - next);
    next = avoid_people(t, next);
    // Faster than the plan by more than a drone's speed: no jumps.
    const Eigen::Vector3d step = next - *flown - (plan - *planned_before);
    if (step.norm() > kMaxAvoidSpeedMps * dt)
      next -= step * (1 - kMaxAvoidSpeedMps * dt / step.norm());
    planned_before = plan;
    flown = next;
    return next;
  };
  auto random_free = [&](Eigen::Vector2d* p) {
    if (!grid.RandomFree(rng, p)) *p = centre.head<2>();
  };

  if (kind == TrajectoryKind::kOrbit) {
    const double radius = 0.3 * std::min(room.width_m, room.depth_m);
    const double phase = Uniform(rng, 0.0, 2 * M_PI);
    const double period = Uniform(rng, 16.0, 24.0);
    for (int i = 0; i < frames; ++i) {
      const double t = i / fps, a = phase + 2 * M_PI * t / period;
      const Eigen::Vector3d p(centre.x() + radius * std::cos(a), centre.y() + radius * std::sin(a),
                              1.5 + 0.1 * std::sin(2 * M_PI * t / 7.0));
      // Looks across the room through the centre.
      const Eigen::Vector3d target(centre.x() - 0.5 * radius * std::cos(a),
                                   centre.y() - 0.5 * radius * std::sin(a), 0.8);
      poses.push_back(LookAt(keep_away(t, p), target));
    }
    return poses;
  }

  std::vector<Key> keys;
  if (kind == TrajectoryKind::kHandheld) {
    FloorGrid walk_grid(room, 0.1, 0.6);
    Eigen::Vector2d start;
    if (!walk_grid.RandomFree(rng, &start)) start = centre.head<2>();
    std::vector<Eigen::Vector2d> route = {start};
    double length = 0.0;
    for (int attempt = 0; attempt < 200 && length < duration * 0.8 + 3.0; ++attempt) {
      Eigen::Vector2d goal;
      if (!walk_grid.RandomFree(rng, &goal)) break;
      const auto path = walk_grid.Path(route.back(), goal);
      for (size_t k = 1; k < path.size(); ++k) {
        length += (path[k] - route.back()).norm();
        route.push_back(path[k]);
      }
    }
    if (route.size() < 2) route.push_back(start + Eigen::Vector2d(0.01, 0));
    // Arc-length lookup.
    std::vector<double> s = {0.0};
    for (size_t k = 1; k < route.size(); ++k)
      s.push_back(s.back() + (route[k] - route[k - 1]).norm());
    auto at = [&](double d) {
      d = std::clamp(d, 0.0, s.back());
      size_t k = 1;
      while (k + 1 < s.size() && s[k] < d) ++k;
      const double f = (d - s[k - 1]) / std::max(s[k] - s[k - 1], 1e-9);
      return Eigen::Vector2d(route[k - 1] + f * (route[k] - route[k - 1]));
    };
    const double speed = std::min(0.8, s.back() / duration);
    for (int i = 0; i < frames; ++i) {
      const double t = i / fps, d = speed * t;
      // Smoothed position (mean over +-0.3 m) and look-ahead direction.
      Eigen::Vector2d pos = Eigen::Vector2d::Zero();
      for (int k = -3; k <= 3; ++k) pos += at(d + 0.1 * k);
      pos /= 7.0;
      Eigen::Vector2d ahead = at(d + 1.2) - pos;
      if (ahead.norm() < 1e-3) ahead = Eigen::Vector2d(1, 0);
      const double sway = 0.35 * std::sin(2 * M_PI * t / 9.0);
      const double yaw = std::atan2(ahead.y(), ahead.x()) + sway;
      const double bob = 0.015 * std::sin(2 * M_PI * 1.8 * t);
      const Eigen::Vector3d jitter(
          ValueNoise(Eigen::Vector3f(static_cast<float>(t * 1.5), 0, 0), jitter_seed) - 0.5,
          ValueNoise(Eigen::Vector3f(static_cast<float>(t * 1.5), 7, 0), jitter_seed) - 0.5,
          ValueNoise(Eigen::Vector3f(static_cast<float>(t * 1.5), 13, 0), jitter_seed) - 0.5);
      const Eigen::Vector3d p(pos.x(), pos.y(), 1.5 + bob);
      const Eigen::Vector3d target =
          p + Eigen::Vector3d(2.0 * std::cos(yaw), 2.0 * std::sin(yaw), -0.45) + 0.15 * jitter;
      poses.push_back(LookAt(keep_away(t, p + 0.01 * jitter), target));
    }
    return poses;
  }

  // Drone: take-off (2 s), training up-and-down (4 s), then waypoints.
  Eigen::Vector2d start;
  random_free(&start);
  const double yaw0 =
      std::atan2(centre.y() - start.y(), centre.x() - start.x()) + Uniform(rng, -0.5, 0.5);
  const Eigen::Vector3d forward(std::cos(yaw0), std::sin(yaw0), 0.0);
  for (int k = 0; k <= 24; ++k) {
    const double t = k * 0.25;
    double z;
    if (t <= 2.0) {
      const double s = t / 2.0;
      z = 0.15 + (1.0 - 0.15) * s * s * (3 - 2 * s);
    } else {
      z = 1.0 + 0.3 * std::sin(2 * M_PI * (t - 2.0) / 2.0);
    }
    const Eigen::Vector3d p(start.x(), start.y(), z);
    keys.push_back({t, p, p + 3.0 * forward + Eigen::Vector3d(0, 0, -0.3)});
  }
  double t = keys.back().t;
  Eigen::Vector3d last = keys.back().p;
  while (t < duration + 2.0) {
    Eigen::Vector3d p, look;
    bool approach = false;
    if (people) {
      const auto where = people(t + 3.0);
      if (!where.empty() && std::uniform_real_distribution<double>(0, 1)(rng) < 0.35) {
        const Eigen::Vector2d person =
            where[std::uniform_int_distribution<size_t>(0, where.size() - 1)(rng)];
        Eigen::Vector2d dir = last.head<2>() - person;
        if (dir.norm() < 1e-3) dir = Eigen::Vector2d(1, 0);
        dir.normalize();
        for (int tries = 0; tries < 12 && !approach; ++tries) {
          const double a = std::atan2(dir.y(), dir.x()) + Uniform(rng, -0.8, 0.8);
          const double r = Uniform(rng, 2.0, 3.2);
          const Eigen::Vector2d q = person + r * Eigen::Vector2d(std::cos(a), std::sin(a));
          if (grid.Free(q)) {
            p = Eigen::Vector3d(q.x(), q.y(), Uniform(rng, 1.0, 1.6));
            look = Eigen::Vector3d(person.x(), person.y(), 1.0);
            approach = true;
          }
        }
      }
    }
    if (!approach) {
      Eigen::Vector2d q;
      random_free(&q);
      p = Eigen::Vector3d(q.x(), q.y(), Uniform(rng, 0.8, 2.0));
      // Look across the room: towards a point beyond the centre.
      Eigen::Vector2d across = centre.head<2>() - q;
      if (across.norm() < 0.5)
        across = Eigen::Vector2d(std::cos(Uniform(rng, 0, 6.3)), std::sin(1.0));
      const double a = std::atan2(across.y(), across.x()) + Uniform(rng, -0.9, 0.9);
      look = p + Eigen::Vector3d(3.0 * std::cos(a), 3.0 * std::sin(a), Uniform(rng, -1.2, -0.3));
    }
    const double dt = std::max(2.5, (p - last).norm() / 0.5 + 1.0);
    t += dt;
    keys.push_back({t, p, look});
    last = p;
  }
  for (int i = 0; i < frames; ++i) {
    Eigen::Vector3d p, look;
    Interpolate(keys, i / fps, &p, &look);
    p.z() = std::clamp(p.z(), 0.1, room.height_m - 0.3);
    p.x() = std::clamp(p.x(), 0.2, room.width_m - 0.2);
    p.y() = std::clamp(p.y(), 0.2, room.depth_m - 0.2);
    poses.push_back(LookAt(keep_away(i / fps, p), look));
  }
  return poses;
}

}  // namespace hybridmap::sim
