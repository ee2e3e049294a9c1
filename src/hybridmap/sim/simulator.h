#pragma once
/// `hybridmap sim`: synthetic populated indoor sequences with exact ground truth. A procedural
/// room (room.h) with people walking collision-free paths between the furniture (body.h), and
/// optionally standing, sitting, bending, crouching and gesturing (activity_plan.h), seen
/// by a moving camera (camera_path.h), rendered on the CPU (scene_renderer.h). Everything is a
/// deterministic function of the options (the seed included): the same options give
/// byte-identical output, frames can be rendered in any order.
///
/// World frame: z up, z = 0 the floor, metres; the room spans [0, W] x [0, D] x [0, H].
/// Poses are world_from_camera with OpenCV camera axes.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/sim/body.h"
#include "hybridmap/sim/camera_path.h"
#include "hybridmap/sim/room.h"

namespace hybridmap::sim {

struct SimOptions {
  int seed = 1;
  int people = 3;
  /// What the people do besides walking (activity_plan.h): "walk" (walking only), "mixed" (all
  /// of stand, sit, bend, crouch, gesture) or a comma-separated list of them. Their random draws
  /// come from their own streams: with the defaults ("walk", no near-camera stops) the output is
  /// that of the walking-only simulator.
  std::string activities = "walk";
  /// Mean walking time between two actions (s) and mean hold of an action (s; sitting lasts
  /// half as long again).
  double activity_interval_s = 6.0;
  double activity_duration_s = 4.0;
  /// Stops planned 1.3-2.4 m in front of the camera, spread over the sequence and the people
  /// (round robin), where a person stands (or does one of the activities that are not sitting)
  /// close to the camera, cut by the image border. 0 = none.
  int near_camera_stops = 0;
  int frames = 300;
  double fps = 30.0;
  std::string trajectory = "drone";
  /// How the camera keeps 1.2 m from people (camera_path.h): "push" (each frame pushed out,
  /// which jumps where a person crosses the path) or "fly" (flown around them, no jumps).
  std::string avoidance = "push";
  /// Image size; intrinsics are the Tello's (960x720: fx 921.17, fy 919.02, cx 459.90, cy 351.24)
  /// scaled to it unless fx/fy/cx/cy are set (> 0).
  int width = 640;
  int height = 480;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  /// Gaussian colour noise, standard deviation in 8-bit levels (0 = none).
  double noise_sigma = 1.5;
  /// Sub-frames averaged for motion blur (1 = none), over `shutter_fraction` of a frame interval.
  int blur_samples = 1;
  double shutter_fraction = 0.5;
  /// Relative amplitude of slow automatic-exposure changes (0 = constant exposure).
  double exposure_variation = 0.1;
  /// Folders of the body model and the BVH clips (data/body-model, data/cmu-mocap); needed
  /// only with people > 0.
  std::string body_model_dir;
  /// Also write frame-%06d.overlay.png: the colour with the COCO-17 skeletons drawn (visible
  /// keypoints green, hidden ones red).
  bool write_overlays = false;
  /// Thread budget for shading (the output does not depend on it).
  int threads = 2;
  std::string mocap_dir;
  /// The altitude stream (altitude.csv), as a Tello's downward time-of-flight sensor gives it:
  /// whole centimetres of tof = height / 1.1 + 10 cm (it reads 10 on the floor), Gaussian noise,
  /// and rare glitches; the height written is the original client's correction
  /// (tof - 10) * 1.1 / 100 m. 0 Hz = no altitude file.
  double altitude_rate_hz = 10.0;
  double altitude_noise_cm = 1.0;
  double altitude_glitch_rate = 0.01;
  RoomOptions room;

