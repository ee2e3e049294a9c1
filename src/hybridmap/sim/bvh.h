#pragma once
/// BVH motion capture (Biovision hierarchy): the joint tree with rest offsets and the motion
/// channels, with forward kinematics. Units are the file's (the scaled CMU clips: metres); the
/// frame is the file's (CMU: y up, the actor faces +z at rest, the actor's left at +x).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::sim {

struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // from the parent, rest frame
  /// Channel kinds in file order: 0..2 = X/Y/Z position, 3..5 = X/Y/Z rotation (degrees).
  std::vector<int> channels;
  int first_channel = 0;  // index of the first channel in a frame's values
  /// Sum of the offsets down the first-child chain to the first non-zero offset (the bone's rest
  /// direction; zero for a leaf without an end site).
  Eigen::Vector3d rest_direction = Eigen::Vector3d::Zero();
};

struct BvhClip {
  std::vector<BvhJoint> joints;  // parents before children
  std::vector<std::vector<double>> frames;
  double frame_time_s = 0.0;

  int JointIndex(const std::string& name) const;
  /// Global rotations (rest global = identity) and positions of every joint in frame `f`.
  void Pose(int f, std::vector<Eigen::Quaterniond>* global_rotation,
            std::vector<Eigen::Vector3d>* global_position) const;
};

/// Parses a BVH file. Errors name the file and line.
StatusOr<BvhClip> ReadBvh(const std::filesystem::path& path);

}  // namespace hybridmap::sim
