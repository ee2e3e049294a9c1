#include "hybridmap/pipeline/pipeline_options.h"

#include <fmt/format.h>

namespace hybridmap {

namespace {

// An option only `run` has: `serve` refuses it by name.
Status OfflineOnly(PipelineSide side, bool used, const std::string& what, const char* why) {
  if (side == PipelineSide::kLive && used) {
    return InvalidArgumentError(what + " is for `hybridmap run` only (" + why + ")");
  }
  return Status::Ok();
}

}  // namespace

Status PeopleOptions::Validate(PipelineSide side) const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this, "people."));
  HM_RETURN_IF_ERROR(OfflineOnly(side, detector == "ground_truth", "people.detector = ground_truth",
                                 "it replays a sim sequence's own skeletons"));
  HM_RETURN_IF_ERROR(detection.Validate());
  if (detector == "remote") HM_RETURN_IF_ERROR(remote.Validate().WithContext("people.remote"));
  HM_RETURN_IF_ERROR(tracking.Validate());
  HM_RETURN_IF_ERROR(bodies.Validate().WithContext("people.bodies"));
  HM_RETURN_IF_ERROR(free_space.Validate().WithContext("people"));
  HM_RETURN_IF_ERROR(OfflineOnly(side, free_space_two_pass, "people.free_space_two_pass",
                                 "the first pass needs the whole sequence"));
  HM_RETURN_IF_ERROR(
      OfflineOnly(side, write_masks, "people.write_masks", "a session's masks are not written"));
  if (free_space_two_pass && !free_space_map.empty()) {
    return InvalidArgumentError(
        "people.free_space_two_pass and people.free_space_map = '" + free_space_map +
        "' exclude each other (the second pass reads the first pass's octree)");
  }
  if ((free_space_two_pass || !free_space_map.empty()) && !free_space.enabled) {
    return InvalidArgumentError(fmt::format(
        "people.{} needs people.free_space.enabled = true",
        free_space_two_pass ? "free_space_two_pass" : "free_space_map = '" + free_space_map + "'"));
  }
  return masker.Validate().WithContext("people.masker");
}

Status PipelineOptions::Validate(PipelineSide side) const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this));
  HM_RETURN_IF_ERROR(OfflineOnly(side, people_masks == "sequence", "people_masks = sequence",
                                 "the masks are the sequence's own files"));
  if (people_masks == "skeletons" && people.detector == "none") {
    return InvalidArgumentError(
        "people_masks = skeletons needs a skeleton detector (people.detector)");
  }
  HM_RETURN_IF_ERROR(people.Validate(side));
  if (people.free_space.enabled && !maps.use_octree && people.free_space_map.empty() &&
      !people.free_space_two_pass) {
    return InvalidArgumentError(
        "people.free_space.enabled needs the octree's free space (maps.use_octree = true, or "
        "people.free_space_map or people.free_space_two_pass)");
  }
  if (people.free_space.enabled && people_masks != "skeletons") {
    return InvalidArgumentError(
        "people.free_space.enabled changes the masks of people_masks = "
        "skeletons, not of people_masks = " +
        people_masks);
  }
  HM_RETURN_IF_ERROR(mvs.Validate());
  HM_RETURN_IF_ERROR(postprocess.Validate());
  return maps.Validate();
}

}  // namespace hybridmap