  template <typename V>
  void Visit(V& v) {
    v("seed", seed, "random seed: the same seed gives byte-identical output");
    v("people", people, "number of people walking in the room");
    v("activities", activities,
      "what people do besides walking: walk (nothing else), mixed, or a list of stand, sit, "
      "bend, crouch, gesture");
    v("activity_interval_s", activity_interval_s, "mean walking time between actions (s)");
    v("activity_duration_s", activity_duration_s, "mean duration of an action (s)");
    v("near_camera_stops", near_camera_stops,
      "stops of people 1.3-2.4 m in front of the camera, cut by the image border");
    v("frames", frames, "number of frames");
    v("fps", fps, "frames per second");
    v("trajectory", trajectory, "camera trajectory: drone, handheld or orbit");
    v("avoidance", avoidance,
      "how the camera keeps from people: push (out of their discs each frame; jumps where one "
      "crosses the path) or fly (flown around them)");
    v("width", width, "image width (px)");
    v("height", height, "image height (px)");
    v("fx", fx, "focal length x (px); 0 = the Tello's scaled to the image size");
    v("fy", fy, "focal length y (px); 0 = the Tello's scaled");
    v("cx", cx, "principal point x (px); 0 = the Tello's scaled");
    v("cy", cy, "principal point y (px); 0 = the Tello's scaled");
    v("noise_sigma", noise_sigma, "colour noise standard deviation (8-bit levels)");
    v("blur_samples", blur_samples, "sub-frames averaged for motion blur (1 = none)");
    v("shutter_fraction", shutter_fraction, "exposure time as a fraction of the frame interval");
    v("exposure_variation", exposure_variation, "relative amplitude of exposure changes");
    v("write_overlays", write_overlays, "also write skeleton overlay pictures");
    v("threads", threads, "thread budget for shading (output does not depend on it)");
    v("body_model_dir", body_model_dir, "folder of the body model (data/body-model)");
    v("mocap_dir", mocap_dir, "folder of the BVH clips (data/cmu-mocap)");
    v("altitude_rate_hz", altitude_rate_hz,
      "rate of the simulated time-of-flight altitude (altitude.csv; 0 = none)");
    v("altitude_noise_cm", altitude_noise_cm, "its noise before rounding to whole cm (sigma)");
    v("altitude_glitch_rate", altitude_glitch_rate,
      "share of its samples that are glitches (20-60 cm off)");
    v("room", room, "room generation");
  }
  Status Validate() const;
  /// The colour (= depth) camera these options give.
  PinholeCamera Camera() const;
  /// Whether people follow activity plans (activities other than walk, or near-camera stops);
  /// false: the walking-only simulator.
  bool PlansActivities() const;
};

/// Ground truth of one person in one frame. Keypoints are world points (metres); `*_px` are
/// their projections (pixels; meaningless where `*_visible` is false and the point is behind the
/// camera). A keypoint is visible when it projects inside the image in front of the camera, the
/// pixel shows this person, and the surface there is at most 0.25 m nearer than the keypoint
/// (joints lie inside the body).
struct PersonTruth {
  int id = 0;  // person index; the instance image holds id + 1
  std::array<Eigen::Vector3d, kSmpl24Count> smpl24;
  std::array<Eigen::Vector3d, kCoco17Count> coco17;
  std::array<Eigen::Vector2d, kSmpl24Count> smpl24_px;
  std::array<Eigen::Vector2d, kCoco17Count> coco17_px;
  std::array<bool, kSmpl24Count> smpl24_visible{};
  std::array<bool, kCoco17Count> coco17_visible{};
  int mask_pixels = 0;
  /// With activity plans: "walking", "standing", "sitting", "bending" or "crouching" (a
  /// transition is labelled by the pose with the larger weight; gesturing is "standing"); empty
  /// for the walking-only simulator, where everyone walks.
  std::string activity;
};

struct SimFrame {
  int index = 0;
  double timestamp_s = 0.0;
  Rigid3d world_from_camera;
  ColorImage color;
  DepthImage depth;               // metres, people included (a perfect depth sensor)
  DepthImage static_depth;        // metres, the room alone (a perfect depopulation)
  Image<std::uint8_t> instances;  // 0 = no person, k + 1 = person k
  Mask people_mask;               // 255 where any person is
  std::vector<PersonTruth> people;
};

class Simulator {
 public:
  /// Validates the options, builds the room, the people and the trajectory.
  static StatusOr<std::unique_ptr<Simulator>> Create(const SimOptions& options);
  ~Simulator();

