// Recall of the skeleton detector's people in 2D on a short synthetic sequence against the
// simulator's ground truth: `movenet_blazepose` with MoveNet's people only and with the
// BlazePose person detector's proposals too, and which people are missed (size, cut by the
// image border, occluded). Label: model.
//
// A true person is in view with at least 5 visible COCO-17 keypoints (as eval-skeletons); a
// detection matches the person whose visible keypoints it puts nearest (median distance under
// a quarter of the person's size, the larger side of the visible keypoints' box), best pairs
// first; unmatched detections that lie on no person at all are false positives.
// HYBRIDMAP_RECALL_SEQUENCES=dir1:dir2 scores other `hybridmap sim` sequences instead, and
// HYBRIDMAP_RECALL_VERBOSE=1 prints every missed person (size, cut by the border, occluded),
// HYBRIDMAP_RECALL_ZOOM=N adds a run with N x N zoom windows, HYBRIDMAP_RECALL_MIN_SCORE the
// person detector's threshold, HYBRIDMAP_RECALL_DETECTION="key=value ..." sets keys of
// people::SkeletonDetectorOptions (e.g. movenet.input_fill=0.8). The people scored are the
// ones the detector publishes (not MoveNet's mask-only ones).

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hybridmap/core/config.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

constexpr int kMinVisible = 5;

struct TruthPerson {
  std::vector<Eigen::Vector2d> px;
  std::vector<bool> visible;
  int num_visible = 0, in_image = 0;
  double size_px = 0;
  bool cut = false;  // a keypoint in front of the camera but outside the image
  int mask_pixels = 0;
};

struct Counts {
  int truth = 0, found = 0, detections = 0, false_positives = 0;
  // Every person view of 50 mask pixels or more (what Table III's masks score), found when a
  // detection puts most of its confident keypoints in the image on that person's pixels.
  int mask_views = 0, mask_found = 0;
  // Missed and found people by kind: size (< 150, 150-300, >= 300 px), cut by the border,
  // occluded (3+ keypoints in the image but hidden).
  std::map<std::string, std::pair<int, int>> by_kind;  // kind -> (found, total)
};

std::vector<TruthPerson> ReadPeople(const nlohmann::json& frame, int width, int height) {
  std::vector<TruthPerson> out;
  for (const auto& p : frame["people"]) {
    TruthPerson t;
    Eigen::AlignedBox2d box;
    for (int k = 0; k < people::coco17::kCount; ++k) {
      const Eigen::Vector2d px(p["coco17_px"][k][0], p["coco17_px"][k][1]);
      t.px.push_back(px);
      const bool visible = p["coco17_visible"][k].get<bool>();
      t.visible.push_back(visible);
      const bool inside = px.x() >= 0 && px.y() >= 0 && px.x() < width && px.y() < height;
      t.in_image += inside;
      t.cut = t.cut || !inside;
      if (visible) {
        ++t.num_visible;
        box.extend(px);
      }
    }
    t.mask_pixels = p["mask_pixels"].get<int>();
    t.size_px = t.num_visible > 0 ? std::max(box.sizes().maxCoeff(), 20.0) : 20.0;
    out.push_back(std::move(t));
  }
  return out;
}

double MedianError(const people::Skeleton2d& d, const TruthPerson& t) {
  if (t.num_visible == 0) return 1e9;
  std::vector<double> e;
  for (int k = 0; k < people::coco17::kCount; ++k) {
    if (t.visible[k]) e.push_back((d.points_px[k] - t.px[k]).norm());
  }
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2] / t.size_px;
}

