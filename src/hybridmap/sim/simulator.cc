#include "hybridmap/sim/simulator.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "hybridmap/core/config.h"
#include "hybridmap/core/render.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/io/sequence_writer.h"
#include "hybridmap/sim/activity_plan.h"
#include "hybridmap/sim/camera_path.h"
#include "hybridmap/sim/scene_renderer.h"
#include "hybridmap/sim/texture.h"

namespace hybridmap::sim {
namespace {

namespace fs = std::filesystem;

constexpr const char* kClipFiles[] = {"scaled_131_01.bvh", "scaled_131_02.bvh"};

std::string FrameName(int i, const char* suffix) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "frame-%06d.%s", i, suffix);
  return buf;
}

nlohmann::json RgbJson(Rgb8 c) { return {c.r, c.g, c.b}; }

nlohmann::json XyJson(const Eigen::Vector2d& p) {
  return {std::round(p.x() * 1e6) / 1e6, std::round(p.y() * 1e6) / 1e6};
}

nlohmann::json ActionJson(const PlannedAction& a) {
  auto r = [](double v) { return std::round(v * 1e6) / 1e6; };
  nlohmann::json j = {{"kind", ActivityKindName(a.pose.kind)},
                      {"activity", ActivityLabel(a.pose.kind)},
                      {"start_s", r(a.t0)},
                      {"hold_start_s", r(a.t_active)},
                      {"hold_end_s", r(a.t_release)},
                      {"end_s", r(a.t1)},
                      {"position_xy_m", XyJson(a.position)},
                      {"yaw_rad", r(a.yaw_hold)},
                      {"near_camera", a.near_camera}};
  switch (a.pose.kind) {
    case ActivityKind::kSit:
      j["seat"] = {{"furniture", a.seat_furniture},
                   {"height_m", r(a.pose.seat_height_m)},
                   {"pelvis_xy_m", XyJson(a.seat_pelvis)}};
      break;
    case ActivityKind::kBend:
      j["bend_deg"] = r(a.pose.bend_rad * 180.0 / M_PI);
      j["reach"] = a.pose.reach;
      break;
    case ActivityKind::kCrouch:
      j["pelvis_height_share"] = r(a.pose.crouch_height);
      break;
    case ActivityKind::kGesture:
      j["gesture"] = GestureName(a.pose.gesture);
      break;
    case ActivityKind::kStand:
      break;
  }
  return j;
}

}  // namespace

/// A person's walk: a floor polyline traversed at constant speed.
struct Simulator::Track {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> s;  // arc length at each point
  double speed_mps = 1.0;
  double clip_offset_s = 0.0;
  /// With activity plans (SimOptions::PlansActivities) the person follows `plan` instead.
  bool planned = false;
  ActivityPlan plan;

  Eigen::Vector2d At(double d) const {
    if (points.size() == 1) return points[0];
    d = std::clamp(d, 0.0, s.back());
    size_t k = 1;
    while (k + 1 < s.size() && s[k] < d) ++k;
    const double f = (d - s[k - 1]) / std::max(s[k] - s[k - 1], 1e-9);
    return points[k - 1] + f * (points[k] - points[k - 1]);
  }
  void State(double t, Eigen::Vector2d* p, double* yaw) const {
    const double d = speed_mps * t;
    *p = At(d);
    const Eigen::Vector2d ahead = At(d + 0.35) - At(d - 0.35);
    *yaw = ahead.norm() > 1e-6 ? std::atan2(ahead.y(), ahead.x()) : 0.0;
  }
};

struct Simulator::RendererHolder {
  SceneRenderer renderer;
  std::vector<PosedBody> poses;
};

