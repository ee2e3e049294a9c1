#include "hybridmap/eval/keypoint_files_2d.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path path = fs::path(::testing::TempDir()) / (std::to_string(getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path;
}

json Keypoints(int labelled) {
  json k = json::array();
  for (int q = 0; q < 17; ++q) {
    k.push_back(10 + q);
    k.push_back(20 + q);
    k.push_back(q < labelled ? 2 : 0);
  }
  return k;
}

// Three images given out of natural order; image 10's file name sorts after image 9's.
json Coco() {
  return {{"images",
           {{{"id", 7}, {"file_name", "img10.jpg"}, {"width", 640}, {"height", 480}},
            {{"id", 3}, {"file_name", "img9.jpg"}, {"width", 640}, {"height", 480}},
            {{"id", 5}, {"file_name", "img11.jpg"}, {"width", 640}, {"height", 480}}}},
          {"annotations",
           {{{"id", 1},
             {"image_id", 7},
             {"category_id", 1},
             {"keypoints", Keypoints(17)},
             {"num_keypoints", 17},
             {"bbox", {5, 6, 40, 80}},
             {"area", 1234.5},
             {"iscrowd", 0}},
            {{"id", 2},
             {"image_id", 7},
             {"category_id", 1},
             {"keypoints", Keypoints(0)},
             {"num_keypoints", 0},
             {"bbox", {100, 100, 50, 50}},
             {"area", 900},
             {"iscrowd", 1}},
            {{"id", 3}, {"image_id", 3}, {"category_id", 2}, {"bbox", {0, 0, 1, 1}}},
            {{"id", 4},
             {"image_id", 3},
             {"category_id", 1},
             {"keypoints", Keypoints(4)},
             {"bbox", {1, 2, 3, 4}}}}},
          {"categories", {{{"id", 1}, {"name", "person"}}}}};
}

TEST(ReadCocoKeypoints, ReadsImagesInNaturalOrderAndTheirPeople) {
  const fs::path path = Write("coco.json", Coco().dump());
  StatusOr<std::vector<TruthImage2d>> images = ReadCocoKeypoints(path);
  ASSERT_TRUE(images.ok()) << images.status().ToString();
  ASSERT_EQ(images->size(), 3u);
  EXPECT_EQ((*images)[0].name, "img9.jpg");
  EXPECT_EQ((*images)[1].name, "img10.jpg");
  EXPECT_EQ((*images)[2].name, "img11.jpg");
  for (int i = 0; i < 3; ++i) EXPECT_EQ((*images)[static_cast<size_t>(i)].frame, i);
  EXPECT_EQ((*images)[1].image_id, 7);
  // img9: the category-2 annotation is skipped; the person's defaults: area = box area.
  ASSERT_EQ((*images)[0].people.size(), 1u);
  const TruthPerson2d& small = (*images)[0].people[0];
  EXPECT_DOUBLE_EQ(small.area_px2, 12.0);
  EXPECT_FALSE(small.crowd);
  EXPECT_EQ(std::count(small.labelled.begin(), small.labelled.end(), true), 4);
  ASSERT_EQ((*images)[1].people.size(), 2u);
  const TruthPerson2d& p = (*images)[1].people[0];
  EXPECT_EQ(p.id, 1);
  EXPECT_EQ(p.points_px[16], Eigen::Vector2d(26, 36));
  EXPECT_EQ(p.box_px, Eigen::Vector4d(5, 6, 40, 80));
  EXPECT_DOUBLE_EQ(p.area_px2, 1234.5);
  EXPECT_TRUE((*images)[1].people[1].crowd);
  EXPECT_TRUE((*images)[2].people.empty());
  // ReadTruth2d tells COCO's layout by its "annotations".
  StatusOr<std::vector<TruthImage2d>> either = ReadTruth2d(path);
  ASSERT_TRUE(either.ok());
  EXPECT_EQ((*either)[1].people.size(), 2u);
}

TEST(ReadCocoKeypoints, ErrorsNameTheFileAndField) {
  json short_keypoints = Coco();
  short_keypoints["annotations"][0]["keypoints"].erase(0);
  const std::string why =
      ReadCocoKeypoints(Write("coco_short.json", short_keypoints.dump())).status().ToString();
  EXPECT_NE(why.find("coco_short.json: annotations[0] (id 1): field 'keypoints' has 50 numbers"),
            std::string::npos)
      << why;

  json no_id = Coco();
  no_id["images"][1].erase("id");
  const std::string why2 =
      ReadCocoKeypoints(Write("coco_noid.json", no_id.dump())).status().ToString();
  EXPECT_NE(why2.find("coco_noid.json: images[1]: field 'id' is missing"), std::string::npos)
      << why2;

  json unknown = Coco();
  unknown["annotations"][3]["image_id"] = 99;
  const std::string why3 =
      ReadCocoKeypoints(Write("coco_unknown.json", unknown.dump())).status().ToString();
  EXPECT_NE(why3.find("annotations[3] (id 4): field 'image_id' 99 is not the id of an image"),
            std::string::npos)
      << why3;

  json no_image_id = Coco();
  no_image_id["annotations"][0].erase("image_id");
  const std::string why4 =
      ReadCocoKeypoints(Write("coco_noimage.json", no_image_id.dump())).status().ToString();
  EXPECT_NE(why4.find("annotations[0] (id 1): field 'image_id' is missing"), std::string::npos)
      << why4;

  json bad_value = Coco();
  bad_value["annotations"][0]["keypoints"][4] = "x";
  const std::string why5 =
      ReadCocoKeypoints(Write("coco_value.json", bad_value.dump())).status().ToString();
  EXPECT_NE(why5.find("field 'keypoints[4]' is not a finite number"), std::string::npos) << why5;

  json twice = Coco();
  twice["images"][2]["id"] = 7;
  EXPECT_NE(ReadCocoKeypoints(Write("coco_twice.json", twice.dump()))
                .status()
                .ToString()
                .find("the id 7 is given twice"),
            std::string::npos);
  json bad_box = Coco();
  bad_box["annotations"][0]["bbox"] = {1, 2, 3};
  EXPECT_NE(ReadCocoKeypoints(Write("coco_box.json", bad_box.dump()))
                .status()
                .ToString()
                .find("field 'bbox'"),
            std::string::npos);
  EXPECT_FALSE(ReadTruth2d(Write("neither.json", R"({"x": 1})")).ok());
}

