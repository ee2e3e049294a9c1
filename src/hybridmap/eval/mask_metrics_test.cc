#include "hybridmap/eval/mask_metrics.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

TEST(MaskMetricsTest, HandComputedCases) {
  Mask truth(4, 1, 0), estimate(4, 1, 0);
  truth(0, 0) = truth(1, 0) = kMaskOn;                         // T = {0, 1}
  estimate(1, 0) = estimate(2, 0) = estimate(3, 0) = kMaskOn;  // E = {1, 2, 3}
  auto m = CompareMasks(estimate, truth);
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->iou, 1.0 / 4.0);
  EXPECT_DOUBLE_EQ(m->f1, 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(m->coverage, 1.0 / 2.0);
  EXPECT_DOUBLE_EQ(m->precision, 1.0 / 3.0);
  auto empty = CompareMasks(Mask(4, 1, 0), Mask(4, 1, 0));
  ASSERT_TRUE(empty.ok());
  EXPECT_DOUBLE_EQ(empty->iou, 1.0);
  EXPECT_DOUBLE_EQ(empty->coverage, 1.0);
  EXPECT_FALSE(CompareMasks(Mask(3, 1), truth).ok());
  MaskMetricsAccumulator acc;
  acc.Add(*m);
  acc.Add(*empty);
  EXPECT_EQ(acc.frames(), 2u);
  EXPECT_DOUBLE_EQ(acc.Mean().iou, (0.25 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(acc.Mean().coverage, 0.75);
  // Pooled: the pixels of both frames, I = 1, E = 3, T = 2 (the empty frame adds none).
  EXPECT_DOUBLE_EQ(acc.Pooled().iou, 1.0 / 4.0);
  EXPECT_DOUBLE_EQ(acc.Pooled().coverage, 1.0 / 2.0);
  // A sliver missed weighs a whole frame in the mean, its pixels in the pooled figures.
  Mask big(100, 1, kMaskOn), sliver(100, 1, 0);
  sliver(0, 0) = kMaskOn;
  MaskMetricsAccumulator two;
  two.Add(*CompareMasks(big, big));
  two.Add(*CompareMasks(Mask(100, 1, 0), sliver));
  EXPECT_DOUBLE_EQ(two.Mean().coverage, 0.5);
  EXPECT_DOUBLE_EQ(two.Pooled().coverage, 100.0 / 101.0);
  EXPECT_EQ(two.Pooled().truth_pixels, 101u);
}

}  // namespace
}  // namespace hybridmap

#include <filesystem>

#include "hybridmap/eval/mask_files.h"
#include "hybridmap/io/image_io.h"

namespace hybridmap {
namespace {

TEST(MaskFilesTest, FoldersAreComparedFrameByFrame) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("hybridmap_mask_files_test_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "truth");
  fs::create_directories(root / "estimate");
  Mask truth(4, 1, 0), estimate(4, 1, 0);
  truth(0, 0) = truth(1, 0) = kMaskOn;
  estimate(1, 0) = kMaskOn;
  ASSERT_TRUE(WriteMaskPng(root / "truth" / "frame-000000.mask.png", truth).ok());
  ASSERT_TRUE(WriteMaskPng(root / "truth" / "frame-000001.mask.png", truth).ok());
  ASSERT_TRUE(WriteMaskPng(root / "estimate" / "frame-000000.mask.png", estimate).ok());
  auto r = EvaluateMaskFolders((root / "truth").string(), (root / "estimate").string());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 2u);
  EXPECT_EQ(r->missing, 1u);
  EXPECT_DOUBLE_EQ(r->mean.coverage, 0.25);    // (0.5 + 0) / 2
  EXPECT_DOUBLE_EQ(r->pooled.coverage, 0.25);  // 1 of 4 pixels
  EXPECT_NE(ToJson(*r).find("\"coverage\""), std::string::npos);
  EXPECT_NE(ToJson(*r).find("\"pooled\""), std::string::npos);
  EXPECT_FALSE(
      EvaluateMaskFolders((root / "estimate" / "x").string(), (root / "truth").string()).ok());
  EXPECT_FALSE(EvaluateMaskFolders((root / "estimate").string() + "/..", "/nonexistent").ok());
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap
