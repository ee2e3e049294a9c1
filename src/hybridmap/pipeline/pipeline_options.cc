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
  if (detector != "none" && detector != "movenet" && detector != "movenet_blazepose" &&
      detector != "ground_truth" && detector != "remote") {
    return InvalidArgumentError(
        "people.detector = '" + detector +
        "' is not one of none, movenet, movenet_blazepose, ground_truth, remote");
  }
  HM_RETURN_IF_ERROR(OfflineOnly(side, detector == "ground_truth", "people.detector = ground_truth",
                                 "it replays a sim sequence's own skeletons"));
  HM_RETURN_IF_ERROR(detection.Validate());
  if (detector == "remote") HM_RETURN_IF_ERROR(remote.Validate().WithContext("people.remote"));
  HM_RETURN_IF_ERROR(tracking.Validate());
  if (!(mask_unseen_s >= 0.0 && mask_unseen_s <= 60.0)) {
    return InvalidArgumentError(
        fmt::format("people.mask_unseen_s = {} must be in [0, 60]", mask_unseen_s));
  }
  HM_RETURN_IF_ERROR(bodies.Validate().WithContext("people.bodies"));
  HM_RETURN_IF_ERROR(free_space.Validate().WithContext("people"));
  if (first_pass_far_free_stride_px < 0) {
    return InvalidArgumentError(fmt::format(
        "people.first_pass_far_free_stride_px = {} must be >= 0", first_pass_far_free_stride_px));
  }
  if (second_pass_own_hits < 0 || second_pass_own_hits > 3) {
    return InvalidArgumentError(
        fmt::format("people.second_pass_own_hits = {} must be in [0, 3]", second_pass_own_hits));
  }
  if (!(second_pass_mask_ahead_s >= 0.0 && second_pass_mask_ahead_s <= 60.0)) {
    return InvalidArgumentError(fmt::format(
        "people.second_pass_mask_ahead_s = {} must be in [0, 60]", second_pass_mask_ahead_s));
  }
  HM_RETURN_IF_ERROR(OfflineOnly(side, free_space_two_pass, "people.free_space_two_pass",
                                 "the first pass needs the whole sequence"));
  HM_RETURN_IF_ERROR(OfflineOnly(side, write_masks, "people.write_masks",
                                 "a session's masks are not written"));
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
  if (threads < 1 || threads > 256) {
    return InvalidArgumentError(fmt::format("threads = {} must be in [1, 256]", threads));
  }
  if (depth != "sensor" && depth != "mvs" && depth != "auto") {
    return InvalidArgumentError("depth = '" + depth +
                                "' is not a depth source (sensor, mvs, auto)");
  }
  if (people_masks != "none" && people_masks != "sequence" && people_masks != "skeletons") {
    return InvalidArgumentError("people_masks = '" + people_masks +
                                "' is not one of none, skeletons, sequence");
  }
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