TEST(ReadSimSkeletons2d, ReadsPixelsVisibilityBoxAndArea) {
  json px = json::array(), visible = json::array();
  for (int k = 0; k < 17; ++k) {
    px.push_back({100.0 + k, 50.0 + 10 * k});
    visible.push_back(k >= 2 && k != 16);  // box over keypoints 2..15
  }
  json person = {{"id", 4},
                 {"mask_pixels", 777},
                 {"coco17", json::array()},
                 {"coco17_px", px},
                 {"coco17_visible", visible}};
  json no_mask = person;
  no_mask.erase("mask_pixels");
  no_mask["id"] = 5;
  json unseen = person;
  unseen["id"] = 6;
  unseen["coco17_visible"] = std::vector<bool>(17, false);
  const json sim = {{"frames", {{{"index", 12}, {"people", {person, unseen, no_mask}}}}}};
  const fs::path path = Write("sim.json", sim.dump());
  StatusOr<std::vector<TruthImage2d>> images = ReadSimSkeletons2d(path);
  ASSERT_TRUE(images.ok()) << images.status().ToString();
  ASSERT_EQ(images->size(), 1u);
  EXPECT_EQ((*images)[0].frame, 12);
  ASSERT_EQ((*images)[0].people.size(), 2u);  // the person who is out of view is left out
  const TruthPerson2d& p = (*images)[0].people[0];
  EXPECT_EQ(p.id, 4);
  EXPECT_EQ(p.points_px[3], Eigen::Vector2d(103, 80));
  EXPECT_FALSE(p.labelled[0]);
  EXPECT_TRUE(p.labelled[2]);
  EXPECT_EQ(p.box_px, Eigen::Vector4d(102, 70, 13, 130));
  EXPECT_DOUBLE_EQ(p.area_px2, 777.0);
  EXPECT_DOUBLE_EQ((*images)[0].people[1].area_px2, 13.0 * 130.0);
  ASSERT_TRUE(ReadTruth2d(path).ok());

  json bad = sim;
  bad["frames"][0]["people"][2]["coco17_px"].erase(0);
  const std::string why = ReadSimSkeletons2d(Write("sim_bad.json", bad.dump())).status().ToString();
  EXPECT_NE(why.find("sim_bad.json: frames[0].people[2]: field 'coco17_px' has 16 points"),
            std::string::npos)
      << why;
}

TEST(ReadImageDetectionsJsonl, ReadsPeopleImagesAndUnplaced) {
  const json image = {{"keypoint_set", "coco17"},
                      {"keypoints", {{1, 2, 0.5}, {3, 4, 0.25}}},
                      {"box", {0, 0, 5, 5}},
                      {"score", 0.75}};
  const json line = {{"frame", 2},
                     {"people",
                      {{{"track_id", 1}, {"keypoint_set", "coco17"}, {"image", image}},
                       {{"track_id", 2}, {"keypoint_set", "coco17"}}}},  // not seen this frame
                     {"unplaced", {image}}};
  const fs::path path =
      Write("dets2d.jsonl",
            line.dump() + "\n\n" + json{{"frame", 3}, {"people", json::array()}}.dump() + "\n");
  StatusOr<std::vector<ImageDetectionFrame>> frames = ReadImageDetectionsJsonl(path);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 2u);
  EXPECT_EQ((*frames)[0].frame, 2);
  ASSERT_EQ((*frames)[0].people.size(), 2u);
  EXPECT_EQ((*frames)[0].people[1].points_px[1], Eigen::Vector2d(3, 4));
  EXPECT_FLOAT_EQ((*frames)[0].people[0].scores[1], 0.25f);
  EXPECT_DOUBLE_EQ((*frames)[0].people[0].score, 0.75);
  EXPECT_EQ((*frames)[1].line, 3);

  json no_score = line;
  no_score["unplaced"][0].erase("score");
  const std::string why =
      ReadImageDetectionsJsonl(Write("dets2d_bad.jsonl", no_score.dump())).status().ToString();
  EXPECT_NE(why.find("dets2d_bad.jsonl:1: unplaced[0]: field 'score' is missing"),
            std::string::npos)
      << why;
}

}  // namespace
}  // namespace hybridmap
