#pragma once
/// The people of one frame as JSON, as skeletons.jsonl lines and the Skeletons channel carry
/// them: [{"track_id", "keypoint_set", "keypoints": [[x, y, z, score], ...]}] (world, metres).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hybridmap/people/keypoint_set.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap {

inline nlohmann::json SkeletonsJson(const std::vector<people::Skeleton>& skeletons) {
  nlohmann::json list = nlohmann::json::array();
  for (const people::Skeleton& s : skeletons) {
    nlohmann::json points = nlohmann::json::array();
    for (size_t k = 0; k < s.points_world.size(); ++k) {
      const Eigen::Vector3d& q = s.points_world[k];
      points.push_back({q.x(), q.y(), q.z(), k < s.scores.size() ? s.scores[k] : 1.0f});
    }
    list.push_back({{"track_id", s.track_id},
                    {"keypoint_set", std::string(people::GetKeypointSet(s.keypoint_set).name)},
                    {"keypoints", points}});
  }
  return list;
}

}  // namespace hybridmap
