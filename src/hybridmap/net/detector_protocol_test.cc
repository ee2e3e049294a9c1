#include "hybridmap/net/detector_protocol.h"

#include <gtest/gtest.h>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::net {
namespace {

people::DetectedPerson Person(bool with_world) {
  people::DetectedPerson p;
  p.image.keypoint_set = people::KeypointSetId::kCoco17;
  for (int k = 0; k < 17; ++k) {
    p.image.points_px.emplace_back(10.5 + k, 20.25 + 2 * k);
    p.image.scores.push_back(0.5f + 0.01f * k);
  }
  p.image.box_px = {5, 6, 40, 80};
  p.image.score = 0.75f;
  if (with_world) {
    people::Skeleton s;
    s.keypoint_set = people::KeypointSetId::kBlazePose33;
    for (int k = 0; k < 33; ++k) {
      s.points_world.emplace_back(1.0 + 0.01 * k, -2.0, 0.05 * k);
      s.scores.push_back(0.9f);
    }
    p.world = s;
  }
  return p;
}

TEST(DetectorProtocolTest, DetectionsRoundTrip) {
  Detections d;
  d.sequence = 42;
  d.people = {Person(true), Person(false)};
  d.people[1].mask_only = true;
  const auto payload = EncodeDetections(d);
  auto back = DecodeDetections(payload, ProtocolLimits());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->sequence, 42u);
  ASSERT_EQ(back->people.size(), 2u);
  const people::DetectedPerson& a = back->people[0];
  EXPECT_EQ(a.image.keypoint_set, people::KeypointSetId::kCoco17);
  ASSERT_EQ(a.image.points_px.size(), 17u);
  EXPECT_NEAR(a.image.points_px[3].x(), 13.5, 1e-9);
  EXPECT_NEAR(a.image.points_px[3].y(), 26.25, 1e-9);
  EXPECT_NEAR(a.image.scores[16], 0.66f, 1e-6);
  EXPECT_NEAR(a.image.box_px.max_y, 80, 1e-9);
  EXPECT_NEAR(a.image.score, 0.75f, 1e-6);
  ASSERT_TRUE(a.world.has_value());
  EXPECT_EQ(a.world->keypoint_set, people::KeypointSetId::kBlazePose33);
  ASSERT_EQ(a.world->points_world.size(), 33u);
  EXPECT_NEAR(a.world->points_world[32].z(), 1.6, 1e-9);
  EXPECT_FALSE(back->people[1].world.has_value());
  EXPECT_FALSE(a.mask_only);
  EXPECT_TRUE(back->people[1].mask_only);
}

TEST(DetectorProtocolTest, MinimalPersonGetsDefaults) {
  std::string keypoints;
  for (int k = 0; k < 17; ++k) keypoints += std::string(k ? "," : "") + "[10,20,1]";
  auto people = ParseDetectionsJson(R"({"people":[{"keypoint_set":"coco17","keypoints":[)" +
                                    keypoints + "]}]}");
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  ASSERT_EQ(people->size(), 1u);
  EXPECT_FLOAT_EQ((*people)[0].image.score, 1.0f);
  EXPECT_NEAR((*people)[0].image.box_px.min_x, 10, 1e-9);
  EXPECT_NEAR((*people)[0].image.box_px.max_x, 11, 1e-9);
  auto none = ParseDetectionsJson(R"({"people":[]})");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(DetectorProtocolTest, BadDetectionsNameTheField) {
  std::string seventeen;
  for (int k = 0; k < 17; ++k) seventeen += std::string(k ? "," : "") + "[1,2,0.5]";
  const struct {
    std::string json, expected;
  } cases[] = {
      {"not json", "not valid JSON"},
      {"[1,2]", "not a JSON object"},
      {R"({"persons":[]})", "no \"people\" array"},
      {R"({"people":[7]})", "people[0] is not an object"},
      {R"({"people":[{"keypoints":[]}]})", "people[0].keypoint_set"},
      {R"({"people":[{"keypoint_set":"openpose25","keypoints":[]}]})", "openpose25"},
      {R"({"people":[{"keypoint_set":"coco17","keypoints":[[1,2,0.5]]}]})",
       "people[0].keypoints has 1 points, coco17 has 17"},
      {R"({"people":[{"keypoint_set":"coco17","keypoints":[)" + seventeen.substr(0, 10) + "[1,2]," +
           seventeen.substr(20) + "]}]}",
       "is not an array of 3 numbers"},
      {R"({"people":[{"keypoint_set":"coco17","keypoints":[[1,2,1.5],)" + seventeen.substr(10) +
           "]}]}",
       "people[0].keypoints[0] score = 1.5 is outside [0, 1]"},
      {R"({"people":[{"keypoint_set":"coco17","keypoints":[["a",2,1],)" + seventeen.substr(10) +
           "]}]}",
       "people[0].keypoints[0] is not a number"},
      {R"({"people":[{"keypoint_set":"coco17","box":[5,5,1,1],"keypoints":[)" + seventeen + "]}]}",
       "people[0].box has max below min"},
      {R"({"people":[{"keypoint_set":"coco17","keypoints":[)" + seventeen +
           R"(],"world":{"keypoint_set":"coco17","keypoints":[[1,2,0.5]]}}]})",
       "people[0].world.keypoints has 1 points"},
      {R"({"people":[{"keypoint_set":"coco17","mask_only":1,"keypoints":[)" + seventeen + "]}]}",
       "people[0].mask_only is not true or false"},
  };
  for (const auto& c : cases) {
    auto r = ParseDetectionsJson(c.json);
    ASSERT_FALSE(r.ok()) << c.json;
    EXPECT_NE(r.status().message().find(c.expected), std::string::npos)
        << c.json << " -> " << r.status().ToString();
  }
  std::string many = R"({"people":[)";
  for (int i = 0; i <= kMaxPeople; ++i) many += std::string(i ? "," : "") + "{}";
  EXPECT_NE(ParseDetectionsJson(many + "]}").status().message().find("more than"),
            std::string::npos);
}

TEST(DetectorProtocolTest, TruncatedPayloadIsAnError) {
  Detections d;
  d.people = {Person(false)};
  auto payload = EncodeDetections(d);
  for (size_t n : {size_t{0}, size_t{7}, size_t{11}, payload.size() - 1}) {
    EXPECT_FALSE(DecodeDetections(std::span(payload).first(n), ProtocolLimits()).ok()) << n;
  }
  payload.push_back(0);
  EXPECT_FALSE(DecodeDetections(payload, ProtocolLimits()).ok());
}

}  // namespace
}  // namespace hybridmap::net