Status SimOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    return InvalidArgumentError("sim option '" + field + "' is " + value + "; " + rule);
  };
  if (people < 0 || people > 20)
    return fail("people", std::to_string(people), "it must be in [0, 20]");
  if (frames < 1 || frames > 1000000)
    return fail("frames", std::to_string(frames), "it must be in [1, 1000000]");
  if (!(fps > 0 && fps <= 1000)) return fail("fps", std::to_string(fps), "it must be in (0, 1000]");
  HM_RETURN_IF_ERROR(ParseTrajectoryKind(trajectory).status());
  HM_RETURN_IF_ERROR(ParseAvoidance(avoidance).status());
  HM_RETURN_IF_ERROR(ParseActivities(activities).status());
  if (!(activity_interval_s >= 0.5 && activity_interval_s <= 600)) {
    return fail("activity_interval_s", std::to_string(activity_interval_s),
                "it must be in [0.5, 600]");
  }
  if (!(activity_duration_s >= 0.5 && activity_duration_s <= 600)) {
    return fail("activity_duration_s", std::to_string(activity_duration_s),
                "it must be in [0.5, 600]");
  }
  if (near_camera_stops < 0 || near_camera_stops > 1000) {
    return fail("near_camera_stops", std::to_string(near_camera_stops), "it must be in [0, 1000]");
  }
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    return fail("width x height", std::to_string(width) + "x" + std::to_string(height),
                "both must be in [16, 8192]");
  }
  if (threads < 1 || threads > 256) {
    return fail("threads", std::to_string(threads), "it must be in [1, 256]");
  }
  if (noise_sigma < 0 || noise_sigma > 100)
    return fail("noise_sigma", std::to_string(noise_sigma), "it must be in [0, 100]");
  if (blur_samples < 1 || blur_samples > 64)
    return fail("blur_samples", std::to_string(blur_samples), "it must be in [1, 64]");
  if (shutter_fraction < 0 || shutter_fraction > 1)
    return fail("shutter_fraction", std::to_string(shutter_fraction), "it must be in [0, 1]");
  if (exposure_variation < 0 || exposure_variation > 0.9)
    return fail("exposure_variation", std::to_string(exposure_variation), "it must be in [0, 0.9]");
  if (people > 0 && (body_model_dir.empty() || mocap_dir.empty())) {
    return fail("body_model_dir / mocap_dir", "empty", "both are needed when people > 0");
  }
  if (!(altitude_rate_hz >= 0 && altitude_rate_hz <= 1000))
    return fail("altitude_rate_hz", std::to_string(altitude_rate_hz), "it must be in [0, 1000]");
  if (!(altitude_noise_cm >= 0 && altitude_noise_cm <= 100))
    return fail("altitude_noise_cm", std::to_string(altitude_noise_cm), "it must be in [0, 100]");
  if (!(altitude_glitch_rate >= 0 && altitude_glitch_rate <= 1)) {
    return fail("altitude_glitch_rate", std::to_string(altitude_glitch_rate),
                "it must be in [0, 1]");
  }
  HM_RETURN_IF_ERROR(room.Validate());
  return Camera().Validate().WithContext("sim camera");
}

bool SimOptions::PlansActivities() const {
  const auto kinds = ParseActivities(activities);
  return near_camera_stops > 0 || !kinds.ok() || !kinds->empty();
}

PinholeCamera SimOptions::Camera() const {
  PinholeCamera tello{960, 720, 921.17, 919.02, 459.90, 351.24};
  PinholeCamera c = tello.Scaled(width, height);
  if (fx > 0) c.fx = fx;
  if (fy > 0) c.fy = fy;
  if (cx > 0) c.cx = cx;
  if (cy > 0) c.cy = cy;
  return c;
}

Simulator::Simulator(const SimOptions& options) : options_(options), camera_(options.Camera()) {}
Simulator::~Simulator() = default;

