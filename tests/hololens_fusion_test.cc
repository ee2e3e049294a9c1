// Real data: the embedded HoloLens subset, fused from its even and from its odd frames; the two
// meshes must agree (accuracy and completeness under 2 cm), which checks poses, intrinsics,
// depth scale, integration and meshing together.

#include <gtest/gtest.h>

#include "hybridmap/eval/reconstruction.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/mapping/tsdf.h"

namespace hybridmap {
namespace {

TriangleMesh Fuse(const FrameSource& source, int parity, double voxel_size_m) {
  TsdfOptions options;
  options.voxel_size_m = voxel_size_m;
  ThreadPool pool(2);
  TsdfVolume tsdf(options, &pool);
  for (int i = parity; i < source.size(); i += 2) {
    StatusOr<Frame> frame = source.Read(i);
    EXPECT_TRUE(frame.ok()) << frame.status().ToString();
    if (!frame.ok() || !frame->depth) continue;
    MapInput in;
    in.depth = &*frame->depth;
    in.depth_camera = frame->depth_camera;
    in.color = &frame->color;
    in.color_camera = frame->color_camera;
    in.world_from_camera = frame->world_from_camera;
    EXPECT_TRUE(tsdf.Integrate(in).ok());
  }
  return tsdf.ExtractMesh();
}

TEST(HololensFusionTest, EvenAndOddFramesGiveTheSameSurface) {
  auto source = OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ASSERT_GE((*source)->size(), 40);
  const TriangleMesh even = Fuse(**source, 0, 0.02);
  const TriangleMesh odd = Fuse(**source, 1, 0.02);
  ASSERT_GT(even.vertices.size(), 10000u);
  ReconstructionEvalOptions options;
  auto eval = EvaluateReconstruction(even.ToPointCloud(), odd.ToPointCloud(), options);
  ASSERT_TRUE(eval.ok()) << eval.status().ToString();
  RecordProperty("accuracy_m", std::to_string(eval->accuracy.mean_m));
  RecordProperty("completeness_m", std::to_string(eval->completeness.mean_m));
  std::printf("even vs odd: %s\n", ToJson(*eval).c_str());
  EXPECT_LT(eval->accuracy.mean_m, 0.02);
  EXPECT_LT(eval->completeness.mean_m, 0.02);
  EXPECT_GT(eval->f_score, 0.9);
}

}  // namespace
}  // namespace hybridmap
