// Time per people masker (PeopleMasker::MakeMask) on a 640x480 frame of data/people-sim-frames
// (frame-000016: three people in view) with the ground-truth COCO-17 skeletons of 1 or 3 of
// them, and its depth (a perfect sensor, for the depth volumes); the segmentation models at 1
// intra-op thread (the masker's default).
//   build/bench/masker_benchmark --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hybridmap/core/config.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/masker_variants.h"
#include "hybridmap/people/model_testing.h"

namespace hybridmap::people {
namespace {

const std::filesystem::path kData =
    std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data/people-sim-frames";

// The frame and the skeletons of its people in view.
StatusOr<std::pair<Frame, std::vector<Skeleton>>> TestFrame() {
  std::ifstream in(kData / "people.json");
  if (!in) return NotFoundError((kData / "people.json").string() + " is missing");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& c = j["camera"];
  for (const auto& f : j["frames"]) {
    if (f["image"] != "frame-000016.jpg") continue;
    Frame frame;
    frame.color_camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
    HM_ASSIGN_OR_RETURN(frame.color, ReadColorImage(kData / f["image"].get<std::string>()));
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) m(r, k) = f["world_from_camera"][r][k];
    }
    frame.world_from_camera = *Rigid3d::FromMatrix(m);
    frame.floor_known = true;
    const std::string stem = f["image"].get<std::string>().substr(0, 12);  // frame-000016
    HM_ASSIGN_OR_RETURN(DepthImage depth, ReadDepthPng(kData / (stem + ".depth.png")));
    frame.depth = std::move(depth);
    frame.depth_camera = frame.color_camera;
    std::vector<Skeleton> people;
    for (const auto& p : f["people"]) {
      if (p["mask_pixels"].get<int>() == 0) continue;
      Skeleton s;
      for (const auto& q : p["coco17"]) s.points_world.emplace_back(q[0], q[1], q[2]);
      for (const auto& v : p["coco17_visible"]) s.scores.push_back(v.get<bool>() ? 1.0f : 0.0f);
      people.push_back(std::move(s));
    }
    return std::make_pair(std::move(frame), std::move(people));
  }
  return NotFoundError("frame-000016.jpg is not in " + (kData / "people.json").string());
}

void BM_Masker(benchmark::State& state, const std::string& overrides) {
  PeopleMaskerOptions options;
  std::istringstream in(overrides);
  for (std::string o; in >> o;) {
    if (const Status st = config::ApplyOverride(o, &options); !st.ok()) {
      state.SkipWithError(st.ToString().c_str());
      return;
    }
  }
  auto masker = MakePeopleMasker(options);
  auto input = TestFrame();
  if (!masker.ok() || !input.ok()) {
    state.SkipWithError((masker.ok() ? input.status() : masker.status()).ToString().c_str());
    return;
  }
  std::vector<Skeleton> people = input->second;
  if (people.size() < static_cast<size_t>(state.range(0))) {
    state.SkipWithError("the test frame has fewer people");
    return;
  }
  people.resize(static_cast<size_t>(state.range(0)));
  size_t pixels = 0;
  for (auto _ : state) {
    auto mask = (*masker)->MakeMask(input->first, people);
    if (!mask.ok()) {
      state.SkipWithError(mask.status().ToString().c_str());
      return;
    }
    pixels = 0;
    for (size_t i = 0; i < mask->size(); ++i) pixels += mask->data()[i] != 0;
  }
  state.counters["mask_px"] = static_cast<double>(pixels);
}

#define HM_MASKER_BENCHMARK(name, overrides)    \
  BENCHMARK_CAPTURE(BM_Masker, name, overrides) \
      ->Arg(1)                                  \
      ->Arg(3)                                  \
      ->Unit(benchmark::kMillisecond)           \
      ->UseRealTime()

HM_MASKER_BENCHMARK(bounding_volumes, "type=bounding_volumes");
HM_MASKER_BENCHMARK(segmentation_blazepose, "type=segmentation segmentation.model=blazepose");
HM_MASKER_BENCHMARK(segmentation_selfie, "type=segmentation segmentation.model=selfie");
HM_MASKER_BENCHMARK(segmentation_blazepose_selfie,
                    "type=segmentation segmentation.model=blazepose+selfie");
HM_MASKER_BENCHMARK(blazepose_or_volumes, "type=union");
HM_MASKER_BENCHMARK(blazepose_volumes_fallback_per_person,
                    "type=union union_fallback_share=0.05 union_fallback_pieces=people");
HM_MASKER_BENCHMARK(segmentation_selfie_whole_frame,
                    "type=segmentation segmentation.model=selfie segmentation.full_frame=true");
HM_MASKER_BENCHMARK(blazepose_dilated, "type=segmentation dilation_px=3");
HM_MASKER_BENCHMARK(blazepose_body_silhouette_fallback,
                    "type=union union_of=segmentation,body_silhouettes union_fallback_share=0.5");
// The best of docs/evaluation/people-masks.md: BlazePose and selfie crops, the selfie on the whole
// frame, and body-sized volumes, volume by volume, for the limbs and people they miss.
HM_MASKER_BENCHMARK(
    best_union, JoinOverrides("type=union union_fallback_share=0.2 "
                              "segmentation.model=blazepose+selfie segmentation.full_frame=true",
                              BodySizedVolumes()));
// GrabCut refinement (docs/evaluation/people-masks.md): the crops, the whole frame and the body
// silhouettes ORed, refined by one GrabCut iteration; and the same with the middle-sized volumes
// ORed in.
HM_MASKER_BENCHMARK(union_silhouettes_grabcut,
                    "type=union union_of=segmentation,body_silhouettes "
                    "segmentation.model=blazepose+selfie segmentation.full_frame=true "
                    "refine=grabcut refine_iterations=1");
HM_MASKER_BENCHMARK(
    union_silhouettes_volumes_grabcut,
    JoinOverrides("type=union union_of=segmentation,body_silhouettes,bounding_volumes "
                  "segmentation.model=blazepose+selfie segmentation.full_frame=true "
                  "refine=grabcut refine_iterations=1",
                  MiddleVolumes()));

// The depth inside the original's volumes (margin 0.15 m), alone and kept as sure foreground
// by GrabCut on the selfie crops and whole frame (the best of docs/evaluation/people-masks.md with
// depth).
HM_MASKER_BENCHMARK(depth_volumes, "type=depth_volumes");
HM_MASKER_BENCHMARK(selfie_whole_frame_grabcut_keep_depth_volumes,
                    "type=segmentation segmentation.model=selfie segmentation.full_frame=true "
                    "refine=grabcut refine_keep=depth_volumes");
HM_MASKER_BENCHMARK(selfie_whole_frame_grabcut_keep_depth_volumes_30k,
                    "type=segmentation segmentation.model=selfie segmentation.full_frame=true "
                    "refine=grabcut refine_keep=depth_volumes refine_max_pixels=30000");

}  // namespace
}  // namespace hybridmap::people
