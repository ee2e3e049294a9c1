// MoveNet MultiPose on the synthetic people of data/people-sim-frames (rendered by hybridmap
// sim, with ground truth): recall and precision of people, 2D keypoint error, and the world
// placement on the floor. Label: model.
#include "hybridmap/people/movenet.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/io/image_io.h"
#include "hybridmap/people/model_testing.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::people {
namespace {

const std::filesystem::path kData =
    std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data/people-sim-frames";

// A ground-truth person counts when at least this many COCO keypoints are visible; people with
// fewer are "ignored": detecting them is neither a hit nor a false positive.
constexpr int kMinVisible = 10;

struct TruthPerson {
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> px;
  std::vector<bool> visible;
  int num_visible = 0;
  double scale_px = 0;  // the larger side of the visible keypoints' box
};

struct TruthFrame {
  std::filesystem::path image;
  std::filesystem::path depth;
  Rigid3d world_from_camera;
  std::vector<TruthPerson> people;
};

struct Truth {
  PinholeCamera camera;
  std::vector<TruthFrame> frames;
};

Truth ReadTruth() {
  std::ifstream in(kData / "people.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  Truth t;
  const auto& c = j["camera"];
  t.camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
  for (const auto& f : j["frames"]) {
    TruthFrame frame;
    frame.image = kData / f["image"].get<std::string>();
    frame.depth = kData / f["depth"].get<std::string>();
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) m(r, k) = f["world_from_camera"][r][k];
    }
    frame.world_from_camera = *Rigid3d::FromMatrix(m);
    for (const auto& p : f["people"]) {
      TruthPerson person;
      Eigen::AlignedBox2d box;
      for (int k = 0; k < coco17::kCount; ++k) {
        person.world.emplace_back(p["coco17"][k][0], p["coco17"][k][1], p["coco17"][k][2]);
        person.px.emplace_back(p["coco17_px"][k][0], p["coco17_px"][k][1]);
        person.visible.push_back(p["coco17_visible"][k].get<bool>());
        if (person.visible.back()) {
          ++person.num_visible;
          box.extend(person.px.back());
        }
      }
      if (person.num_visible == 0) continue;
      person.scale_px = box.sizes().maxCoeff();
      frame.people.push_back(std::move(person));
    }
    t.frames.push_back(std::move(frame));
  }
  return t;
}

// Median distance (px) over the truth's visible keypoints, relative to the truth's scale.
double MedianError(const Skeleton2d& d, const TruthPerson& t, std::vector<double>* errors) {
  std::vector<double> e;
  for (int k = 0; k < coco17::kCount; ++k) {
    if (t.visible[k]) e.push_back((d.points_px[k] - t.px[k]).norm());
  }
  if (errors != nullptr) *errors = e;
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2] / std::max(t.scale_px, 1.0);
}

struct Scores {
  int truth = 0, found = 0, detections = 0, false_positives = 0;
  std::vector<double> errors_px;        // per visible keypoint of a found person
  std::vector<double> errors_world;     // per keypoint of a found and placed person (m)
  int pck_hits = 0;                     // keypoints within 10 % of the person's scale
  int placed = 0;                       // found people with a world skeleton
  int blazepose = 0;                    // ... of which BlazePose-33
  std::vector<double> reprojection_px;  // world keypoints projected, against the truth
  int mask_only = 0;                    // people for masks only (not scored)
};