StatusOr<std::unique_ptr<Simulator>> Simulator::Create(const SimOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<Simulator> sim(new Simulator(options));
  // Independent streams for the room, the people and the camera, so that (say) the people
  // count does not change the room.
  std::mt19937_64 room_rng(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 1);
  std::mt19937_64 people_rng(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 2);
  std::mt19937_64 camera_rng(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 3);
  sim->room_ = GenerateRoom(options.room, room_rng);

  const double duration = options.frames / options.fps + 2.0;
  if (options.people > 0) {
    HM_ASSIGN_OR_RETURN(BodyModel model, LoadMpfb2BodyModel(options.body_model_dir));
    sim->body_model_ = std::make_unique<BodyModel>(std::move(model));
    for (const char* name : kClipFiles) {
      HM_ASSIGN_OR_RETURN(BvhClip clip, ReadBvh(fs::path(options.mocap_dir) / name));
      sim->clips_.push_back(std::make_unique<BvhClip>(std::move(clip)));
      sim->clip_names_.push_back(name);
    }
    for (const auto& clip : sim->clips_) {
      HM_ASSIGN_OR_RETURN(WalkCycle walk, FindWalkCycle(*clip));
      sim->walks_.push_back(walk);
    }
    FloorGrid grid(sim->room_, 0.1, 0.4);
    for (int k = 0; k < options.people; ++k) {
      sim->shapes_.push_back(RandomShape(people_rng));
      sim->appearances_.push_back(RandomAppearance(people_rng));
      const int clip = std::uniform_int_distribution<int>(
          0, static_cast<int>(sim->walks_.size()) - 1)(people_rng);
      sim->person_clip_.push_back(clip);
      sim->persons_.push_back(std::make_unique<Person>(*sim->body_model_, sim->shapes_.back(),
                                                       sim->appearances_.back(),
                                                       sim->walks_[static_cast<size_t>(clip)]));
      auto track = std::make_unique<Track>();
      track->speed_mps = sim->walks_[static_cast<size_t>(clip)].speed_mps;
      track->clip_offset_s = std::uniform_real_distribution<double>(0.0, 5.0)(people_rng);
      Eigen::Vector2d p;
      if (!grid.RandomFree(people_rng, &p)) {
        p = Eigen::Vector2d(sim->room_.width_m / 2, sim->room_.depth_m / 2);
      }
      track->points.push_back(p);
      double length = 0.0;
      for (int attempt = 0; attempt < 200 && length < track->speed_mps * duration + 1.0;
           ++attempt) {
        Eigen::Vector2d goal;
        if (!grid.RandomFree(people_rng, &goal)) break;
        const auto path = grid.Path(track->points.back(), goal);
        for (size_t i = 1; i < path.size(); ++i) {
          length += (path[i] - track->points.back()).norm();
          track->points.push_back(path[i]);
        }
      }
      track->s = {0.0};
      for (size_t i = 1; i < track->points.size(); ++i) {
        track->s.push_back(track->s.back() + (track->points[i] - track->points[i - 1]).norm());
      }
      sim->tracks_.push_back(std::move(track));
    }
  }
  HM_ASSIGN_OR_RETURN(const TrajectoryKind kind, ParseTrajectoryKind(options.trajectory));
  HM_ASSIGN_OR_RETURN(const Avoidance avoidance, ParseAvoidance(options.avoidance));
  const Simulator* self = sim.get();
  if (!options.PlansActivities() || options.people == 0) {
    sim->poses_ = MakeTrajectory(
        kind, sim->room_, options.frames, options.fps,
        [self](double t) { return self->PeopleAt(t); }, camera_rng, {}, avoidance);
  } else {
    HM_RETURN_IF_ERROR(sim->PlanActivities(kind, duration, camera_rng));
  }
  if (options.threads > 1) sim->pool_ = std::make_unique<ThreadPool>(options.threads);
  sim->renderer_ = std::unique_ptr<RendererHolder>(
      new RendererHolder{SceneRenderer(sim->room_, sim->camera_, sim->pool_.get()), {}});
  return sim;
}

std::vector<Eigen::Vector2d> Simulator::PeopleAt(double t) const {
  std::vector<Eigen::Vector2d> out;
  for (const auto& track : tracks_) {
    if (track->planned) {
      out.push_back(track->plan.At(t).position);
      continue;
    }
    Eigen::Vector2d p;
    double yaw;
    track->State(t, &p, &yaw);
    out.push_back(p);
  }
  return out;
}

