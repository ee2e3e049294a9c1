#pragma once
/// Helpers shared by eval's file readers (not part of the public API): the checked reading of
/// JSON fields, with errors naming the object and the field, and the mapping of a keypoint set
/// onto COCO-17 joints by name.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/json_io.h"

namespace hybridmap::eval_internal {

/// Calls `each(object, where, line)` for every line of the JSON Lines file `path` that is not
/// blank, each a JSON object (`where` is "file:line"); the first error stops it. `what` names the
/// file in the errors of opening and reading it ("detections").
inline Status ForEachJsonLine(
    const std::filesystem::path& path, std::string_view what,
    const std::function<Status(const nlohmann::json&, const std::string&, int)>& each) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot open " + std::string(what) + " '" + path.string() + "'");
  std::string text;
  int line = 0;
  while (std::getline(in, text)) {
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path.string() + ":" + std::to_string(line);
    HM_ASSIGN_OR_RETURN(const nlohmann::json j, ParseJson(text, where));
    if (!j.is_object()) return DataLossError(where + ": not a JSON object");
    HM_RETURN_IF_ERROR(each(j, where, line));
  }
  if (in.bad()) return IoError("cannot read " + std::string(what) + " '" + path.string() + "'");
  return Status::Ok();
}

/// `where` names the object ("file:line 3: people[1]"); the checks name the field.
inline Status Bad(const std::string& where, std::string_view field, std::string_view what) {
  return DataLossError(where + ": field '" + std::string(field) + "' " + std::string(what));
}

inline StatusOr<int> GetInt(const nlohmann::json& j, const std::string& where, const char* field) {
  const auto it = j.find(field);
  if (it == j.end()) return Bad(where, field, "is missing");
  if (!it->is_number_integer()) return Bad(where, field, "is not an integer");
  return it->get<int>();
}

/// A finite number.
inline StatusOr<double> GetNumber(const nlohmann::json& j, const std::string& where,
                                  const char* field) {
  const auto it = j.find(field);
  if (it == j.end()) return Bad(where, field, "is missing");
  if (!it->is_number()) return Bad(where, field, "is not a number");
  const double v = it->get<double>();
  if (!std::isfinite(v)) return Bad(where, field, "is not finite");
  return v;
}

inline StatusOr<const nlohmann::json*> GetArray(const nlohmann::json& j, const std::string& where,
                                                const char* field) {
  const auto it = j.find(field);
  if (it == j.end()) return Bad(where, field, "is missing");
  if (!it->is_array()) return Bad(where, field, "is not an array");
  return &*it;
}

/// For each of `coco_joints` (COCO-17 indices), its index in a keypoint set found by name, or
/// -1; cached per set name.
class JointMapper {
 public:
  explicit JointMapper(std::vector<int> coco_joints) : coco_joints_(std::move(coco_joints)) {}

  StatusOr<const std::vector<int>*> For(const std::string& set_name) {
    auto it = cache_.find(set_name);
    if (it != cache_.end()) return &it->second;
    HM_ASSIGN_OR_RETURN(const people::KeypointSetId id, people::ParseKeypointSet(set_name));
    const people::KeypointSet& set = people::GetKeypointSet(id);
    const people::KeypointSet& coco = people::GetKeypointSet(people::KeypointSetId::kCoco17);
    std::vector<int> index;
    int found = 0;
    for (int k : coco_joints_) {
      index.push_back(set.Find(coco.names[static_cast<size_t>(k)]));
      found += index.back() >= 0 ? 1 : 0;
    }
    if (found == 0) {
      return InvalidArgumentError("keypoint set '" + set_name +
                                  "' shares no keypoint with the evaluated ones");
    }
    return &cache_.emplace(set_name, std::move(index)).first->second;
  }

 private:
  std::vector<int> coco_joints_;
  std::map<std::string, std::vector<int>> cache_;
};

}  // namespace hybridmap::eval_internal
