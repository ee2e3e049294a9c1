#pragma once
/// Camera trajectories through a synthetic room: a drone flight like the paper's (take-off, the
/// up-and-down "training" motion used for scale estimation, then flying around at 0.8-2 m,
/// yawing, sometimes approaching people), a hand-held walk and an orbit. Poses are
/// world_from_camera (OpenCV camera axes; world z up, z = 0 the floor; metres).

#include <Eigen/Core>
#include <functional>
#include <random>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/sim/room.h"

namespace hybridmap::sim {

enum class TrajectoryKind { kDrone, kHandheld, kOrbit };

/// "drone", "handheld", "orbit".
StatusOr<TrajectoryKind> ParseTrajectoryKind(std::string_view name);

/// Camera poses look at their targets with the core's LookAt (image up towards world +z).
using ::hybridmap::LookAt;

/// Where the people are at time t (seconds): world (x, y) per person.
using PeopleAt = std::function<std::vector<Eigen::Vector2d>(double t_s)>;

/// How the camera keeps away from people:
/// - kPush: each frame's planned position pushed straight out of a 1.2 m disc around each
///   person. A person who walks through the planned path flips the push from one side to the
///   other, and the camera jumps up to 2.4 m between two frames.
/// - kFly: as a pilot flies around them: the camera follows the plan's motion from where it is,
///   drifts back to the plan (1 s time constant), is pushed out of the discs from there, and
///   never moves faster than 1.5 m/s more than the plan does. No jumps; a person may come
///   inside the disc where the walls leave no way out.
enum class Avoidance { kPush, kFly };
StatusOr<Avoidance> ParseAvoidance(std::string_view name);

/// Poses of `frames` frames at `fps` through `room`. `people` (may be empty) lets the drone fly
/// towards people; the camera keeps 1.2 m (horizontally) from where `avoid` puts them (empty:
/// `people`), so that a path planned around some people's whereabouts can avoid others'.
std::vector<Rigid3d> MakeTrajectory(TrajectoryKind kind, const Room& room, int frames, double fps,
                                    const PeopleAt& people, std::mt19937_64& rng,
                                    const PeopleAt& avoid = {},
                                    Avoidance avoidance = Avoidance::kPush);

}  // namespace hybridmap::sim
