#include "hybridmap/eval/skeleton_files.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <string_view>

#include "hybridmap/eval/eval_internal.h"
#include "hybridmap/io/json_io.h"

namespace hybridmap {
namespace {

using eval_internal::Bad;
using eval_internal::ForEachJsonLine;
using eval_internal::GetArray;
using eval_internal::GetInt;
using eval_internal::GetNumber;
using nlohmann::json;

// [[x, y, z(, score)], ...]: with_score needs 4 numbers each, else 3.
Status ReadPoints(const json& list, const std::string& where, const std::string& field,
                  bool with_score, KeypointList* out) {
  const size_t want = with_score ? 4 : 3;
  for (size_t k = 0; k < list.size(); ++k) {
    const json& p = list[k];
    const std::string name = field + "[" + std::to_string(k) + "]";
    if (!p.is_array() || p.size() != want) {
      return Bad(where, name, "is not an array of " + std::to_string(want) + " numbers");
    }
    double v[4] = {0, 0, 0, 1};
    for (size_t c = 0; c < want; ++c) {
      if (!p[c].is_number()) return Bad(where, name, "holds a value that is not a number");
      v[c] = p[c].get<double>();
      if (!std::isfinite(v[c])) return Bad(where, name, "is not finite");
    }
    out->points.emplace_back(v[0], v[1], v[2]);
    out->confidence.push_back(static_cast<float>(v[3]));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<std::vector<FileSkeletonFrame>> ReadDetectionsJsonl(const std::filesystem::path& path) {
  std::vector<FileSkeletonFrame> frames;
  HM_RETURN_IF_ERROR(ForEachJsonLine(
      path, "detections", [&](const json& j, const std::string& where, int line) -> Status {
        FileSkeletonFrame f;
        f.line = line;
        HM_ASSIGN_OR_RETURN(f.frame, GetInt(j, where, "frame"));
        if (j.contains("timestamp_s")) {
          HM_ASSIGN_OR_RETURN(f.timestamp_s, GetNumber(j, where, "timestamp_s"));
        }
        HM_ASSIGN_OR_RETURN(const json* people, GetArray(j, where, "people"));
        for (size_t i = 0; i < people->size(); ++i) {
          const json& p = (*people)[i];
          const std::string pw = where + ": people[" + std::to_string(i) + "]";
          if (!p.is_object()) return DataLossError(pw + ": not a JSON object");
          FilePerson person;
          if (p.contains("track_id")) {
            HM_ASSIGN_OR_RETURN(person.id, GetInt(p, pw, "track_id"));
          }
          const auto set = p.find("keypoint_set");
          if (set == p.end()) return Bad(pw, "keypoint_set", "is missing");
          if (!set->is_string()) return Bad(pw, "keypoint_set", "is not a string");
          HM_ASSIGN_OR_RETURN(const json* keypoints, GetArray(p, pw, "keypoints"));
          KeypointList list;
          HM_RETURN_IF_ERROR(ReadPoints(*keypoints, pw, "keypoints", true, &list));
          person.sets[set->get<std::string>()] = std::move(list);
          f.people.push_back(std::move(person));
        }
        frames.push_back(std::move(f));
        return Status::Ok();
      }));
  return frames;
}

StatusOr<std::vector<FileSkeletonFrame>> ReadGroundTruthSkeletons(
    const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const json j, ReadJsonFile(path));
  const std::string file = path.string();
  if (!j.is_object()) return DataLossError(file + ": not a JSON object");
  HM_ASSIGN_OR_RETURN(const json* frames, GetArray(j, file, "frames"));
  std::vector<FileSkeletonFrame> out;
  for (size_t i = 0; i < frames->size(); ++i) {
    const json& fj = (*frames)[i];
    const std::string where = file + ": frames[" + std::to_string(i) + "]";
    if (!fj.is_object()) return DataLossError(where + ": not a JSON object");
    FileSkeletonFrame f;
    HM_ASSIGN_OR_RETURN(f.frame, GetInt(fj, where, "index"));
    if (fj.contains("timestamp_s")) {
      HM_ASSIGN_OR_RETURN(f.timestamp_s, GetNumber(fj, where, "timestamp_s"));
    }
    HM_ASSIGN_OR_RETURN(const json* people, GetArray(fj, where, "people"));
    for (size_t k = 0; k < people->size(); ++k) {
      const json& p = (*people)[k];
      const std::string pw = where + ".people[" + std::to_string(k) + "]";
      if (!p.is_object()) return DataLossError(pw + ": not a JSON object");
      FilePerson person;
      HM_ASSIGN_OR_RETURN(person.id, GetInt(p, pw, "id"));
      for (const char* set : {"coco17", "smpl24"}) {
        if (!p.contains(set)) continue;
        HM_ASSIGN_OR_RETURN(const json* points, GetArray(p, pw, set));
        KeypointList list;
        HM_RETURN_IF_ERROR(ReadPoints(*points, pw, set, false, &list));
        const std::string vis_field = std::string(set) + "_visible";
        HM_ASSIGN_OR_RETURN(const json* visible, GetArray(p, pw, vis_field.c_str()));
        if (visible->size() != list.points.size()) {
          return Bad(pw, vis_field,
                     "has " + std::to_string(visible->size()) + " flags for " +
                         std::to_string(list.points.size()) + " keypoints");
        }
        for (size_t q = 0; q < visible->size(); ++q) {
          if (!(*visible)[q].is_boolean()) {
            return Bad(pw, vis_field + "[" + std::to_string(q) + "]", "is not a boolean");
          }
          list.confidence[q] = (*visible)[q].get<bool>() ? 1.0f : 0.0f;
        }
        person.sets[set] = std::move(list);
      }
      if (person.sets.empty()) return Bad(pw, "coco17", "is missing (and so is smpl24)");
      if (p.contains("activity")) {
        if (!p["activity"].is_string()) return Bad(pw, "activity", "is not a string");
        person.activity = p["activity"].get<std::string>();
      }
      f.people.push_back(std::move(person));
    }
    out.push_back(std::move(f));
  }
  if (out.empty()) return DataLossError(file + ": no frames");
  return out;
}

}  // namespace hybridmap