Status Simulator::PlanActivities(TrajectoryKind kind, double duration_s,
                                 std::mt19937_64& camera_rng) {
  const SimOptions& options = options_;
  HM_ASSIGN_OR_RETURN(std::vector<ActivityKind> kinds, ParseActivities(options.activities));
  ActivityPlannerOptions planner_options;
  planner_options.kinds = kinds;
  planner_options.interval_s = options.activity_interval_s;
  planner_options.duration_s = options.activity_duration_s;
  planner_options.horizon_s = duration_s;
  ActivityPlanner planner(room_, planner_options);
  const FloorGrid& grid = planner.stop_grid();
  // Each person's own stream, apart from the walkers' (people_rng): their looks, clips and
  // starts are those of the walking-only simulator.
  std::vector<std::mt19937_64> rngs;
  for (size_t k = 0; k < tracks_.size(); ++k) {
    rngs.emplace_back(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 101 + k);
    Track& track = *tracks_[k];
    track.plan = planner.Plan(static_cast<int>(k), *persons_[k], track.points.front(),
                              track.speed_mps, track.clip_offset_s, rngs.back());
    track.planned = true;
  }
  const Simulator* self = this;
  auto final_people = [self](double t) { return self->PeopleAt(t); };
  HM_ASSIGN_OR_RETURN(const Avoidance avoidance, ParseAvoidance(options.avoidance));
  if (options.near_camera_stops == 0) {
    poses_ = MakeTrajectory(kind, room_, options.frames, options.fps, final_people, camera_rng, {},
                            avoidance);
    return Status::Ok();
  }
  // Stops in front of the camera: the camera's path is planned around the people's first
  // plans (the same draws twice), the stops are placed in its view, and the camera then keeps
  // clear of the people's final whereabouts.
  std::vector<ActivityPlan> first;
  for (const auto& track : tracks_) first.push_back(track->plan);
  auto first_people = [first](double t) {
    std::vector<Eigen::Vector2d> out;
    for (const ActivityPlan& plan : first) out.push_back(plan.At(t).position);
    return out;
  };
  std::mt19937_64 first_rng = camera_rng;
  const std::vector<Rigid3d> first_poses = MakeTrajectory(kind, room_, options.frames, options.fps,
                                                          first_people, first_rng, {}, avoidance);
  std::mt19937_64 stop_rng(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 99);
  std::vector<double> keep_until(tracks_.size(), 0.0);
  const double seconds = options.frames / options.fps;
  const int n = options.near_camera_stops;
  // Free floor points near the camera of time t and a little off its axis (so that the border
  // cuts a person there), a random side first; where the camera is.
  auto spots_at = [&](double t, Eigen::Vector2d* camera) {
    std::vector<Eigen::Vector2d> spots;
    const int frame = std::clamp(static_cast<int>(std::lround(t * options.fps)), 0,
                                 static_cast<int>(first_poses.size()) - 1);
    const Rigid3d& pose = first_poses[static_cast<size_t>(frame)];
    const Eigen::Vector3d forward = pose.RotationMatrix() * Eigen::Vector3d::UnitZ();
    Eigen::Vector2d ahead(forward.x(), forward.y());
    *camera = pose.translation().head<2>();
    if (ahead.norm() < 1e-3) return spots;
    ahead.normalize();
    for (double r : {1.5, 1.8, 1.3, 2.1, 2.4}) {
      for (double bearing : {0.2, 0.0, 0.3, 0.1}) {
        const double sign = std::uniform_int_distribution<int>(0, 1)(stop_rng) == 0 ? 1.0 : -1.0;
        const Eigen::Vector2d spot = *camera + r * (Eigen::Rotation2Dd(sign * bearing) * ahead);
        if (grid.Free(spot)) spots.push_back(spot);
      }
    }
    return spots;
  };
  for (int j = 0; j < n; ++j) {
    const size_t k = static_cast<size_t>(j) % tracks_.size();
    const double hold = std::max(3.0, options.activity_duration_s) *
                        std::uniform_real_distribution<double>(0.8, 1.2)(stop_rng);
    // The person whose turn it is, else the next who can get there; a person who cannot be
    // there in time is sent to where the camera looks when they can.
    bool placed = false;
    for (size_t turn = 0; turn < tracks_.size() && !placed; ++turn) {
      const size_t p = (k + turn) % tracks_.size();
      double at = seconds * (j + 0.5) / n;
      for (int late = 0; late < 3 && !placed; ++late) {
        Eigen::Vector2d camera;
        const std::vector<Eigen::Vector2d> spots = spots_at(at, &camera);
        const std::vector<Eigen::Vector2d> others = PeopleAt(at);
        double standing = at;
        for (const Eigen::Vector2d& spot : spots) {
          bool crowded = false;
          for (size_t o = 0; o < others.size(); ++o) {
            crowded = crowded || (o != p && (others[o] - spot).norm() < 0.7);
          }
          if (crowded) continue;
          const ActivityPlanner planner_before = planner;
          const ActivityPlan plan_before = tracks_[p]->plan;
          const std::mt19937_64 rng_before = rngs[p];
          const double face = std::atan2(camera.y() - spot.y(), camera.x() - spot.x());
          if (!planner.AddStop(static_cast<int>(p), *persons_[p], spot, at, face, hold,
                               keep_until[p], rngs[p], &tracks_[p]->plan, &standing)) {
            continue;
          }
          if (standing <= at + 0.5 || late == 2) {
            keep_until[p] = std::max(at, standing) + hold + 1.5;
            placed = true;
          } else {  // too late for this view: undo, try the view of when they can be there
            planner = planner_before;
            tracks_[p]->plan = plan_before;
            rngs[p] = rng_before;
          }
          break;
        }
        at = std::max(at + 0.5, standing + 0.5);
        if (at > seconds) break;
      }
    }
  }
  poses_ = MakeTrajectory(kind, room_, options.frames, options.fps, first_people, camera_rng,
                          final_people, avoidance);
  return Status::Ok();
}

Rigid3d Simulator::PoseAt(double t) const {
  const double f = std::clamp(t * options_.fps, 0.0, static_cast<double>(poses_.size() - 1));
  const size_t i = static_cast<size_t>(std::floor(f));
  const size_t j = std::min(i + 1, poses_.size() - 1);
  const double a = f - static_cast<double>(i);
  return Rigid3d(poses_[i].rotation().slerp(a, poses_[j].rotation()),
                 (1 - a) * poses_[i].translation() + a * poses_[j].translation());
}

Status Simulator::Render(int i, SimFrame* out) {
  if (i < 0 || i >= frame_count()) {
    return InvalidArgumentError("sim frame " + std::to_string(i) + " is outside [0, " +
                                std::to_string(frame_count()) + ")");
  }
  return RenderImpl(
      i, i / options_.fps, poses_[static_cast<size_t>(i)], [this](double ts) { return PoseAt(ts); },
      out);
}

Status Simulator::RenderView(int index, double t_s, const Rigid3d& world_from_camera,
                             SimFrame* out) {
  if (!std::isfinite(t_s) || t_s < 0)
    return InvalidArgumentError(fmt::format("sim view at time {}: times are >= 0", t_s));
  return RenderImpl(
      index, t_s, world_from_camera, [&world_from_camera](double) { return world_from_camera; },
      out);
}

Status Simulator::RenderImpl(int i, double t, const Rigid3d& world_from_camera,
                             const std::function<Rigid3d(double)>& pose_at, SimFrame* out) {
  out->index = i;
  out->timestamp_s = t;
  out->world_from_camera = world_from_camera;
  SceneRenderer& renderer = renderer_->renderer;
  auto& posed = renderer_->poses;
  posed.resize(persons_.size());
  auto render_at = [&](double time, const Rigid3d& pose, SceneView* view) {
    std::vector<PersonInstance> people;
    for (size_t k = 0; k < persons_.size(); ++k) {
      if (tracks_[k]->planned) {
        const ActivityPlan::Sample s = tracks_[k]->plan.At(time);
        persons_[k]->Pose(s.clip_time_s, s.position, s.yaw_rad, s.pose, &posed[k]);
      } else {
        Eigen::Vector2d p;
        double yaw;
        tracks_[k]->State(time, &p, &yaw);
        persons_[k]->Pose(time + tracks_[k]->clip_offset_s, p, yaw, &posed[k]);
      }
      people.push_back({persons_[k].get(), &posed[k]});
    }
    renderer.Render(pose, people, view);
  };
  SceneView view;
  Image<Eigen::Vector3f> radiance;
  const int n = options_.blur_samples;
  if (n > 1) {
    for (int s = 0; s < n; ++s) {
      const double ts =
          t + (static_cast<double>(s) / (n - 1) - 0.5) * options_.shutter_fraction / options_.fps;
      SceneView sub;
      render_at(ts, pose_at(ts), &sub);
      if (s == 0) {
        radiance = sub.radiance;
      } else {
        for (size_t p = 0; p < radiance.size(); ++p) radiance.data()[p] += sub.radiance.data()[p];
      }
    }
    for (size_t p = 0; p < radiance.size(); ++p) radiance.data()[p] /= static_cast<float>(n);
  }
  // The central (ground-truth) render last, so that `posed` holds the frame's bodies.
  render_at(t, out->world_from_camera, &view);
  if (n <= 1) radiance = view.radiance;

  // Exposure, noise, quantisation.
  const float gain = static_cast<float>(
      1.0 + options_.exposure_variation *
                (2.0 * Fbm(Eigen::Vector3f(static_cast<float>(t / 3.0), 0.5f, 0.5f), 2,
                           static_cast<std::uint32_t>(options_.seed) * 31u + 7u) -
                 1.0));
  std::mt19937_64 noise_rng(static_cast<std::uint64_t>(options_.seed) * 1000003ull +
                            static_cast<std::uint64_t>(i));
  std::normal_distribution<float> noise(0.0f, static_cast<float>(options_.noise_sigma));
  const bool add_noise = options_.noise_sigma > 0;
  out->color = ColorImage(camera_.width, camera_.height);
  for (size_t p = 0; p < radiance.size(); ++p) {
    const Eigen::Vector3f c = radiance.data()[p] * gain * 255.0f;
    auto q = [&](float v) {
      if (add_noise) v += noise(noise_rng);
      return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    };
    const std::uint8_t r = q(c.x()), g = q(c.y()), b = q(c.z());
    out->color.data()[p] = Rgb8{r, g, b};
  }
  out->depth = std::move(view.depth);
  out->static_depth = std::move(view.static_depth);
  out->instances = std::move(view.instances);
  out->people_mask = Mask(camera_.width, camera_.height, 0);
  std::vector<int> pixels(persons_.size(), 0);
  for (size_t p = 0; p < out->instances.size(); ++p) {
    const std::uint8_t id = out->instances.data()[p];
    if (id > 0) {
      out->people_mask.data()[p] = kMaskOn;
      ++pixels[id - 1];
    }
  }
  // Skeletons and visibility.
  const Rigid3d camera_from_world = out->world_from_camera.Inverse();
  out->people.clear();
  for (size_t k = 0; k < persons_.size(); ++k) {
    PersonTruth truth;
    truth.id = static_cast<int>(k);
    truth.smpl24 = posed[k].smpl24;
    truth.coco17 = posed[k].coco17;
    truth.mask_pixels = pixels[k];
    if (tracks_[k]->planned) truth.activity = tracks_[k]->plan.At(t).label;
    auto project = [&](const Eigen::Vector3d& p_world, Eigen::Vector2d* px) {
      const Eigen::Vector3d pc = camera_from_world * p_world;
      if (pc.z() <= 1e-3) {
        *px = Eigen::Vector2d(-1, -1);
        return false;
      }
      *px = camera_.Project(pc);
      const int u = static_cast<int>(std::lround(px->x())),
                v = static_cast<int>(std::lround(px->y()));
      if (!out->instances.Contains(u, v)) return false;
      if (out->instances(u, v) != k + 1) return false;
      return pc.z() - out->depth(u, v) < 0.25;
    };
    for (int j = 0; j < kSmpl24Count; ++j)
      truth.smpl24_visible[j] = project(truth.smpl24[j], &truth.smpl24_px[j]);
    for (int j = 0; j < kCoco17Count; ++j)
      truth.coco17_visible[j] = project(truth.coco17[j], &truth.coco17_px[j]);
    out->people.push_back(truth);
  }
  return Status::Ok();
}

