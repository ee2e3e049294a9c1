#include "hybridmap/eval/keypoint_files_2d.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string_view>

#include "hybridmap/eval/eval_internal.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"

namespace hybridmap {
namespace {

using eval_internal::Bad;
using eval_internal::ForEachJsonLine;
using eval_internal::GetArray;
using eval_internal::GetInt;
using eval_internal::GetNumber;
using nlohmann::json;

constexpr size_t kCoco17 = 17;

// `n` finite numbers.
StatusOr<std::vector<double>> GetNumbers(const json& j, const std::string& where,
                                         const std::string& field) {
  std::vector<double> out;
  for (size_t k = 0; k < j.size(); ++k) {
    if (!j[k].is_number() || !std::isfinite(j[k].get<double>())) {
      return Bad(where, field + "[" + std::to_string(k) + "]", "is not a finite number");
    }
    out.push_back(j[k].get<double>());
  }
  return out;
}

// {"keypoint_set", "keypoints": [[u, v, score], ...], "score"} (ImageSkeletonJson).
StatusOr<ImageDetection> ReadImageDetection(const json& j, const std::string& where) {
  if (!j.is_object()) return DataLossError(where + ": not a JSON object");
  ImageDetection d;
  const auto set = j.find("keypoint_set");
  if (set == j.end()) return Bad(where, "keypoint_set", "is missing");
  if (!set->is_string()) return Bad(where, "keypoint_set", "is not a string");
  d.keypoint_set = set->get<std::string>();
  HM_ASSIGN_OR_RETURN(d.score, GetNumber(j, where, "score"));
  HM_ASSIGN_OR_RETURN(const json* keypoints, GetArray(j, where, "keypoints"));
  for (size_t k = 0; k < keypoints->size(); ++k) {
    const json& p = (*keypoints)[k];
    const std::string field = "keypoints[" + std::to_string(k) + "]";
    if (!p.is_array() || p.size() != 3) return Bad(where, field, "is not [u, v, score]");
    HM_ASSIGN_OR_RETURN(const std::vector<double> v, GetNumbers(p, where, field));
    d.points_px.emplace_back(v[0], v[1]);
    d.scores.push_back(static_cast<float>(v[2]));
  }
  return d;
}

StatusOr<std::vector<TruthImage2d>> ReadCoco(const json& j, const std::string& file) {
  HM_ASSIGN_OR_RETURN(const json* images, GetArray(j, file, "images"));
  HM_ASSIGN_OR_RETURN(const json* annotations, GetArray(j, file, "annotations"));
  std::vector<TruthImage2d> out;
  for (size_t i = 0; i < images->size(); ++i) {
    const json& im = (*images)[i];
    const std::string where = file + ": images[" + std::to_string(i) + "]";
    if (!im.is_object()) return DataLossError(where + ": not a JSON object");
    TruthImage2d image;
    HM_ASSIGN_OR_RETURN(image.image_id, GetInt(im, where, "id"));
    const auto name = im.find("file_name");
    if (name == im.end()) return Bad(where, "file_name", "is missing");
    if (!name->is_string()) return Bad(where, "file_name", "is not a string");
    image.name = name->get<std::string>();
    out.push_back(std::move(image));
  }
  std::stable_sort(out.begin(), out.end(), [](const TruthImage2d& a, const TruthImage2d& b) {
    return NaturalNameLess(a.name, b.name);
  });
  std::map<int, size_t> by_id;
  for (size_t i = 0; i < out.size(); ++i) {
    out[i].frame = static_cast<int>(i);
    if (!by_id.emplace(out[i].image_id, i).second) {
      return DataLossError(file + ": images: the id " + std::to_string(out[i].image_id) +
                           " is given twice");
    }
  }
  for (size_t a = 0; a < annotations->size(); ++a) {
    const json& an = (*annotations)[a];
    std::string where = file + ": annotations[" + std::to_string(a) + "]";
    if (!an.is_object()) return DataLossError(where + ": not a JSON object");
    if (an.contains("id") && an["id"].is_number_integer()) {
      where += " (id " + std::to_string(an["id"].get<long long>()) + ")";
    }
    HM_ASSIGN_OR_RETURN(const int image_id, GetInt(an, where, "image_id"));
    const auto image = by_id.find(image_id);
    if (image == by_id.end()) {
      return Bad(where, "image_id", std::to_string(image_id) + " is not the id of an image");
    }
    if (an.contains("category_id")) {
      HM_ASSIGN_OR_RETURN(const int category, GetInt(an, where, "category_id"));
      if (category != 1) continue;  // not a person
    }
    if (!an.contains("keypoints")) continue;
    TruthPerson2d person;
    if (an.contains("id")) {
      HM_ASSIGN_OR_RETURN(person.id, GetInt(an, where, "id"));
    }
    HM_ASSIGN_OR_RETURN(const json* kj, GetArray(an, where, "keypoints"));
    if (kj->size() != 3 * kCoco17) {
      return Bad(where, "keypoints",
                 "has " + std::to_string(kj->size()) + " numbers, not 51 ([x, y, v] for each " +
                     "of the 17 COCO keypoints)");
    }
    HM_ASSIGN_OR_RETURN(const std::vector<double> k, GetNumbers(*kj, where, "keypoints"));
    for (size_t q = 0; q < kCoco17; ++q) {
      person.points_px.emplace_back(k[3 * q], k[3 * q + 1]);
      person.labelled.push_back(k[3 * q + 2] > 0.0);
    }
    HM_ASSIGN_OR_RETURN(const json* bj, GetArray(an, where, "bbox"));
    if (bj->size() != 4) return Bad(where, "bbox", "is not [x, y, width, height]");
    HM_ASSIGN_OR_RETURN(const std::vector<double> b, GetNumbers(*bj, where, "bbox"));
    person.box_px = Eigen::Vector4d(b[0], b[1], b[2], b[3]);
    person.area_px2 = b[2] * b[3];
    if (an.contains("area")) {
      HM_ASSIGN_OR_RETURN(person.area_px2, GetNumber(an, where, "area"));
    }
    if (an.contains("iscrowd")) {
      HM_ASSIGN_OR_RETURN(const int crowd, GetInt(an, where, "iscrowd"));
      person.crowd = crowd != 0;
    }
    // COCOeval ignores a person whose num_keypoints is 0, whatever the keypoints say.
    if (an.contains("num_keypoints")) {
      HM_ASSIGN_OR_RETURN(const int n, GetInt(an, where, "num_keypoints"));
      if (n == 0) person.labelled.assign(kCoco17, false);
    }
    out[image->second].people.push_back(std::move(person));
  }
  return out;
}

StatusOr<std::vector<TruthImage2d>> ReadSim(const json& j, const std::string& file) {
  HM_ASSIGN_OR_RETURN(const json* frames, GetArray(j, file, "frames"));
  std::vector<TruthImage2d> out;
  for (size_t i = 0; i < frames->size(); ++i) {
    const json& fj = (*frames)[i];
    const std::string where = file + ": frames[" + std::to_string(i) + "]";
    if (!fj.is_object()) return DataLossError(where + ": not a JSON object");
    TruthImage2d image;
    HM_ASSIGN_OR_RETURN(image.frame, GetInt(fj, where, "index"));
    image.image_id = image.frame;
    HM_ASSIGN_OR_RETURN(const json* people, GetArray(fj, where, "people"));
    for (size_t k = 0; k < people->size(); ++k) {
      const json& p = (*people)[k];
      const std::string pw = where + ".people[" + std::to_string(k) + "]";
      if (!p.is_object()) return DataLossError(pw + ": not a JSON object");
      TruthPerson2d person;
      HM_ASSIGN_OR_RETURN(person.id, GetInt(p, pw, "id"));
      HM_ASSIGN_OR_RETURN(const json* px, GetArray(p, pw, "coco17_px"));
      HM_ASSIGN_OR_RETURN(const json* visible, GetArray(p, pw, "coco17_visible"));
      if (px->size() != kCoco17) {
        return Bad(pw, "coco17_px", "has " + std::to_string(px->size()) + " points, not 17");
      }
      if (visible->size() != kCoco17) {
        return Bad(pw, "coco17_visible",
                   "has " + std::to_string(visible->size()) + " flags, not 17");
      }
      Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
      for (size_t q = 0; q < kCoco17; ++q) {
        const std::string field = "coco17_px[" + std::to_string(q) + "]";
        if (!(*px)[q].is_array() || (*px)[q].size() != 2) return Bad(pw, field, "is not [u, v]");
        HM_ASSIGN_OR_RETURN(const std::vector<double> v, GetNumbers((*px)[q], pw, field));
        if (!(*visible)[q].is_boolean()) {
          return Bad(pw, "coco17_visible[" + std::to_string(q) + "]", "is not a boolean");
        }
        person.points_px.emplace_back(v[0], v[1]);
        person.labelled.push_back((*visible)[q].get<bool>());
        if (person.labelled.back()) {
          lo = lo.cwiseMin(person.points_px.back());
          hi = hi.cwiseMax(person.points_px.back());
        }
      }
      // Out of view (no keypoint seen): not in the image at all, unlike COCO's unlabelled people.
      if (!(lo.x() <= hi.x())) continue;
      person.box_px = Eigen::Vector4d(lo.x(), lo.y(), hi.x() - lo.x(), hi.y() - lo.y());
      person.area_px2 = person.box_px[2] * person.box_px[3];
      if (p.contains("mask_pixels")) {
        HM_ASSIGN_OR_RETURN(const double pixels, GetNumber(p, pw, "mask_pixels"));
        if (pixels > 0.0) person.area_px2 = pixels;
      }
      image.people.push_back(std::move(person));
    }
    out.push_back(std::move(image));
  }
  return out;
}

}  // namespace

StatusOr<std::vector<ImageDetectionFrame>> ReadImageDetectionsJsonl(
    const std::filesystem::path& path) {
  std::vector<ImageDetectionFrame> frames;
  HM_RETURN_IF_ERROR(ForEachJsonLine(
      path, "detections", [&](const json& j, const std::string& where, int line) -> Status {
        ImageDetectionFrame f;
        f.line = line;
        HM_ASSIGN_OR_RETURN(f.frame, GetInt(j, where, "frame"));
        HM_ASSIGN_OR_RETURN(const json* people, GetArray(j, where, "people"));
        for (size_t i = 0; i < people->size(); ++i) {
          const json& p = (*people)[i];
          const std::string pw = where + ": people[" + std::to_string(i) + "]";
          if (!p.is_object()) return DataLossError(pw + ": not a JSON object");
          const auto image = p.find("image");
          if (image == p.end()) continue;  // not seen in this frame
          HM_ASSIGN_OR_RETURN(ImageDetection d, ReadImageDetection(*image, pw + ".image"));
          f.people.push_back(std::move(d));
        }
        if (j.contains("unplaced")) {
          HM_ASSIGN_OR_RETURN(const json* unplaced, GetArray(j, where, "unplaced"));
          for (size_t i = 0; i < unplaced->size(); ++i) {
            HM_ASSIGN_OR_RETURN(ImageDetection d,
                                ReadImageDetection((*unplaced)[i], where + ": unplaced[" +
                                                                       std::to_string(i) + "]"));
            f.people.push_back(std::move(d));
          }
        }
        frames.push_back(std::move(f));
        return Status::Ok();
      }));
  return frames;
}

StatusOr<std::vector<TruthImage2d>> ReadCocoKeypoints(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const json j, ReadJsonFile(path));
  if (!j.is_object()) return DataLossError(path.string() + ": not a JSON object");
  return ReadCoco(j, path.string());
}

StatusOr<std::vector<TruthImage2d>> ReadSimSkeletons2d(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const json j, ReadJsonFile(path));
  if (!j.is_object()) return DataLossError(path.string() + ": not a JSON object");
  return ReadSim(j, path.string());
}

StatusOr<std::vector<TruthImage2d>> ReadTruth2d(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const json j, ReadJsonFile(path));
  const std::string file = path.string();
  if (!j.is_object()) return DataLossError(file + ": not a JSON object");
  if (j.contains("annotations")) return ReadCoco(j, file);
  if (j.contains("frames")) return ReadSim(j, file);
  return DataLossError(file +
                       ": neither COCO's keypoint annotations (no 'annotations') nor a sim "
                       "skeletons.json (no 'frames')");
}

}  // namespace hybridmap
