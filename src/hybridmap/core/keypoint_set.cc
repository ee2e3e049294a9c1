#include "hybridmap/core/keypoint_set.h"

#include <array>
#include <string>

namespace hybridmap::people {
namespace {

constexpr std::array<std::string_view, 17> kCocoNames = {
    "nose",           "left_eye",   "right_eye",   "left_ear",   "right_ear",   "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
    "right_hip",      "left_knee",  "right_knee",  "left_ankle", "right_ankle"};
// COCO's own skeleton (19 links).
constexpr std::array<Bone, 19> kCocoBones = {{{15, 13},
                                              {13, 11},
                                              {16, 14},
                                              {14, 12},
                                              {11, 12},
                                              {5, 11},
                                              {6, 12},
                                              {5, 6},
                                              {5, 7},
                                              {6, 8},
                                              {7, 9},
                                              {8, 10},
                                              {1, 2},
                                              {0, 1},
                                              {0, 2},
                                              {1, 3},
                                              {2, 4},
                                              {3, 5},
                                              {4, 6}}};

constexpr std::array<std::string_view, 33> kBlazePoseNames = {
    "nose",        "left_eye_inner",  "left_eye",        "left_eye_outer", "right_eye_inner",
    "right_eye",   "right_eye_outer", "left_ear",        "right_ear",      "mouth_left",
    "mouth_right", "left_shoulder",   "right_shoulder",  "left_elbow",     "right_elbow",
    "left_wrist",  "right_wrist",     "left_pinky",      "right_pinky",    "left_index",
    "right_index", "left_thumb",      "right_thumb",     "left_hip",       "right_hip",
    "left_knee",   "right_knee",      "left_ankle",      "right_ankle",    "left_heel",
    "right_heel",  "left_foot_index", "right_foot_index"};
// MediaPipe's pose connections (35).
constexpr std::array<Bone, 35> kBlazePoseBones = {
    {{0, 1},   {1, 2},   {2, 3},   {3, 7},   {0, 4},   {4, 5},   {5, 6},   {6, 8},   {9, 10},
     {11, 12}, {11, 13}, {13, 15}, {15, 17}, {15, 19}, {15, 21}, {17, 19}, {12, 14}, {14, 16},
     {16, 18}, {16, 20}, {16, 22}, {18, 20}, {11, 23}, {12, 24}, {23, 24}, {23, 25}, {24, 26},
     {25, 27}, {26, 28}, {27, 29}, {28, 30}, {29, 31}, {30, 32}, {27, 31}, {28, 32}}};

constexpr std::array<std::string_view, 24> kSmplNames = {
    "pelvis",     "left_hip",    "right_hip",    "spine1",      "left_knee",     "right_knee",
    "spine2",     "left_ankle",  "right_ankle",  "spine3",      "left_foot",     "right_foot",
    "neck",       "left_collar", "right_collar", "head",        "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist",   "right_wrist", "left_hand",     "right_hand"};
// SMPL's kinematic tree (child, parent).
constexpr std::array<Bone, 23> kSmplBones = {
    {{1, 0},   {2, 0},   {3, 0},   {4, 1},   {5, 2},   {6, 3},   {7, 4},   {8, 5},
     {9, 6},   {10, 7},  {11, 8},  {12, 9},  {13, 9},  {14, 9},  {15, 12}, {16, 13},
     {17, 14}, {18, 16}, {19, 17}, {20, 18}, {21, 19}, {22, 20}, {23, 21}}};

// LCR-Net (DEMO_ECCV18) renamed to OpenPose names, plus the virtual Neck and MidHip.
constexpr std::array<std::string_view, 15> kLcrNames = {
    "RAnkle", "LAnkle", "RKnee",     "LKnee",     "RHip", "LHip", "RWrist", "LWrist",
    "RElbow", "LElbow", "RShoulder", "LShoulder", "Nose", "Neck", "MidHip"};
constexpr std::array<Bone, 14> kLcrBones = {{{0, 2},
                                             {1, 3},
                                             {2, 4},
                                             {3, 5},
                                             {6, 8},
                                             {7, 9},
                                             {8, 10},
                                             {9, 11},
                                             {4, 14},
                                             {5, 14},
                                             {10, 13},
                                             {11, 13},
                                             {12, 13},
                                             {13, 14}}};

// XNect's 21 joints without RFoot and LFoot.
constexpr std::array<std::string_view, 19> kXNectNames = {
    "Head Top", "Neck",  "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow",
    "LWrist",   "RHip",  "RKnee",     "RAnkle", "LHip",   "LKnee",     "LAnkle",
    "MidHip",   "Spine", "Nose",      "RHand",  "LHand"};
constexpr std::array<Bone, 17> kXNectBones = {{{0, 16},
                                               {1, 2},
                                               {1, 5},
                                               {1, 14},
                                               {1, 16},
                                               {2, 3},
                                               {3, 4},
                                               {4, 17},
                                               {5, 6},
                                               {6, 7},
                                               {7, 18},
                                               {8, 9},
                                               {8, 14},
                                               {9, 10},
                                               {11, 12},
                                               {11, 14},
                                               {12, 13}}};

constexpr std::array<int, 17> kBlazePoseFromCoco = {0,  2,  5,  7,  8,  11, 12, 13, 14,
                                                    15, 16, 23, 24, 25, 26, 27, 28};

const std::array<KeypointSet, 5>& Sets() {
  static const std::array<KeypointSet, 5> sets = {{
      {KeypointSetId::kCoco17, "coco17", kCocoNames, kCocoBones},
      {KeypointSetId::kBlazePose33, "blazepose33", kBlazePoseNames, kBlazePoseBones},
      {KeypointSetId::kSmpl24, "smpl24", kSmplNames, kSmplBones},
      {KeypointSetId::kLcrNet15, "lcrnet15", kLcrNames, kLcrBones},
      {KeypointSetId::kXNect19, "xnect19", kXNectNames, kXNectBones},
  }};
  return sets;
}

}  // namespace

int KeypointSet::Find(std::string_view keypoint) const {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == keypoint) return static_cast<int>(i);
  }
  return -1;
}

const KeypointSet& GetKeypointSet(KeypointSetId id) {
  for (const KeypointSet& set : Sets()) {
    if (set.id == id) return set;
  }
  HM_CHECK(false) << "unknown keypoint set " << static_cast<int>(id);
  return Sets()[0];
}

StatusOr<KeypointSetId> ParseKeypointSet(std::string_view name) {
  std::string known;
  for (const KeypointSet& set : Sets()) {
    if (set.name == name) return set.id;
    known += (known.empty() ? "" : ", ") + std::string(set.name);
  }
  return InvalidArgumentError("unknown keypoint set '" + std::string(name) + "' (known: " + known +
                              ")");
}

std::span<const int> BlazePose33FromCoco17() { return kBlazePoseFromCoco; }

}  // namespace hybridmap::people
