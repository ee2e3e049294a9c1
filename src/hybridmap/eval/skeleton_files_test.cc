#include "hybridmap/eval/skeleton_files.h"

#include <gtest/gtest.h>

#include <fstream>

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path path = fs::path(::testing::TempDir()) / name;
  std::ofstream(path) << text;
  return path;
}

TEST(ReadDetectionsJsonl, ReadsRunOutput) {
  const fs::path path = Write(
      "dets.jsonl",
      R"({"frame": 3, "timestamp_s": 0.5, "people": [{"track_id": 2, "keypoint_set": "coco17", )"
      R"("keypoints": [[1, 2, 3, 0.9], [4, 5, 6, 0.1]]}]})"
      "\n\n"
      R"({"frame": 4, "timestamp_s": 0.6, "people": []})"
      "\n");
  StatusOr<std::vector<FileSkeletonFrame>> frames = ReadDetectionsJsonl(path);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 2u);
  EXPECT_EQ((*frames)[0].frame, 3);
  EXPECT_DOUBLE_EQ((*frames)[0].timestamp_s, 0.5);
  ASSERT_EQ((*frames)[0].people.size(), 1u);
  const FilePerson& p = (*frames)[0].people[0];
  EXPECT_EQ(p.id, 2);
  const KeypointList& k = p.sets.at("coco17");
  ASSERT_EQ(k.points.size(), 2u);
  EXPECT_EQ(k.points[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_FLOAT_EQ(k.confidence[0], 0.9f);
  EXPECT_TRUE((*frames)[1].people.empty());
}

TEST(ReadDetectionsJsonl, ErrorsNameFileLineAndField) {
  const fs::path path = Write("bad.jsonl",
                              "{\"frame\": 0, \"people\": []}\n"
                              "{\"frame\": 1, \"people\": [{\"keypoint_set\": "
                              "\"coco17\", \"keypoints\": [[1, 2]]}]}\n");
  StatusOr<std::vector<FileSkeletonFrame>> frames = ReadDetectionsJsonl(path);
  ASSERT_FALSE(frames.ok());
  const std::string why = frames.status().ToString();
  EXPECT_NE(why.find("bad.jsonl:2"), std::string::npos) << why;
  EXPECT_NE(why.find("keypoints[0]"), std::string::npos) << why;

  const fs::path no_frame = Write("noframe.jsonl", "{\"people\": []}\n");
  const std::string why2 = ReadDetectionsJsonl(no_frame).status().ToString();
  EXPECT_NE(why2.find("noframe.jsonl:1"), std::string::npos) << why2;
  EXPECT_NE(why2.find("'frame'"), std::string::npos) << why2;

  const fs::path garbage = Write("garbage.jsonl", "{\"frame\": 0, \"people\": [}\n");
  EXPECT_FALSE(ReadDetectionsJsonl(garbage).ok());
  EXPECT_FALSE(ReadDetectionsJsonl(fs::path(::testing::TempDir()) / "absent.jsonl").ok());
}

TEST(ReadGroundTruthSkeletons, ReadsSimulatorTruth) {
  const fs::path path = Write("truth.json", R"({"frames": [{"index": 0, "timestamp_s": 0.0,
      "people": [{"id": 1, "mask_pixels": 10, "coco17": [[0, 0, 1], [0, 0, 2]],
                  "coco17_visible": [true, false]}]}]})");
  StatusOr<std::vector<FileSkeletonFrame>> frames = ReadGroundTruthSkeletons(path);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const KeypointList& k = (*frames)[0].people[0].sets.at("coco17");
  EXPECT_EQ(k.points[1], Eigen::Vector3d(0, 0, 2));
  EXPECT_FLOAT_EQ(k.confidence[0], 1.0f);
  EXPECT_FLOAT_EQ(k.confidence[1], 0.0f);
  EXPECT_EQ((*frames)[0].people[0].id, 1);
}

TEST(ReadGroundTruthSkeletons, ErrorsNameTheField) {
  const fs::path path = Write("truth_bad.json", R"({"frames": [{"index": 0, "people": [
      {"id": 0, "coco17": [[0, 0, 1]], "coco17_visible": [true, true]}]}]})");
  const std::string why = ReadGroundTruthSkeletons(path).status().ToString();
  EXPECT_NE(why.find("truth_bad.json: frames[0].people[0]"), std::string::npos) << why;
  EXPECT_NE(why.find("coco17_visible"), std::string::npos) << why;
  const fs::path empty = Write("truth_empty.json", R"({"frames": []})");
  EXPECT_FALSE(ReadGroundTruthSkeletons(empty).ok());
  const fs::path no_frames = Write("truth_none.json", R"({"x": 1})");
  EXPECT_NE(ReadGroundTruthSkeletons(no_frames).status().ToString().find("'frames'"),
            std::string::npos);
}

}  // namespace
}  // namespace hybridmap