void Score(const std::vector<people::DetectedPerson>& found, const std::vector<TruthPerson>& truth,
           const Image<std::uint8_t>& instances, int frame, bool verbose, Counts* c) {
  // Instance views: each detection goes to the person under most of its confident keypoints.
  std::vector<bool> covered(truth.size(), false);
  for (const people::DetectedPerson& d : found) {
    std::vector<int> hits(truth.size() + 1, 0);
    int inside = 0;
    for (size_t k = 0; k < d.image.points_px.size(); ++k) {
      const int x = static_cast<int>(std::lround(d.image.points_px[k].x()));
      const int y = static_cast<int>(std::lround(d.image.points_px[k].y()));
      if (d.image.scores[k] < 0.3f || !instances.Contains(x, y)) continue;
      ++inside;
      const int id = instances(x, y);
      if (id >= 1 && id <= static_cast<int>(truth.size())) ++hits[id];
    }
    const int best =
        static_cast<int>(std::max_element(hits.begin() + 1, hits.end()) - hits.begin());
    if (best >= 1 && best <= static_cast<int>(truth.size()) && 2 * hits[best] > inside) {
      covered[best - 1] = true;
    }
  }
  for (size_t t = 0; t < truth.size(); ++t) {
    if (truth[t].mask_pixels < 50) continue;
    ++c->mask_views;
    c->mask_found += covered[t];
  }
  struct Pair {
    double error;
    size_t d, t;
  };
  std::vector<Pair> pairs;
  for (size_t d = 0; d < found.size(); ++d) {
    for (size_t t = 0; t < truth.size(); ++t) {
      const double e = MedianError(found[d].image, truth[t]);
      if (e < 0.25) pairs.push_back({e, d, t});
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair& a, const Pair& b) { return a.error < b.error; });
  std::vector<bool> d_used(found.size()), t_used(truth.size());
  for (const Pair& p : pairs) {
    if (d_used[p.d] || t_used[p.t]) continue;
    d_used[p.d] = t_used[p.t] = true;
  }
  for (size_t t = 0; t < truth.size(); ++t) {
    const TruthPerson& p = truth[t];
    if (p.num_visible < kMinVisible) continue;
    ++c->truth;
    c->found += t_used[t];
    const bool occluded = p.in_image - p.num_visible >= 3;
    const char* size = p.size_px < 150   ? "size < 150 px"
                       : p.size_px < 300 ? "size 150-300 px"
                                         : "size >= 300 px";
    for (const char* kind : {size, p.cut ? "cut by the border" : "whole in the image",
                             occluded ? "occluded (3+ hidden in the image)" : "not occluded"}) {
      c->by_kind[kind].first += t_used[t];
      ++c->by_kind[kind].second;
    }
    if (verbose && !t_used[t]) {
      std::printf("  missed: frame %d, %d visible, %d in the image, size %.0f px%s%s\n", frame,
                  p.num_visible, p.in_image, p.size_px, p.cut ? ", cut" : "",
                  occluded ? ", occluded" : "");
    }
  }
  c->detections += static_cast<int>(found.size());
  for (size_t d = 0; d < found.size(); ++d) {
    if (d_used[d]) continue;
    // On anyone at all (a person with few visible keypoints, matched loosely)?
    bool on_someone = false;
    for (const TruthPerson& t : truth)
      on_someone = on_someone || MedianError(found[d].image, t) < 0.5;
    c->false_positives += !on_someone;
  }
}

class PeopleRecallTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const fs::path models = people::DefaultModelDir();
    for (const char* name : {"movenet-multipose-192x256.onnx", "blazepose-full-landmarks.onnx",
                             "blazepose-detector.onnx"}) {
      if (!people::HaveOnnxRuntime() || !fs::exists(models / name)) {
        GTEST_SKIP() << "missing " << (models / name).string()
                     << " (run tools/models/setup_models.sh)";
      }
    }
    if (const char* env = std::getenv("HYBRIDMAP_RECALL_SEQUENCES"); env != nullptr && *env) {
      std::stringstream list(env);
      for (std::string dir; std::getline(list, dir, ':');) sequences_.push_back(dir);
      return;
    }
    root_ = fs::temp_directory_path() / ("hybridmap_people_recall_" + std::to_string(getpid()));
    fs::remove_all(root_);
    sim::SimOptions sim;
    // A large room (12 m x 12 m) with 5 people: far, small people as well as close ones.
    sim.seed = 5;
    sim.frames = 10;
    sim.fps = 2;
    sim.people = 5;
    sim.trajectory = "orbit";
    sim.room.width_m = 12;
    sim.room.depth_m = 12;
    sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
    sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
    ASSERT_TRUE(sim::WriteSimSequence(sim, root_ / "seq").ok());
    sequences_.push_back(root_ / "seq");
  }
  void TearDown() override {
    if (!root_.empty()) fs::remove_all(root_);
  }

  Counts Run(const std::string& proposals, int zoom_tiles = 0) {
    people::SkeletonDetectorOptions options;
    options.type = "movenet_blazepose";
    options.threads = 2;
    options.proposals = proposals;
    options.blazepose_detector.zoom_tiles = zoom_tiles;
    if (const char* env = std::getenv("HYBRIDMAP_RECALL_DETECTION")) {
      std::istringstream in(env);
      for (std::string o; in >> o;) {
        const Status st = config::ApplyOverride(o, &options);
        EXPECT_TRUE(st.ok()) << st.ToString();
      }
    }
    // The people the detector publishes: not MoveNet's low-scoring mask-only ones.
    options.mask_min_person_score = options.movenet.min_person_score;
    if (const char* v = std::getenv("HYBRIDMAP_RECALL_MIN_SCORE")) {
      options.blazepose_detector.min_score = std::atof(v);
    }
    auto detector = people::MakeSkeletonDetector(options);
    EXPECT_TRUE(detector.ok()) << detector.status().ToString();
    Counts c;
    if (!detector.ok()) return c;
    const bool verbose = std::getenv("HYBRIDMAP_RECALL_VERBOSE") != nullptr;
    for (const fs::path& dir : sequences_) {
      auto source = OpenSequence(dir);
      EXPECT_TRUE(source.ok()) << source.status().ToString();
      if (!source.ok()) return c;
      std::ifstream in(dir / "skeletons.json");
      const nlohmann::json truth = nlohmann::json::parse(in);
      for (int i = 0; i < (*source)->size(); ++i) {
        auto frame = (*source)->Read(i);
        EXPECT_TRUE(frame.ok()) << frame.status().ToString();
        if (!frame.ok()) return c;
        people::DetectorFrame input;
        input.color = &frame->color;
        input.camera = frame->color_camera;
        input.world_from_camera = frame->world_from_camera;
        input.floor_known = true;
        if (frame->depth.has_value()) input.depth = &*frame->depth;
        auto found = (*detector)->Detect(input);
        EXPECT_TRUE(found.ok()) << found.status().ToString();
        if (!found.ok()) return c;
        char name[64];
        std::snprintf(name, sizeof(name), "frame-%06d.instances.png", i);
        auto instances = ReadMaskPng(dir / name);
        EXPECT_TRUE(instances.ok()) << instances.status().ToString();
        if (!instances.ok()) return c;
        Score(*found, ReadPeople(truth["frames"][i], frame->color.width(), frame->color.height()),
              *instances, i, verbose, &c);
      }
    }
    std::printf(
        "proposals %s%s: %d people in view, found %d (recall %.2f), %d detections, %d "
        "false (precision %.2f)\n",
        proposals.c_str(), zoom_tiles > 0 ? (" + zoom " + std::to_string(zoom_tiles)).c_str() : "",
        c.truth, c.found, double(c.found) / std::max(c.truth, 1), c.detections, c.false_positives,
        double(c.detections - c.false_positives) / std::max(c.detections, 1));
    std::printf("  person views of 50+ mask pixels: %d, found %d (%.2f)\n", c.mask_views,
                c.mask_found, double(c.mask_found) / std::max(c.mask_views, 1));
    for (const auto& [kind, n] : c.by_kind) {
      std::printf("  %s: found %d of %d\n", kind.c_str(), n.first, n.second);
    }
    return c;
  }

  fs::path root_;
  std::vector<fs::path> sequences_;
};

TEST_F(PeopleRecallTest, DetectorProposals) {
  const Counts before = Run("movenet");
  const Counts after = Run("movenet+blazepose_detector");
  if (const char* tiles = std::getenv("HYBRIDMAP_RECALL_ZOOM"); tiles != nullptr) {
    Run("movenet+blazepose_detector", std::atoi(tiles));
  }
  ASSERT_GT(before.truth, 20);
  auto recall = [](const Counts& c) { return double(c.found) / std::max(c.truth, 1); };
  auto precision = [](const Counts& c) {
    return double(c.detections - c.false_positives) / std::max(c.detections, 1);
  };
  RecordProperty("recall_movenet", std::to_string(recall(before)));
  RecordProperty("recall_with_proposals", std::to_string(recall(after)));
  // The proposals only add people: MoveNet's stay, so recall never falls, and BlazePose's
  // presence flag and the repeat test keep false and duplicate people out. (They do not raise
  // recall on these sequences: the people MoveNet misses are close and cut by the image border,
  // where the person detector, which needs the face and the hips, misses them too; see
  // docs/evaluation/skeletons.md.)
  EXPECT_GE(recall(after), recall(before));
  EXPECT_GE(after.mask_found, before.mask_found);
  EXPECT_GE(after.detections, before.detections);
  EXPECT_GE(precision(after), precision(before) - 0.05);
  if (!root_.empty()) {  // the test's own sequence
    // Measured: 20 of 26 people in view found (0.77), 21 detections, none false. The sequence
    // is fixed; the bounds allow one person more missed (0.73) and one false detection (0.95)
    // for the models' arithmetic on another CPU, not more.
    EXPECT_GE(recall(before), 0.72);
    EXPECT_GE(recall(after), 0.72);
    EXPECT_GE(precision(before), 0.95);
    EXPECT_GE(precision(after), 0.95);
  }
}

}  // namespace
}  // namespace hybridmap
