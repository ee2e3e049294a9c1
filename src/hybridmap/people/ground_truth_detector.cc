#include "hybridmap/people/ground_truth_detector.h"

#include <cmath>
#include <map>
#include <random>
#include <string>

#include "hybridmap/io/json_io.h"

namespace hybridmap::people {
namespace {

struct TruthPerson {
  int id = 0;
  std::vector<Eigen::Vector3d> points;  // COCO-17, world
  std::vector<bool> visible;
};

class GroundTruthDetector final : public SkeletonDetector {
 public:
  GroundTruthDetector(GroundTruthDetectorOptions options,
                      std::map<int, std::vector<TruthPerson>> frames)
      : options_(std::move(options)), frames_(std::move(frames)) {}

  StatusOr<std::vector<DetectedPerson>> Detect(const DetectorFrame& frame) const override {
    if (frame.color == nullptr) return InvalidArgumentError("DetectorFrame without colour");
    if (frame.frame_index < 0) {
      return InvalidArgumentError(
          "the ground_truth detector needs DetectorFrame::frame_index (the sequence's frame)");
    }
    const auto it = frames_.find(frame.frame_index);
    if (it == frames_.end()) {
      return NotFoundError(options_.file.string() + ": no frame with index " +
                           std::to_string(frame.frame_index));
    }
    const Rigid3d camera_from_world = frame.world_from_camera.Inverse();
    std::vector<DetectedPerson> out;
    for (const TruthPerson& p : it->second) {
      int visible = 0;
      for (bool v : p.visible) visible += v ? 1 : 0;
      if (visible < options_.min_visible) continue;
      // One stream per (seed, frame, person): the same noise whatever else is detected.
      std::seed_seq seq{static_cast<std::uint32_t>(options_.seed),
                        static_cast<std::uint32_t>(options_.seed >> 32),
                        static_cast<std::uint32_t>(frame.frame_index),
                        static_cast<std::uint32_t>(p.id)};
      std::mt19937 rng(seq);
      std::normal_distribution<double> noise(0.0, options_.noise_m);
      DetectedPerson d;
      Skeleton world;
      world.keypoint_set = KeypointSetId::kCoco17;
      d.image.keypoint_set = KeypointSetId::kCoco17;
      d.image.score = 1.0f;
      Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
      for (size_t k = 0; k < p.points.size(); ++k) {
        Eigen::Vector3d q = p.points[k];
        if (options_.noise_m > 0.0) q += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        const float score = p.visible[k] ? 1.0f : 0.0f;
        world.points_world.push_back(q);
        world.scores.push_back(score);
        const Eigen::Vector3d c = camera_from_world * q;
        const Eigen::Vector2d px =
            c.z() > 1e-6 ? frame.camera.Project(c) : Eigen::Vector2d(-1.0, -1.0);
        d.image.points_px.push_back(px);
        d.image.scores.push_back(c.z() > 1e-6 ? score : 0.0f);
        if (p.visible[k]) {
          lo = lo.cwiseMin(px);
          hi = hi.cwiseMax(px);
        }
      }
      d.image.box_px = {lo.x(), lo.y(), hi.x(), hi.y()};
      d.world = std::move(world);
      out.push_back(std::move(d));
    }
    return out;
  }
  KeypointSetId keypoint_set() const override { return KeypointSetId::kCoco17; }

 private:
  GroundTruthDetectorOptions options_;
  std::map<int, std::vector<TruthPerson>> frames_;
};

Status Bad(const std::string& where, const std::string& field, const std::string& what) {
  return DataLossError(where + ": field '" + field + "' " + what);
}

}  // namespace

StatusOr<std::unique_ptr<SkeletonDetector>> MakeGroundTruthDetector(
    const GroundTruthDetectorOptions& options) {
  if (options.file.empty()) {
    return InvalidArgumentError("the ground_truth detector needs ground_truth_file");
  }
  if (!(options.noise_m >= 0.0 && options.noise_m <= 10.0)) {
    return InvalidArgumentError("ground_truth_noise_m must be in [0, 10], got " +
                                std::to_string(options.noise_m));
  }
  HM_ASSIGN_OR_RETURN(const nlohmann::json j, ReadJsonFile(options.file));
  const std::string file = options.file.string();
  const auto frames = j.find("frames");
  if (!j.is_object() || frames == j.end() || !frames->is_array()) {
    return Bad(file, "frames", "is missing or not an array (not a sim skeletons.json)");
  }
  std::map<int, std::vector<TruthPerson>> by_frame;
  for (size_t i = 0; i < frames->size(); ++i) {
    const nlohmann::json& f = (*frames)[i];
    const std::string where = file + ": frames[" + std::to_string(i) + "]";
    if (!f.is_object() || !f.contains("index") || !f["index"].is_number_integer()) {
      return Bad(where, "index", "is missing or not an integer");
    }
    if (!f.contains("people") || !f["people"].is_array()) {
      return Bad(where, "people", "is missing or not an array");
    }
    std::vector<TruthPerson>& people = by_frame[f["index"].get<int>()];
    for (size_t k = 0; k < f["people"].size(); ++k) {
      const nlohmann::json& p = f["people"][k];
      const std::string pw = where + ".people[" + std::to_string(k) + "]";
      TruthPerson t;
      if (!p.is_object() || !p.contains("id") || !p["id"].is_number_integer()) {
        return Bad(pw, "id", "is missing or not an integer");
      }
      t.id = p["id"].get<int>();
      const auto pts = p.find("coco17");
      const auto vis = p.find("coco17_visible");
      if (pts == p.end() || !pts->is_array() || pts->size() != coco17::kCount) {
        return Bad(pw, "coco17", "is not an array of 17 points");
      }
      if (vis == p.end() || !vis->is_array() || vis->size() != coco17::kCount) {
        return Bad(pw, "coco17_visible", "is not an array of 17 booleans");
      }
      for (int q = 0; q < coco17::kCount; ++q) {
        const nlohmann::json& e = (*pts)[q];
        if (!e.is_array() || e.size() != 3 || !e[0].is_number() || !e[1].is_number() ||
            !e[2].is_number()) {
          return Bad(pw, "coco17[" + std::to_string(q) + "]", "is not 3 numbers");
        }
        if (!(*vis)[q].is_boolean()) {
          return Bad(pw, "coco17_visible[" + std::to_string(q) + "]", "is not a boolean");
        }
        t.points.emplace_back(e[0].get<double>(), e[1].get<double>(), e[2].get<double>());
        t.visible.push_back((*vis)[q].get<bool>());
      }
      people.push_back(std::move(t));
    }
  }
  return std::unique_ptr<SkeletonDetector>(new GroundTruthDetector(options, std::move(by_frame)));
}

}  // namespace hybridmap::people
