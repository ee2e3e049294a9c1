#pragma once
/// Timelines of sim people who do more than walk (SimOptions::activities): walking legs on
/// collision-free floor paths and, between them, actions in place (stand, bend over, crouch,
/// gesture) or on a seat (a sofa's seat or a box of seat height: walk up to it, turn, sit, stand
/// up). Every action blends in and out: walking -> standing (slerp of the bones' rotations, while
/// turning to the action's heading), standing -> the activity (its pose parameters, the feet
/// planted), a hold, and back. Also stops placed in front of the camera, where a person is seen
/// close and cut by the image border. Deterministic for a random generator's state. World frame:
/// z up, z = 0 the floor, metres.

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/sim/body.h"
#include "hybridmap/sim/room.h"

namespace hybridmap::sim {

/// The actions of an `activities` option: "walk" (none), "mixed" (all five) or a comma-separated
/// list of walk, stand, sit, bend, crouch, gesture. Errors name the unknown word.
StatusOr<std::vector<ActivityKind>> ParseActivities(const std::string& text);

/// The ground-truth label of a pose: "walking", "standing", "sitting", "bending", "crouching".
/// A blend is labelled by the pose with the larger weight; standing still and gesturing are
/// "standing".
const char* ActivityLabel(ActivityKind kind);

/// A floor polyline walked at constant speed.
struct FloorPath {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> s;  // arc length at each point

  explicit FloorPath(std::vector<Eigen::Vector2d> points = {});
  double length() const { return s.empty() ? 0.0 : s.back(); }
  /// The point at arc length `d` (clamped to the path).
  Eigen::Vector2d At(double d) const;
  /// Heading (rad, counter-clockwise from +x) of the path around `d`, smoothed over +-0.35 m.
  double Yaw(double d) const;
  /// The path cut at arc length `d`.
  FloorPath Prefix(double d) const;
};

/// One planned action. Phases: [t0, t_stand] walking -> standing while turning from yaw_in to
/// yaw_hold; [t_stand, t_active] standing -> the activity; [t_active, t_release] the activity;
/// [t_release, t_standing] back to standing; [t_standing, t1] standing -> walking while turning
/// to yaw_out.
struct PlannedAction {
  ActivityPose pose;  // kind and parameters; weights and time are set per instant
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // the point between the feet
  /// Where the walk ends and the next begins: `position`, except in front of a seat, where the
  /// person steps back from it to `position` while turning (and forward again), so that the
  /// walking strides keep off the seat.
  Eigen::Vector2d step_from = Eigen::Vector2d::Zero();
  double yaw_in = 0, yaw_hold = 0, yaw_out = 0;  // heading (rad)
  double t0 = 0, t_stand = 0, t_active = 0, t_release = 0, t_standing = 0, t1 = 0;
  /// kSit: the furniture index of the seat and where the pelvis is over it.
  int seat_furniture = -1;
  Eigen::Vector2d seat_pelvis = Eigen::Vector2d::Zero();
  bool near_camera = false;
};

/// A person's timeline from t = 0: walking legs and actions back to back.
class ActivityPlan {
 public:
  struct Sample {
    Eigen::Vector2d position = Eigen::Vector2d::Zero();
    double yaw_rad = 0.0;
    double clip_time_s = 0.0;  // time in the walking clip (frozen during an action)
    ActivityPose pose;         // pose.walk_weight = 1 while walking
    const char* label = "walking";
  };
  /// The state at time `t_s` (before 0: as at 0; after the end: as at the end).
  Sample At(double t_s) const;
  const std::vector<PlannedAction>& actions() const { return actions_; }
  /// End of the planned time.
  double end_s() const;

 private:
  friend class ActivityPlanner;
  struct Leg {
    double t0 = 0, t1 = 0;
    double clip_s = 0;  // clip time at t0
    FloorPath path;     // walking legs
    int action = -1;    // index into actions_, or -1 for a walking leg
  };
  std::vector<Leg> legs_;
  std::vector<PlannedAction> actions_;
  double speed_mps_ = 1.0;
};

/// A place to sit: a stretch of a seat's front edge with the direction a seated person faces.
struct SeatSlot {
  int furniture = -1;
  int resource = -1;  // slots sharing a resource take one person at a time
  Eigen::Vector2d edge = Eigen::Vector2d::Zero();   // the middle of the slot's front edge
  Eigen::Vector2d front = Eigen::Vector2d::Zero();  // unit, away from the seat
  double height_m = 0.45;
  double depth_m = 0.5;  // from the front edge to the backrest (or the far side)
};
/// The seat slots of a room: sofas (one every 0.6 m between the armrests, facing forward) and
/// boxes of seat height (one per side, one person at a time).
std::vector<SeatSlot> FindSeatSlots(const Room& room);

struct ActivityPlannerOptions {
  std::vector<ActivityKind> kinds;  // empty: walking only (stops near the camera still happen)
  double interval_s = 6.0;          // mean walking time between actions
  double duration_s = 4.0;          // mean hold of an action
  double horizon_s = 10.0;          // plans cover [0, horizon_s]
};

/// Plans the people of one room one after the other (seats taken by one are not offered to the
/// next in the same time). People walk 0.3 m clear of the walls and furniture (the walkers of
/// the walking-only simulator 0.4 m: more of a cluttered room's floor is connected) and stop
/// 0.5 m clear of them (at their goals, their actions), so that their strides keep off the
/// furniture. Holds a reference to `room`.
class ActivityPlanner {
 public:
  ActivityPlanner(const Room& room, ActivityPlannerOptions options);
  /// Where people may stop: 0.5 m clear of the walls and furniture.
  const FloorGrid& stop_grid() const { return stop_grid_; }

  /// A plan for person `id` (body `person`, walking at `speed_mps`, the clip at
  /// `clip_offset_s` at t = 0) from `start` (a free floor point), drawing from `rng`.
  ActivityPlan Plan(int id, const Person& person, const Eigen::Vector2d& start, double speed_mps,
                    double clip_offset_s, std::mt19937_64& rng);

  /// Makes person `id` walk to `spot` (a free floor point) to be there, turned to `face_yaw`,
  /// from about `at_s` for about `hold_s`, doing one of the options' in-place actions (standing
  /// without any), then plans on from there. False (the plan unchanged) when the person cannot
  /// leave its plan without undoing what it does before `keep_until_s`, or cannot reach the
  /// spot. `standing_s` (may be null): when the person stands there, turned.
  bool AddStop(int id, const Person& person, const Eigen::Vector2d& spot, double at_s,
               double face_yaw, double hold_s, double keep_until_s, std::mt19937_64& rng,
               ActivityPlan* plan, double* standing_s = nullptr);

 private:
  struct Reservation {
    int resource, person;
    double t0, t1;
  };
  struct State;
  void Extend(int id, const Person& person, std::mt19937_64& rng, State* state, ActivityPlan* plan);
  bool RandomWalk(double length_m, std::mt19937_64& rng, std::vector<Eigen::Vector2d>* points);
  bool SeatFree(int resource, double t0, double t1) const;
  void StartAction(PlannedAction action, double hold_s, State* state, ActivityPlan* plan);
  void FinishPending(double yaw_out, State* state, ActivityPlan* plan);

  const Room* room_;
  FloorGrid grid_, stop_grid_;
  ActivityPlannerOptions options_;
  std::vector<SeatSlot> seats_;
  std::vector<Reservation> reservations_;
};

}  // namespace hybridmap::sim