// Greedy matching, best pairs first; a pair matches when the median keypoint error is under
// 20 % of the person's scale.
void Score(const std::vector<DetectedPerson>& detections, const TruthFrame& frame,
           const PinholeCamera& camera, Scores* s) {
  struct Pair {
    double error;
    size_t d, t;
  };
  std::vector<Pair> pairs;
  for (size_t d = 0; d < detections.size(); ++d) {
    for (size_t t = 0; t < frame.people.size(); ++t) {
      const double e = MedianError(detections[d].image, frame.people[t], nullptr);
      if (e < 0.2) pairs.push_back({e, d, t});
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair& a, const Pair& b) { return a.error < b.error; });
  std::vector<bool> d_used(detections.size()), t_used(frame.people.size());
  for (const Pair& p : pairs) {
    if (d_used[p.d] || t_used[p.t]) continue;
    d_used[p.d] = t_used[p.t] = true;
    const TruthPerson& truth = frame.people[p.t];
    if (truth.num_visible < kMinVisible) continue;  // an ignored person
    ++s->found;
    std::vector<double> e;
    MedianError(detections[p.d].image, truth, &e);
    for (double v : e) {
      s->errors_px.push_back(v);
      s->pck_hits += v < 0.1 * truth.scale_px;
    }
    if (const auto& world = detections[p.d].world) {
      const bool blaze = world->keypoint_set == KeypointSetId::kBlazePose33;
      for (int k = 0; k < coco17::kCount; ++k) {
        const int j = blaze ? BlazePose33FromCoco17()[k] : k;
        s->errors_world.push_back((world->points_world[j] - truth.world[k]).norm());
        if (truth.visible[k]) {
          const Eigen::Vector3d p_camera =
              frame.world_from_camera.Inverse() * world->points_world[j];
          if (p_camera.z() > 0.0) {
            s->reprojection_px.push_back((camera.Project(p_camera) - truth.px[k]).norm());
          }
        }
      }
      ++s->placed;
      s->blazepose += blaze;
    }
  }
  for (const TruthPerson& t : frame.people) s->truth += t.num_visible >= kMinVisible;
  s->detections += static_cast<int>(detections.size());
  for (size_t d = 0; d < detections.size(); ++d) s->false_positives += !d_used[d];
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

double Mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / v.size();
}

Scores RunOnFrames(const std::string& type, bool floor_known = true, bool use_depth = false) {
  SkeletonDetectorOptions options;
  options.type = type;
  options.threads = 2;
  auto detector = MakeSkeletonDetector(options);
  EXPECT_TRUE(detector.ok()) << detector.status().ToString();
  Scores s;
  if (!detector.ok()) return s;
  const Truth truth = ReadTruth();
  EXPECT_EQ(truth.frames.size(), 10u);
  for (const TruthFrame& frame : truth.frames) {
    auto image = ReadColorImage(frame.image);
    EXPECT_TRUE(image.ok()) << image.status().ToString();
    if (!image.ok()) return s;
    DetectorFrame input;
    input.color = &*image;
    input.camera = truth.camera;
    input.world_from_camera = frame.world_from_camera;
    input.floor_known = floor_known;
    DepthImage depth;
    if (use_depth) {
      auto read = ReadDepthPng(frame.depth);
      EXPECT_TRUE(read.ok()) << read.status().ToString();
      if (!read.ok()) return s;
      depth = std::move(read).value();
      input.depth = &depth;
    }
    auto people = (*detector)->Detect(input);
    EXPECT_TRUE(people.ok()) << people.status().ToString();
    if (!people.ok()) return s;
    EXPECT_LE(people->size(), 6u);
    bool mask_only_seen = false;
    for (const DetectedPerson& p : *people) {
      EXPECT_EQ(p.image.points_px.size(), 17u);
      // The people between the two thresholds are for masks only, and come last.
      EXPECT_EQ(p.mask_only, p.image.score < options.movenet.min_person_score);
      EXPECT_GE(p.image.score, options.mask_min_person_score);
      EXPECT_TRUE(p.mask_only || !mask_only_seen) << "a mask-only person before another";
      mask_only_seen |= p.mask_only;
      s.mask_only += p.mask_only;
      EXPECT_GT(p.image.box_px.Area(), 0.0);
    }
    std::erase_if(*people, [](const DetectedPerson& p) { return p.mask_only; });
    Score(*people, frame, truth.camera, &s);
  }
  const double recall = double(s.found) / s.truth;
  const double precision = double(s.detections - s.false_positives) / std::max(s.detections, 1);
  const double pck = double(s.pck_hits) / std::max<size_t>(s.errors_px.size(), 1);
  std::printf(
      "%s (MoveNet MultiPose 256x192) on %zu synthetic frames: %d people (>= %d keypoints "
      "visible), found %d (recall %.2f), %d detections, %d false (precision %.2f); 2D keypoint "
      "error median %.1f px, mean %.1f px, p90 %.1f px, PCK@0.1 %.2f; world (floor %s%s) "
      "placed %d of %d (%d BlazePose), COCO-17 keypoint error median %.2f m, mean %.2f m, "
      "reprojected median %.1f px; mask-only people: %d\n",
      type.c_str(), truth.frames.size(), s.truth, kMinVisible, s.found, recall, s.detections,
      s.false_positives, precision, Percentile(s.errors_px, 0.5), Mean(s.errors_px),
      Percentile(s.errors_px, 0.9), pck, floor_known ? "known" : "unknown",
      use_depth ? ", depth image" : "", s.placed, s.found, s.blazepose,
      Percentile(s.errors_world, 0.5), Mean(s.errors_world), Percentile(s.reprojection_px, 0.5),
      s.mask_only);
  return s;
}