  int frame_count() const { return options_.frames; }
  const SimOptions& options() const { return options_; }
  const PinholeCamera& camera() const { return camera_; }
  const Room& room() const { return room_; }
  const std::vector<Rigid3d>& poses() const { return poses_; }
  /// Renders frame `i` in [0, frame_count()); independent of the order frames are rendered in.
  Status Render(int i, SimFrame* out);
  /// Renders the scene at time `t_s` (seconds; the people where they are then) from any camera
  /// pose, without motion blur: what an interactive camera (the Tello emulator) sees. `index`
  /// only labels the frame and seeds its noise.
  Status RenderView(int index, double t_s, const Rigid3d& world_from_camera, SimFrame* out);
  /// The scene description written as scene.json.
  nlohmann::json SceneJson() const;
  /// Positions of the people on the floor at time t (seconds).
  std::vector<Eigen::Vector2d> PeopleAt(double t_s) const;

 private:
  struct Track;
  explicit Simulator(const SimOptions& options);
  Rigid3d PoseAt(double t_s) const;
  Status RenderImpl(int index, double t_s, const Rigid3d& world_from_camera,
                    const std::function<Rigid3d(double)>& pose_at, SimFrame* out);
  // With activity plans: the people's plans and the camera's trajectory.
  Status PlanActivities(TrajectoryKind kind, double duration_s, std::mt19937_64& camera_rng);

  SimOptions options_;
  PinholeCamera camera_;
  Room room_;
  std::unique_ptr<BodyModel> body_model_;
  std::vector<std::unique_ptr<BvhClip>> clips_;
  std::vector<std::string> clip_names_;
  std::vector<WalkCycle> walks_;
  std::vector<std::unique_ptr<Person>> persons_;
  std::vector<BodyShape> shapes_;
  std::vector<Appearance> appearances_;
  std::vector<int> person_clip_;
  std::vector<std::unique_ptr<Track>> tracks_;
  std::vector<Rigid3d> poses_;
  std::unique_ptr<ThreadPool> pool_;
  struct RendererHolder;
  std::unique_ptr<RendererHolder> renderer_;
};

struct SimProgress {
  int done = 0;
  int total = 0;
  double elapsed_s = 0.0;
};

/// The altitude.csv text for the frames' times and camera heights (metres above the floor):
/// samples at `altitude_rate_hz` through the Tello sensor model of the options.
std::string SimulatedAltitudeCsv(const SimOptions& options, const std::vector<double>& times,
                                 const std::vector<double>& heights_m);

/// One frame's people as skeletons.json writes them ("people": id, mask_pixels, smpl24,
/// smpl24_px, smpl24_visible, coco17, coco17_px, coco17_visible, activity).
nlohmann::json PeopleTruthJson(const std::vector<PersonTruth>& people);
/// skeletons.json without its "frames": the world frame, keypoint sets, visibility rule.
nlohmann::json SkeletonsTruthHeader(const Simulator& sim);

/// Writes a sequence to `dir` (created; must not already hold one):
///   calib.json, frame-%06d.{color,depth}.png, frame-%06d.pose.txt, timestamps.txt
///     (the project's sequence layout, io/sequence_writer.h; depth includes the people)
///   frame-%06d.static_depth.png  16-bit millimetres, the room alone
///   frame-%06d.instances.png     8-bit, 0 = no person, k + 1 = person k
///   frame-%06d.mask.png          8-bit, 255 = any person
///   skeletons.json               per frame and person: SMPL-24 and COCO-17 keypoints (world),
///                                pixels and visibility; with activity plans the activity
///   static_mesh.ply              the room's mesh (world frame, vertex colours)
///   scene.json                   world frame, room, furniture, people, camera, trajectory;
///                                with activity plans each person's planned actions
///   altitude.csv                 t, height_m, tof_cm: the simulated Tello altitude stream
///   sim_config.yaml              the effective options
///   frame-%06d.overlay.png       (with write_overlays) colour with the COCO-17 skeletons
Status WriteSimSequence(const SimOptions& options, const std::filesystem::path& dir,
                        const std::function<void(const SimProgress&)>& progress = {});

}  // namespace hybridmap::sim