nlohmann::json Simulator::SceneJson() const {
  nlohmann::json j;
  j["world_frame"] =
      "z up, z = 0 the floor, metres; the room spans [0, width] x [0, depth] x [0, height]";
  j["camera_axes"] = "OpenCV: x right, y down, z forward; poses are world_from_camera";
  j["seed"] = options_.seed;
  j["fps"] = options_.fps;
  j["frames"] = options_.frames;
  j["trajectory"] = options_.trajectory;
  j["camera"] = {{"width", camera_.width}, {"height", camera_.height}, {"fx", camera_.fx},
                 {"fy", camera_.fy},       {"cx", camera_.cx},         {"cy", camera_.cy}};
  j["room"] = {{"width_m", room_.width_m},
               {"depth_m", room_.depth_m},
               {"height_m", room_.height_m},
               {"triangles", room_.mesh.triangles.size()},
               {"materials", room_.materials.size()}};
  nlohmann::json furniture = nlohmann::json::array();
  const bool planned = options_.PlansActivities() && !tracks_.empty();
  for (const Footprint& f : room_.furniture) {
    furniture.push_back({{"kind", f.kind},
                         {"min_xy_m", {f.min.x(), f.min.y()}},
                         {"max_xy_m", {f.max.x(), f.max.y()}},
                         {"height_m", f.height_m}});
    if (planned && f.seat_height_m > 0) furniture.back()["seat_height_m"] = f.seat_height_m;
  }
  j["furniture"] = furniture;
  nlohmann::json people = nlohmann::json::array();
  for (size_t k = 0; k < persons_.size(); ++k) {
    const Appearance& a = appearances_[k];
    const BodyShape& s = shapes_[k];
    people.push_back({{"id", k},
                      {"instance_value", k + 1},
                      {"height_m", persons_[k]->height_m()},
                      {"shape",
                       {{"gender", s.gender == 0 ? "female" : "male"},
                        {"weight", s.weight},
                        {"height", s.height}}},
                      {"appearance",
                       {{"skin", RgbJson(a.skin)},
                        {"hair", RgbJson(a.hair)},
                        {"shirt", RgbJson(a.shirt)},
                        {"trousers", RgbJson(a.trousers)},
                        {"shoes", RgbJson(a.shoes)},
                        {"long_sleeves", a.long_sleeves},
                        {"shorts", a.shorts},
                        {"striped", a.striped}}},
                      {"clip", clip_names_[static_cast<size_t>(person_clip_[k])]},
                      {"walk_speed_mps", tracks_[k]->speed_mps}});
    if (tracks_[k]->planned) {
      nlohmann::json actions = nlohmann::json::array();
      for (const PlannedAction& a : tracks_[k]->plan.actions()) actions.push_back(ActionJson(a));
      people.back()["actions"] = actions;
    }
  }
  j["people"] = people;
  if (planned) {
    j["activities"] = {
        {"option", options_.activities},
        {"interval_s", options_.activity_interval_s},
        {"duration_s", options_.activity_duration_s},
        {"near_camera_stops", options_.near_camera_stops},
        {"labels",
         "skeletons.json 'activity' per person and frame: walking, standing, sitting, "
         "bending, crouching; a transition takes the label of the pose with the larger "
         "weight; gesturing is standing"}};
  }
  j["keypoint_sets"] = {
      {"smpl24", std::vector<std::string>(Smpl24Names().begin(), Smpl24Names().end())},
      {"coco17", std::vector<std::string>(Coco17Names().begin(), Coco17Names().end())}};
  j["files"] = {{"static_mesh", "static_mesh.ply"},
                {"skeletons", "skeletons.json"},
                {"static_depth", "frame-%06d.static_depth.png (16-bit, mm)"},
                {"instances", "frame-%06d.instances.png (8-bit, 0 = none, k + 1 = person k)"},
                {"people_mask", "frame-%06d.mask.png (8-bit, 255 = person)"}};
  return j;
}