TEST(MoveNetTest, FindsTheSyntheticPeople) {
  const std::filesystem::path model = DefaultModelDir() / "movenet-multipose-192x256.onnx";
  if (const std::string why = testing::MissingModel(model); !why.empty()) GTEST_SKIP() << why;
  const Scores s = RunOnFrames("movenet");
  const double recall = double(s.found) / s.truth;
  const double precision = double(s.detections - s.false_positives) / std::max(s.detections, 1);
  RecordProperty("recall", std::to_string(recall));
  RecordProperty("precision", std::to_string(precision));
  RecordProperty("median_keypoint_error_px", std::to_string(Percentile(s.errors_px, 0.5)));
  EXPECT_GE(recall, 0.75);
  EXPECT_GE(precision, 0.9);
  EXPECT_LE(Percentile(s.errors_px, 0.5), 14.0);
  EXPECT_GE(s.placed, s.found * 3 / 4);  // people without an ankle in view are not placed
  EXPECT_LE(Percentile(s.errors_world, 0.5), 0.4);
}

TEST(MoveNetTest, BlazePoseLiftsTheSyntheticPeople) {
  const std::filesystem::path dir = DefaultModelDir();
  for (const char* name : {"movenet-multipose-192x256.onnx", "blazepose-full-landmarks.onnx"}) {
    if (const std::string why = testing::MissingModel(dir / name); !why.empty()) {
      GTEST_SKIP() << why;
    }
  }
  const Scores s = RunOnFrames("movenet_blazepose");
  EXPECT_GE(double(s.found) / s.truth, 0.75);
  EXPECT_GE(s.placed, s.found * 3 / 4);  // people without an ankle in view are not placed
  EXPECT_LE(Percentile(s.errors_world, 0.5), 0.3);
  EXPECT_GE(s.blazepose, s.found * 3 / 4);
}

TEST(MoveNetTest, BlazePoseWithoutTheFloor) {
  const std::filesystem::path dir = DefaultModelDir();
  for (const char* name : {"movenet-multipose-192x256.onnx", "blazepose-full-landmarks.onnx"}) {
    if (const std::string why = testing::MissingModel(dir / name); !why.empty()) {
      GTEST_SKIP() << why;
    }
  }
  // The least-squares translation alone: BlazePose's too-small bodies land too near.
  const Scores s = RunOnFrames("movenet_blazepose", /*floor_known=*/false);
  EXPECT_EQ(s.placed, s.blazepose);  // without the floor only BlazePose places people
  // Measured 0.49 m on these 10 fixed frames (21 people placed): only the models' arithmetic on
  // another CPU moves it, by far less than the 0.04 m left here.
  EXPECT_LE(Percentile(s.errors_world, 0.5), 0.53);
}

