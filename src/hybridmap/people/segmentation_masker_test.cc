// The segmentation people masker on the synthetic people of data/people-sim-frames, with their
// ground-truth COCO-17 skeletons: the masks hold the people's visible keypoints and about
// their true area (people.json's mask_pixels); and every masker type of the factory behaves
// alike. Coverage and IoU against full ground-truth masks are in tests/people_masks_test.cc.
// Label: model.
#include "hybridmap/people/segmentation_masker.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/core/config.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/model_testing.h"

namespace hybridmap::people {
namespace {

const std::filesystem::path kData =
    std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data/people-sim-frames";

TEST(SegmentationMaskerTest, MissingModelNamesTheFile) {
  for (const char* model : {"blazepose", "selfie"}) {
    SegmentationMaskerOptions options;
    options.model = model;
    options.model_dir = "/nonexistent-model-dir";
    auto masker = SegmentationMasker::Create(options);
    ASSERT_FALSE(masker.ok());
    if (HaveOnnxRuntime()) {
      EXPECT_EQ(masker.status().code(), StatusCode::kNotFound);
      EXPECT_NE(masker.status().message().find(std::string("/nonexistent-model-dir/") +
                                               (model == std::string("blazepose")
                                                    ? "blazepose-full.onnx"
                                                    : "selfie-segmentation.onnx")),
                std::string::npos)
          << masker.status().ToString();
    }
  }
  SegmentationMaskerOptions bad;
  bad.model = "mask_rcnn";
  auto masker = SegmentationMasker::Create(bad);
  ASSERT_FALSE(masker.ok());
  EXPECT_NE(masker.status().message().find("mask_rcnn"), std::string::npos);
}

struct Figures {
  double keypoint_hits = 0;  // share of visible keypoints on the mask
  double area_ratio = 0;     // mask pixels / true people pixels, summed over the frames
};

// With `skeletons` false the masker gets none (for the whole-frame segmentation).
Figures Measure(const SegmentationMaskerOptions& options, bool skeletons_given = true) {
  std::ifstream in(kData / "people.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& c = j["camera"];
  auto masker = SegmentationMasker::Create(options);
  EXPECT_TRUE(masker.ok()) << masker.status().ToString();
  if (!masker.ok()) return {};
  size_t visible = 0, hits = 0, mask_pixels = 0, true_pixels = 0;
  for (const auto& f : j["frames"]) {
    Frame frame;
    frame.color_camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
    auto color = ReadColorImage(kData / f["image"].get<std::string>());
    EXPECT_TRUE(color.ok()) << color.status().ToString();
    if (!color.ok()) return {};
    frame.color = std::move(*color);
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) m(r, k) = f["world_from_camera"][r][k];
    }
    frame.world_from_camera = *Rigid3d::FromMatrix(m);
    std::vector<Skeleton> skeletons;
    for (const auto& p : f["people"]) {
      Skeleton s;
      for (const auto& q : p["coco17"]) s.points_world.emplace_back(q[0], q[1], q[2]);
      s.scores.assign(s.points_world.size(), 1.0f);
      if (skeletons_given) skeletons.push_back(std::move(s));
      true_pixels += p["mask_pixels"].get<size_t>();
    }
    auto mask = (*masker)->MakeMask(frame, skeletons);
    EXPECT_TRUE(mask.ok()) << mask.status().ToString();
    if (!mask.ok()) return {};
    for (size_t i = 0; i < mask->size(); ++i) mask_pixels += mask->data()[i] != 0;
    for (const auto& p : f["people"]) {
      for (int k = 0; k < 17; ++k) {
        if (!p["coco17_visible"][k].get<bool>()) continue;
        ++visible;
        const int x = static_cast<int>(std::lround(p["coco17_px"][k][0].get<double>()));
        const int y = static_cast<int>(std::lround(p["coco17_px"][k][1].get<double>()));
        hits += mask->Contains(x, y) && (*mask)(x, y) != 0;
      }
    }
  }
  Figures out;
  out.keypoint_hits = static_cast<double>(hits) / std::max<size_t>(visible, 1);
  out.area_ratio = static_cast<double>(mask_pixels) / std::max<size_t>(true_pixels, 1);
  std::printf(
      "segmentation %s%s%s on %zu frames: %.3f of %zu visible keypoints on the mask, "
      "mask area %.3f x the true area\n",
      options.model.c_str(), options.full_frame ? " + whole frame" : "",
      skeletons_given ? "" : " (no skeletons)", j["frames"].size(), out.keypoint_hits, visible,
      out.area_ratio);
  return out;
}

TEST(SegmentationMaskerTest, BlazePoseSegmentsTheSyntheticPeople) {
  if (const std::string why = testing::MissingModel(DefaultModelDir() / "blazepose-full.onnx");
      !why.empty()) {
    GTEST_SKIP() << why;
  }
  SegmentationMaskerOptions options;
  options.model = "blazepose";
  const Figures f = Measure(options);
  EXPECT_GT(f.keypoint_hits, 0.9);
  EXPECT_GT(f.area_ratio, 0.8);
  EXPECT_LT(f.area_ratio, 1.3);
}

TEST(SegmentationMaskerTest, SelfieSegmentsTheSyntheticPeople) {
  if (const std::string why = testing::MissingModel(DefaultModelDir() / "selfie-segmentation.onnx");
      !why.empty()) {
    GTEST_SKIP() << why;
  }
  SegmentationMaskerOptions options;
  options.model = "selfie";
  const Figures f = Measure(options);
  EXPECT_GT(f.keypoint_hits, 0.85);
  EXPECT_GT(f.area_ratio, 0.7);
  EXPECT_LT(f.area_ratio, 1.4);
  // The whole frame alone, without skeletons, finds most of the people too.
  options.full_frame = true;
  const Figures whole = Measure(options, /*skeletons_given=*/false);
  EXPECT_GT(whole.keypoint_hits, 0.7);
  EXPECT_GT(whole.area_ratio, 0.5);
  EXPECT_LT(whole.area_ratio, 1.4);
}

// Every masker type the factory makes behaves alike: a 0/255 mask of the camera's size, nothing
// without people (the whole-frame segmentation aside), people masked, a clear error for a
// skeleton that does not match its keypoint set.
TEST(PeopleMaskerConformanceTest, EveryTypeBehavesAlike) {
  if (const std::string why = testing::MissingModel(DefaultModelDir() / "blazepose-full.onnx");
      !why.empty()) {
    GTEST_SKIP() << why;
  }
  std::ifstream in(kData / "people.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& c = j["camera"];
  const auto& f = j["frames"][4];  // frame-000016: three people in view
  Frame frame;
  frame.color_camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
  auto color = ReadColorImage(kData / f["image"].get<std::string>());
  ASSERT_TRUE(color.ok());
  frame.color = std::move(*color);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int k = 0; k < 4; ++k) m(r, k) = f["world_from_camera"][r][k];
  }
  frame.world_from_camera = *Rigid3d::FromMatrix(m);
  std::vector<Skeleton> people;
  for (const auto& p : f["people"]) {
    Skeleton s;
    for (const auto& q : p["coco17"]) s.points_world.emplace_back(q[0], q[1], q[2]);
    for (const auto& v : p["coco17_visible"]) s.scores.push_back(v.get<bool>() ? 1.0f : 0.0f);
    people.push_back(std::move(s));
  }
  Skeleton broken = people[0];
  broken.points_world.pop_back();
  const std::vector<std::vector<std::string>> types{
      {"type=bounding_volumes"},
      {"type=segmentation"},
      {"type=segmentation", "segmentation.model=selfie"},
      {"type=segmentation", "segmentation.model=blazepose+selfie", "dilation_px=2"},
      {"type=segmentation", "segmentation.model=selfie", "segmentation.full_frame=true"},
      {"type=union"},
      {"type=union", "union_fallback_share=0.2"},
      {"type=union", "union_fallback_share=0.2", "union_fallback_pieces=people"},
      {"type=body_silhouettes"},
      {"type=union", "union_of=segmentation,body_silhouettes", "union_fallback_share=0.5"}};
  for (const auto& overrides : types) {
    PeopleMaskerOptions options;
    std::string name;
    for (const std::string& o : overrides) {
      ASSERT_TRUE(config::ApplyOverride(o, &options).ok()) << o;
      name += o + " ";
    }
    auto masker = MakePeopleMasker(options);
    ASSERT_TRUE(masker.ok()) << name << masker.status().ToString();
    auto full = (*masker)->MakeMask(frame, people);
    auto none = (*masker)->MakeMask(frame, {});
    ASSERT_TRUE(full.ok() && none.ok()) << name;
    EXPECT_EQ(full->width(), 640);
    EXPECT_EQ(full->height(), 480);
    size_t on = 0, on_without = 0;
    for (size_t i = 0; i < full->size(); ++i) {
      ASSERT_TRUE(full->data()[i] == 0 || full->data()[i] == kMaskOn) << name;
      on += full->data()[i] != 0;
      on_without += none->data()[i] != 0;
    }
    EXPECT_GT(on, 20000u) << name;  // the three people hold about 60000 pixels
    EXPECT_LT(on, 200000u) << name;
    if (!options.segmentation.full_frame) {
      EXPECT_EQ(on_without, 0u) << name;
    }
    auto bad = (*masker)->MakeMask(frame, {broken});
    EXPECT_FALSE(bad.ok()) << name;
    if (!bad.ok()) {
      EXPECT_NE(bad.status().message().find("keypoints"), std::string::npos) << name;
    }
  }
}

}  // namespace
}  // namespace hybridmap::people