std::string SimulatedAltitudeCsv(const SimOptions& options, const std::vector<double>& times,
                                 const std::vector<double>& heights_m) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(options.seed) * 0x9E3779B97F4A7C15ull + 17);
  std::normal_distribution<double> noise(0.0, options.altitude_noise_cm);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::string out = "t,height_m,tof_cm\n";
  if (options.altitude_rate_hz <= 0) return out;
  double next = times.empty() ? 0 : times.front();
  for (size_t i = 0; i < times.size(); ++i) {
    if (times[i] + 1e-9 < next) continue;
    next += 1.0 / options.altitude_rate_hz;
    double tof = heights_m[i] * 100.0 / 1.1 + 10.0 + noise(rng);
    if (uniform(rng) < options.altitude_glitch_rate)
      tof += (uniform(rng) < 0.5 ? -1 : 1) * (20.0 + 40.0 * uniform(rng)) / 1.1;
    const int tof_cm = std::max(10, static_cast<int>(std::lround(tof)));
    out += fmt::format("{:.6f},{:.3f},{}\n", times[i], (tof_cm - 10) * 1.1 / 100.0, tof_cm);
  }
  return out;
}

nlohmann::json PeopleTruthJson(const std::vector<PersonTruth>& truth) {
  nlohmann::json people = nlohmann::json::array();
  for (const PersonTruth& p : truth) {
    auto points = [](const auto& a) {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& v : a) {
        nlohmann::json e = nlohmann::json::array();
        for (int c = 0; c < v.size(); ++c) e.push_back(std::round(v[c] * 1e6) / 1e6);
        out.push_back(e);
      }
      return out;
    };
    people.push_back(
        {{"id", p.id},
         {"mask_pixels", p.mask_pixels},
         {"smpl24", points(p.smpl24)},
         {"smpl24_px", points(p.smpl24_px)},
         {"smpl24_visible", std::vector<bool>(p.smpl24_visible.begin(), p.smpl24_visible.end())},
         {"coco17", points(p.coco17)},
         {"coco17_px", points(p.coco17_px)},
         {"coco17_visible", std::vector<bool>(p.coco17_visible.begin(), p.coco17_visible.end())}});
    if (!p.activity.empty()) people.back()["activity"] = p.activity;
  }
  return people;
}