TEST(MoveNetTest, PlacementWithTheDepthImage) {
  const std::filesystem::path dir = DefaultModelDir();
  for (const char* name : {"movenet-multipose-192x256.onnx", "blazepose-full-landmarks.onnx"}) {
    if (const std::string why = testing::MissingModel(dir / name); !why.empty()) {
      GTEST_SKIP() << why;
    }
  }
  const Scores s = RunOnFrames("movenet_blazepose", /*floor_known=*/false, /*use_depth=*/true);
  EXPECT_GE(s.placed, s.found * 3 / 4);
  EXPECT_LE(Percentile(s.errors_world, 0.5), 0.2);
  const Scores both = RunOnFrames("movenet_blazepose", /*floor_known=*/true, /*use_depth=*/true);
  EXPECT_LE(Percentile(both.errors_world, 0.5), 0.2);
  const Scores coco = RunOnFrames("movenet", /*floor_known=*/false, /*use_depth=*/true);
  EXPECT_LE(Percentile(coco.errors_world, 0.5), 0.3);
}

TEST(MoveNetTest, PortraitCropsFindTheSamePeople) {
  // A 300x480 portrait window of a landscape frame (letterboxed to 160x256 with side borders)
  // gives the same keypoints as the whole frame, shifted by the window's offset.
  const std::filesystem::path dir = DefaultModelDir();
  for (const char* name : {"movenet-multipose-192x256.onnx", "movenet-multipose-256x160.onnx"}) {
    if (const std::string why = testing::MissingModel(dir / name); !why.empty()) {
      GTEST_SKIP() << why;
    }
  }
  auto net = MoveNetMultiPose::Create(dir, {}, {});
  ASSERT_TRUE(net.ok()) << net.status().ToString();
  auto image = ReadColorImage(kData / "frame-000039.jpg");
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  auto whole = (*net)->Detect(*image);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  ASSERT_FALSE(whole->empty());
  const Skeleton2d& best = whole->front();
  const double cx = 0.5 * (best.box_px.min_x + best.box_px.max_x);
  const int x0 = std::clamp(static_cast<int>(cx) - 150, 0, image->width() - 300);
  ColorImage window(300, image->height());
  for (int y = 0; y < window.height(); ++y) {
    for (int x = 0; x < window.width(); ++x) window(x, y) = (*image)(x + x0, y);
  }
  auto part = (*net)->Detect(window);
  ASSERT_TRUE(part.ok()) << part.status().ToString();
  ASSERT_FALSE(part->empty());
  // The window's detection nearest to the whole frame's best person.
  double best_error = 1e9;
  for (const Skeleton2d& p : *part) {
    std::vector<double> e;
    for (int k = 0; k < coco17::kCount; ++k) {
      if (best.scores[k] > 0.5 && p.scores[k] > 0.5) {
        e.push_back((p.points_px[k] + Eigen::Vector2d(x0, 0) - best.points_px[k]).norm());
      }
    }
    if (e.size() < 5) continue;
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    best_error = std::min(best_error, e[e.size() / 2]);
  }
  EXPECT_LT(best_error, 12.0) << "median keypoint shift (px)";
}

TEST(MoveNetTest, NoPeopleInAnEmptyImage) {
  const std::filesystem::path dir = DefaultModelDir();
  if (const std::string why = testing::MissingModel(dir / "movenet-multipose-256x256.onnx");
      !why.empty()) {
    GTEST_SKIP() << why;
  }
  auto net = MoveNetMultiPose::Create(dir, {}, {});
  ASSERT_TRUE(net.ok()) << net.status().ToString();
  ColorImage grey(480, 480, Rgb8{128, 128, 128});
  auto people = (*net)->Detect(grey);
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  EXPECT_TRUE(people->empty()) << people->size() << " people, best " << (*people)[0].score;
  // A size that tools/models did not convert is a clear error naming the file.
  MoveNetOptions big;
  big.input_long_side_px = 320;
  auto missing = MoveNetMultiPose::Create(dir, big, {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("movenet-multipose-320x320.onnx"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::people
