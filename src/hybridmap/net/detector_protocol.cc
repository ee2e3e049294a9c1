#include "hybridmap/net/detector_protocol.h"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/net/byte_io.h"

namespace hybridmap::net {
namespace {

using nlohmann::json;

StatusOr<double> Number(const json& j, const std::string& field) {
  if (!j.is_number()) return InvalidArgumentError(field + " is not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) return InvalidArgumentError(field + " is not finite");
  return v;
}

StatusOr<float> Score(const json& j, const std::string& field) {
  HM_ASSIGN_OR_RETURN(const double v, Number(j, field));
  if (v < 0.0 || v > 1.0)
    return InvalidArgumentError(fmt::format("{} = {} is outside [0, 1]", field, v));
  return static_cast<float>(v);
}

StatusOr<people::KeypointSetId> SetOf(const json& person, const std::string& field) {
  const auto it = person.find("keypoint_set");
  if (it == person.end() || !it->is_string())
    return InvalidArgumentError(field + ".keypoint_set is missing or not a string");
  StatusOr<people::KeypointSetId> id = people::ParseKeypointSet(it->get<std::string>());
  if (!id.ok()) return id.status().WithContext(field + ".keypoint_set");
  return id;
}

/// The "keypoints" array of `object` at `field`: `dims` coordinates and a score each, as many as
/// the keypoint set has.
Status ReadKeypoints(const json& object, const std::string& field, people::KeypointSetId set,
                     int dims, std::vector<double>* coordinates, std::vector<float>* scores) {
  const auto it = object.find("keypoints");
  if (it == object.end() || !it->is_array())
    return InvalidArgumentError(field + ".keypoints is missing or not an array");
  const people::KeypointSet& ks = people::GetKeypointSet(set);
  if (static_cast<int>(it->size()) != ks.size()) {
    return InvalidArgumentError(fmt::format("{}.keypoints has {} points, {} has {}", field,
                                            it->size(), ks.name, ks.size()));
  }
  for (size_t k = 0; k < it->size(); ++k) {
    const json& p = (*it)[k];
    const std::string name = fmt::format("{}.keypoints[{}]", field, k);
    if (!p.is_array() || static_cast<int>(p.size()) != dims + 1)
      return InvalidArgumentError(fmt::format("{} is not an array of {} numbers", name, dims + 1));
    for (int d = 0; d < dims; ++d) {
      HM_ASSIGN_OR_RETURN(const double v, Number(p[d], name));
      coordinates->push_back(v);
    }
    HM_ASSIGN_OR_RETURN(const float s, Score(p[dims], name + " score"));
    scores->push_back(s);
  }
  return Status::Ok();
}

StatusOr<people::DetectedPerson> ParsePerson(const json& j, const std::string& field) {
  if (!j.is_object()) return InvalidArgumentError(field + " is not an object");
  people::DetectedPerson person;
  people::Skeleton2d& image = person.image;
  HM_ASSIGN_OR_RETURN(image.keypoint_set, SetOf(j, field));
  std::vector<double> xy;
  HM_RETURN_IF_ERROR(ReadKeypoints(j, field, image.keypoint_set, 2, &xy, &image.scores));
  for (size_t k = 0; k < image.scores.size(); ++k)
    image.points_px.emplace_back(xy[2 * k], xy[2 * k + 1]);
  image.score = 1.0f;
  if (const auto s = j.find("score"); s != j.end()) {
    HM_ASSIGN_OR_RETURN(image.score, Score(*s, field + ".score"));
  }
  if (const auto b = j.find("box"); b != j.end()) {
    if (!b->is_array() || b->size() != 4)
      return InvalidArgumentError(field + ".box is not [min_x, min_y, max_x, max_y]");
    double v[4];
    for (int i = 0; i < 4; ++i) {
      HM_ASSIGN_OR_RETURN(v[i], Number((*b)[i], field + ".box"));
    }
    if (v[2] < v[0] || v[3] < v[1]) return InvalidArgumentError(field + ".box has max below min");
    image.box_px = people::Box2d{v[0], v[1], v[2], v[3]};
  } else if (!image.points_px.empty()) {
    people::Box2d box{1e300, 1e300, -1e300, -1e300};
    for (const Eigen::Vector2d& p : image.points_px) {
      box.min_x = std::min(box.min_x, p.x());
      box.min_y = std::min(box.min_y, p.y());
      box.max_x = std::max(box.max_x, p.x() + 1.0);
      box.max_y = std::max(box.max_y, p.y() + 1.0);
    }
    image.box_px = box;
  }
  if (const auto w = j.find("world"); w != j.end() && !w->is_null()) {
    if (!w->is_object()) return InvalidArgumentError(field + ".world is not an object");
    people::Skeleton world;
    HM_ASSIGN_OR_RETURN(world.keypoint_set, SetOf(*w, field + ".world"));
    std::vector<double> xyz;
    HM_RETURN_IF_ERROR(
        ReadKeypoints(*w, field + ".world", world.keypoint_set, 3, &xyz, &world.scores));
    for (size_t k = 0; k < world.scores.size(); ++k)
      world.points_world.emplace_back(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
    person.world = std::move(world);
  }
  if (const auto m = j.find("mask_only"); m != j.end()) {
    if (!m->is_boolean()) return InvalidArgumentError(field + ".mask_only is not true or false");
    person.mask_only = m->get<bool>();
  }
  return person;
}

}  // namespace

std::string DetectionsJson(const std::vector<people::DetectedPerson>& found) {
  json list = json::array();
  for (const people::DetectedPerson& p : found) {
    json keypoints = json::array();
    for (size_t k = 0; k < p.image.points_px.size(); ++k) {
      keypoints.push_back({p.image.points_px[k].x(), p.image.points_px[k].y(),
                           k < p.image.scores.size() ? p.image.scores[k] : 0.0f});
    }
    const people::Box2d& b = p.image.box_px;
    json person = {{"score", p.image.score},
                   {"box", {b.min_x, b.min_y, b.max_x, b.max_y}},
                   {"keypoint_set", std::string(people::GetKeypointSet(p.image.keypoint_set).name)},
                   {"keypoints", keypoints}};
    if (p.world) {
      json world = json::array();
      for (size_t k = 0; k < p.world->points_world.size(); ++k) {
        const Eigen::Vector3d& q = p.world->points_world[k];
        world.push_back(
            {q.x(), q.y(), q.z(), k < p.world->scores.size() ? p.world->scores[k] : 0.0f});
      }
      person["world"] = {
          {"keypoint_set", std::string(people::GetKeypointSet(p.world->keypoint_set).name)},
          {"keypoints", world}};
    }
    if (p.mask_only) person["mask_only"] = true;
    list.push_back(std::move(person));
  }
  return json{{"people", list}}.dump();
}

StatusOr<std::vector<people::DetectedPerson>> ParseDetectionsJson(const std::string& text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidArgumentError("detections are not valid JSON");
  if (!j.is_object()) return InvalidArgumentError("detections are not a JSON object");
  const auto list = j.find("people");
  if (list == j.end() || !list->is_array())
    return InvalidArgumentError("detections have no \"people\" array");
  if (list->size() > static_cast<size_t>(kMaxPeople)) {
    return InvalidArgumentError(
        fmt::format("detections have {} people, more than {}", list->size(), kMaxPeople));
  }
  std::vector<people::DetectedPerson> out;
  for (size_t i = 0; i < list->size(); ++i) {
    HM_ASSIGN_OR_RETURN(people::DetectedPerson p,
                        ParsePerson((*list)[i], fmt::format("people[{}]", i)));
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<std::uint8_t> EncodeDetections(const Detections& detections) {
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  w.Put<std::uint64_t>(detections.sequence);
  w.PutString(DetectionsJson(detections.people));
  return out;
}

StatusOr<Detections> DecodeDetections(std::span<const std::uint8_t> payload,
                                      const ProtocolLimits& limits) {
  ByteReader r(payload);
  Detections d;
  HM_RETURN_IF_ERROR(r.Get("detections sequence", &d.sequence));
  std::string text;
  HM_RETURN_IF_ERROR(r.GetString("detections JSON", limits.max_message_bytes, &text));
  HM_RETURN_IF_ERROR(r.ExpectEnd("detections"));
  HM_ASSIGN_OR_RETURN(d.people, ParseDetectionsJson(text));
  return d;
}

}  // namespace hybridmap::net