nlohmann::json SkeletonsTruthHeader(const Simulator& sim) {
  nlohmann::json skeletons;
  skeletons["world_frame"] = "z up, z = 0 the floor, metres";
  skeletons["keypoint_sets"] = sim.SceneJson()["keypoint_sets"];
  skeletons["visibility"] =
      "in the image, in front of the camera, on this person's mask, surface at most 0.25 m nearer";
  if (sim.options().PlansActivities() && sim.options().people > 0) {
    skeletons["activity"] =
        "walking, standing, sitting, bending or crouching; a transition takes the label of the "
        "pose with the larger weight; gesturing is standing";
  }
  return skeletons;
}

Status WriteSimSequence(const SimOptions& options, const fs::path& dir,
                        const std::function<void(const SimProgress&)>& progress) {
  HM_ASSIGN_OR_RETURN(std::unique_ptr<Simulator> sim, Simulator::Create(options));
  HM_ASSIGN_OR_RETURN(SequenceWriter writer,
                      SequenceWriter::Create(dir, sim->camera(), sim->camera()));
  HM_RETURN_IF_ERROR(WritePly(dir / "static_mesh.ply", sim->room().mesh));
  HM_RETURN_IF_ERROR(WriteJsonFile(dir / "scene.json", sim->SceneJson()));
  HM_RETURN_IF_ERROR(config::WriteFile((dir / "sim_config.yaml").string(), options));
  nlohmann::json skeleton_frames = nlohmann::json::array();
  const auto start = std::chrono::steady_clock::now();
  SimFrame f;
  std::vector<double> times, heights;
  for (int i = 0; i < sim->frame_count(); ++i) {
    HM_RETURN_IF_ERROR(sim->Render(i, &f));
    times.push_back(f.timestamp_s);
    heights.push_back(f.world_from_camera.translation().z());
    Frame frame;
    frame.index = i;
    frame.timestamp_s = f.timestamp_s;
    frame.color = f.color;
    frame.color_camera = sim->camera();
    frame.depth = f.depth;
    frame.depth_camera = sim->camera();
    frame.world_from_camera = f.world_from_camera;
    HM_RETURN_IF_ERROR(writer.Write(frame));
    HM_RETURN_IF_ERROR(WriteDepthPng(dir / FrameName(i, "static_depth.png"), f.static_depth));
    HM_RETURN_IF_ERROR(WriteMaskPng(dir / FrameName(i, "instances.png"), f.instances));
    HM_RETURN_IF_ERROR(WriteMaskPng(dir / FrameName(i, "mask.png"), f.people_mask));
    if (options.write_overlays) {
      static constexpr int kBones[][2] = {{5, 7},  {7, 9},  {6, 8},   {8, 10},  {5, 6},   {11, 12},
                                          {5, 11}, {6, 12}, {11, 13}, {13, 15}, {12, 14}, {14, 16},
                                          {0, 1},  {0, 2},  {1, 3},   {2, 4}};
      ColorImage overlay = f.color;
      const Rigid3d camera_from_world = f.world_from_camera.Inverse();
      for (const PersonTruth& p : f.people) {
        for (const auto& bone : kBones) {
          const std::vector<Eigen::Vector3f> line = {
              (camera_from_world * p.coco17[bone[0]]).cast<float>(),
              (camera_from_world * p.coco17[bone[1]]).cast<float>()};
          DrawPolyline3d(line, sim->camera(), Rgb8{255, 220, 0}, 2, &f.depth, &overlay, 0.3f);
        }
        for (int j = 0; j < kCoco17Count; ++j) {
          DrawPoint3d((camera_from_world * p.coco17[j]).cast<float>(), sim->camera(),
                      p.coco17_visible[j] ? Rgb8{0, 230, 0} : Rgb8{230, 0, 0}, 3, nullptr,
                      &overlay);
        }
      }
      HM_RETURN_IF_ERROR(WriteColorPng(dir / FrameName(i, "overlay.png"), overlay));
    }
    skeleton_frames.push_back(
        {{"index", i}, {"timestamp_s", f.timestamp_s}, {"people", PeopleTruthJson(f.people)}});
    if (progress) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      progress({i + 1, sim->frame_count(), elapsed});
    }
  }
  nlohmann::json skeletons = SkeletonsTruthHeader(*sim);
  skeletons["frames"] = skeleton_frames;
  if (options.altitude_rate_hz > 0) {
    HM_RETURN_IF_ERROR(
        WriteFileAtomic(dir / "altitude.csv", SimulatedAltitudeCsv(options, times, heights)));
  }
  return WriteJsonFile(dir / "skeletons.json", skeletons, 1);
}

}  // namespace hybridmap::sim
