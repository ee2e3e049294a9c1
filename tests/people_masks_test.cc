// People masks against the ground-truth masks of synthetic populated sequences: the paper's
// Table III protocol (IoU, F1, coverage ratio per frame, averaged per sequence, then over the
// sequences), for every masker variant on three skeleton sources: the ground-truth skeletons
// (the upper bound of skeleton-driven maskers), MoveNet's, and none (for the whole-frame
// segmentation). Asserts the quality of the
// segmentation masker and of its union with the bounding volumes. Label: model.
//
// By default it generates one short sequence. To print the table of docs/evaluation/people-masks.md
// on other `hybridmap sim` sequences: HYBRIDMAP_MASK_SEQUENCES=dir1:dir2:... (colon-separated), and
// optionally HYBRIDMAP_MASKERS="name:key=value key=value;name2:..." (keys of
// people::PeopleMaskerOptions) to measure other variants; HYBRIDMAP_MASK_SOURCES=truth,movenet,none
// picks the skeleton sources. MoveNet's people are tracked and masked as `run` masks them (with
// the mask-only people and the lost tracks); HYBRIDMAP_MASK_DETECTION="key=value ..." (keys of
// people::SkeletonDetectorOptions), HYBRIDMAP_MASK_TRACKING="key=value ..." (of
// people::SkeletonTrackerOptions) and HYBRIDMAP_MASK_UNSEEN_S=seconds (`people.mask_unseen_s`)
// change that. HYBRIDMAP_MASK_VERBOSE=1 prints every frame; HYBRIDMAP_MASK_DUMP=dir writes every
// mask as dir/SOURCE/VARIANT/SEQUENCE-INDEX/frame-NNNNNN.mask.png (for a look, or
// `hybridmap eval-masks`).

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hybridmap/core/config.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/eval/mask_files.h"
#include "hybridmap/eval/mask_metrics.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/masker_variants.h"
#include "hybridmap/people/model_testing.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/people/tracker.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// Frames whose true mask has fewer pixels hold nobody (or a sliver) and are not scored.
constexpr size_t kMinTruthPixels = 50;

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Variant {
  std::string name;
  std::vector<std::string> overrides;  // of people::PeopleMaskerOptions
};

// The table's rows (docs/evaluation/people-masks.md); `checked` marks the ones the test asserts on,
// which are all that run without HYBRIDMAP_MASK_SEQUENCES.
struct TableVariant {
  Variant variant;
  bool checked = false;
};

const std::vector<std::string> kBodyVolumes = people::BodySizedVolumes();
const std::vector<std::string> kMiddleVolumes = people::MiddleVolumes();

std::vector<std::string> Join(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<TableVariant> TableVariants() {
  const std::string d = "dilation_px=3", people = "union_fallback_pieces=people",
                    frame = "segmentation.full_frame=true",
                    silhouettes = "union_of=segmentation,body_silhouettes";
  const std::string grabcut = "refine=grabcut", once = "refine_iterations=1";
  const std::string bp = "segmentation.model=blazepose", sf = "segmentation.model=selfie",
                    both = "segmentation.model=blazepose+selfie";
  auto share = [](const char* s) { return std::string("union_fallback_share=") + s; };
  return {
      {{"bounding volumes", {"type=bounding_volumes"}}, true},
      {{"bounding volumes, dilated", {"type=bounding_volumes", d}}},
      {{"body-sized volumes", Join({"type=bounding_volumes"}, kBodyVolumes)}},
      {{"segmentation blazepose", {"type=segmentation", bp}}, true},
      {{"segmentation blazepose, dilated", {"type=segmentation", bp, d}}},
      {{"segmentation selfie", {"type=segmentation", sf}}, true},
      {{"segmentation selfie, dilated", {"type=segmentation", sf, d}}},
      {{"segmentation blazepose+selfie", {"type=segmentation", both}}},
      {{"segmentation selfie + whole frame", {"type=segmentation", sf, frame}}, true},
      {{"segmentation blazepose+selfie + whole frame", {"type=segmentation", both, frame}}},
      {{"blazepose OR bounding volumes", {"type=union", bp}}},
      {{"blazepose, volumes fallback per person", {"type=union", bp, share("0.05"), people}}, true},
      {{"blazepose, body-sized volumes fallback per person",
        Join({"type=union", bp, share("0.3"), people}, kBodyVolumes)},
       true},
      {{"blazepose, body-sized volumes fallback per volume",
        Join({"type=union", bp, share("0.1")}, kBodyVolumes)},
       true},
      {{"blazepose+selfie + whole frame, body-sized volumes fallback per person",
        Join({"type=union", both, frame, share("0.3"), people}, kBodyVolumes)},
       true},
      {{"blazepose+selfie + whole frame, body-sized volumes fallback per volume",
        Join({"type=union", both, frame, share("0.2")}, kBodyVolumes)},
       true},
      {{"blazepose+selfie + whole frame, body-sized volumes fallback per volume, dilated",
        Join({"type=union", both, frame, share("0.2"), d}, kBodyVolumes)}},
      {{"body silhouettes", {"type=body_silhouettes"}}},
      {{"body silhouettes, dilated", {"type=body_silhouettes", d}}},
      {{"blazepose OR body silhouettes", {"type=union", bp, silhouettes}}},
      {{"blazepose, body-silhouette fallback", {"type=union", bp, silhouettes, share("0.5")}},
       true},
      {{"blazepose+selfie + whole frame OR body silhouettes",
        {"type=union", both, frame, silhouettes}}},
      {{"blazepose+selfie + whole frame, body-silhouette fallback",
        {"type=union", both, frame, silhouettes, share("0.5")}}},
      {{"blazepose+selfie + whole frame OR body silhouettes, GrabCut",
        {"type=union", both, frame, silhouettes, grabcut, once}}},
      {{"blazepose+selfie + whole frame OR body silhouettes OR middle volumes, GrabCut",
        Join({"type=union", both, frame, "union_of=segmentation,body_silhouettes,bounding_volumes",
              grabcut, once},
             kMiddleVolumes)},
       true},
      {{"depth volumes", {"type=depth_volumes"}}, true},
      {{"selfie + whole frame, GrabCut keeping the depth volumes",
        {"type=segmentation", sf, frame, grabcut, once, "refine_keep=depth_volumes"}},
       true},
  };
}

std::vector<Variant> Variants(bool table) {
  const char* env = std::getenv("HYBRIDMAP_MASKERS");
  if (env == nullptr || *env == 0) {
    std::vector<Variant> out;
    for (const TableVariant& v : TableVariants()) {
      if (table || v.checked) out.push_back(v.variant);
    }
    return out;
  }
  std::vector<Variant> out;
  for (const std::string& item : Split(env, ';')) {
    const size_t colon = item.find(':');
    Variant v;
    v.name = item.substr(0, colon);
    if (colon != std::string::npos) v.overrides = Split(item.substr(colon + 1), ' ');
    out.push_back(std::move(v));
  }
  return out;
}

struct Sequence {
  std::unique_ptr<FrameSource> source;
  nlohmann::json truth;  // skeletons.json
};

std::vector<people::Skeleton> TruthSkeletons(const nlohmann::json& frame) {
  std::vector<people::Skeleton> out;
  for (const auto& p : frame["people"]) {
    people::Skeleton s;
    s.keypoint_set = people::KeypointSetId::kCoco17;
    for (const auto& q : p["coco17"])
      s.points_world.emplace_back(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
    // A perfect detector's confidence: 1 where the keypoint is seen, 0 where it is hidden
    // (the bounding volumes use every keypoint; the segmentation's boxes the seen ones).
    for (const auto& v : p["coco17_visible"]) s.scores.push_back(v.get<bool>() ? 1.0f : 0.0f);
    out.push_back(std::move(s));
  }
  return out;
}

struct Row {
  MaskMetrics mean;    // per frame, per sequence, then over the sequences
  MaskMetrics pooled;  // over the pixels of all the scored frames
  double ms_per_frame = 0;
  size_t frames = 0;
};

class PeopleMasksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* model :
         {"blazepose-full.onnx", "selfie-segmentation.onnx", "movenet-multipose-256x192.onnx"}) {
      if (const std::string why = people::testing::MissingModel(people::DefaultModelDir() / model);
          !why.empty()) {
        GTEST_SKIP() << why;
      }
    }
    std::vector<fs::path> dirs;
    if (const char* env = std::getenv("HYBRIDMAP_MASK_SEQUENCES"); env != nullptr && *env) {
      for (const std::string& d : Split(env, ':')) dirs.emplace_back(d);
    } else {
      root_ =
          fs::temp_directory_path() / ("hybridmap_people_masks_test_" + std::to_string(getpid()));
      fs::remove_all(root_);
      sim::SimOptions sim;
      sim.seed = 2;
      sim.frames = 16;
      sim.fps = 2;
      sim.people = 2;
      sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
      sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
      ASSERT_TRUE(sim::WriteSimSequence(sim, root_).ok());
      dirs.push_back(root_);
    }
    for (const fs::path& dir : dirs) {
      auto source = OpenSequence(dir);
      ASSERT_TRUE(source.ok()) << source.status().ToString();
      std::ifstream file(dir / "skeletons.json");
      ASSERT_TRUE(file) << "no skeletons.json in " << dir;
      sequences_.push_back({std::move(*source), nlohmann::json::parse(file)});
    }
  }
  void TearDown() override {
    if (!root_.empty()) fs::remove_all(root_);
  }

  // The skeletons of every frame of every sequence from `source_name` ("truth" or "movenet").
  std::vector<std::vector<std::vector<people::Skeleton>>> Skeletons(const std::string& name) {
    std::unique_ptr<people::SkeletonDetector> detector;
    if (name == "none") {  // no skeletons (for maskers that segment the whole frame)
      std::vector<std::vector<std::vector<people::Skeleton>>> out;
      for (const Sequence& s : sequences_) out.emplace_back(s.source->size());
      return out;
    }
    if (name != "truth") {
      people::SkeletonDetectorOptions options;
      options.type = name;
      if (const char* env = std::getenv("HYBRIDMAP_MASK_DETECTION"); env != nullptr) {
        for (const std::string& o : Split(env, ' ')) {
          const Status st = config::ApplyOverride(o, &options);
          EXPECT_TRUE(st.ok()) << st.ToString();
        }
      }
      auto made = people::MakeSkeletonDetector(options);
      EXPECT_TRUE(made.ok()) << made.status().ToString();
      if (!made.ok()) return {};
      detector = std::move(*made);
    }
    std::vector<std::vector<std::vector<people::Skeleton>>> out;
    double unseen_s = PeopleOptions{}.mask_unseen_s;
    if (const char* env = std::getenv("HYBRIDMAP_MASK_UNSEEN_S")) unseen_s = std::atof(env);
    for (const Sequence& s : sequences_) {
      out.emplace_back();
      people::SkeletonTrackerOptions tracking;
      if (const char* env = std::getenv("HYBRIDMAP_MASK_TRACKING"); env != nullptr) {
        for (const std::string& o : Split(env, ' ')) {
          const Status st = config::ApplyOverride(o, &tracking);
          EXPECT_TRUE(st.ok()) << st.ToString();
        }
      }
      people::SkeletonTracker tracker(tracking);
      for (int i = 0; i < s.source->size(); ++i) {
        if (detector == nullptr) {
          out.back().push_back(TruthSkeletons(s.truth["frames"][i]));
          continue;
        }
        auto frame = s.source->Read(i);
        EXPECT_TRUE(frame.ok());
        people::DetectorFrame in;
        in.color = &frame->color;
        in.camera = frame->color_camera;
        in.world_from_camera = frame->world_from_camera;
        in.floor_known = true;
        if (frame->depth.has_value()) in.depth = &*frame->depth;
        auto found = detector->Detect(in);
        EXPECT_TRUE(found.ok()) << found.status().ToString();
        std::vector<people::Skeleton> skeletons;  // as `run` masks them
        if (found.ok()) {
          people::TrackPeople(std::move(*found), frame->timestamp_s,
                              frame->world_from_camera.translation(), unseen_s, &tracker,
                              &skeletons);
        }
        out.back().push_back(std::move(skeletons));
      }
    }
    return out;
  }

  Row Evaluate(const std::string& source, const Variant& variant,
               const std::vector<std::vector<std::vector<people::Skeleton>>>& skeletons) {
    const char* dump = std::getenv("HYBRIDMAP_MASK_DUMP");
    people::PeopleMaskerOptions options;
    for (const std::string& o : variant.overrides) {
      const Status st = config::ApplyOverride(o, &options);
      EXPECT_TRUE(st.ok()) << st.ToString();
    }
    auto masker = people::MakePeopleMasker(options);
    EXPECT_TRUE(masker.ok()) << masker.status().ToString();
    Row row;
    if (!masker.ok()) return row;
    MaskMetricsAccumulator over_sequences, pixels;
    double seconds = 0;
    size_t calls = 0;
    for (size_t q = 0; q < sequences_.size(); ++q) {
      MaskMetricsAccumulator frames;
      for (int i = 0; i < sequences_[q].source->size(); ++i) {
        auto frame = sequences_[q].source->Read(i);
        EXPECT_TRUE(frame.ok() && frame->people_mask.has_value());
        if (!frame.ok() || !frame->people_mask.has_value()) return row;
        frame->floor_known = true;  // `hybridmap sim`: world z up, the floor at z = 0
        const Stopwatch watch;
        auto mask = (*masker)->MakeMask(*frame, skeletons[q][static_cast<size_t>(i)]);
        seconds += watch.ElapsedS();
        ++calls;
        EXPECT_TRUE(mask.ok()) << mask.status().ToString();
        if (!mask.ok()) return row;
        if (dump != nullptr && *dump) {
          const fs::path dir = fs::path(dump) / source / variant.name / std::to_string(q);
          fs::create_directories(dir);
          EXPECT_TRUE(
              WriteMaskPng(dir / fmt::format("frame-{:06d}.mask.png", frame->index), *mask).ok());
        }
        auto m = CompareMasks(*mask, *frame->people_mask);
        EXPECT_TRUE(m.ok());
        if (m->truth_pixels < kMinTruthPixels) continue;
        if (std::getenv("HYBRIDMAP_MASK_VERBOSE") != nullptr) {
          std::printf(
              "  %s %s seq %zu frame %d: truth %zu px, mask %zu px, IoU %.3f, coverage "
              "%.3f\n",
              source.c_str(), variant.name.c_str(), q, frame->index, m->truth_pixels,
              m->estimate_pixels, m->iou, m->coverage);
        }
        frames.Add(*m);
        pixels.Add(*m);
      }
      if (frames.frames() == 0) continue;
      row.frames += frames.frames();
      MaskMetrics mean = frames.Mean();
      over_sequences.Add(mean);
    }
    row.mean = over_sequences.Mean();
    row.pooled = pixels.Pooled();
    row.ms_per_frame = 1e3 * seconds / std::max<size_t>(calls, 1);
    return row;
  }

  fs::path root_;
  std::vector<Sequence> sequences_;
};

TEST_F(PeopleMasksTest, SegmentationAndItsUnionCoverThePeople) {
  std::vector<std::string> sources{"truth", "movenet", "none"};
  if (const char* env = std::getenv("HYBRIDMAP_MASK_SOURCES"); env != nullptr && *env)
    sources = Split(env, ',');
  std::map<std::pair<std::string, std::string>, Row> rows;
  std::printf(
      "| skeletons | masker | IoU | F1 | coverage | ms / frame | frames | pooled IoU / "
      "coverage |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const std::string& source : sources) {
    const auto skeletons = Skeletons(source);
    ASSERT_EQ(skeletons.size(), sequences_.size());
    for (const Variant& v :
         Variants(/*table=*/std::getenv("HYBRIDMAP_MASK_SEQUENCES") != nullptr)) {
      const bool whole_frame = std::find(v.overrides.begin(), v.overrides.end(),
                                         "segmentation.full_frame=true") != v.overrides.end();
      if (source == "none" && !whole_frame) continue;  // nothing to mask without skeletons
      const Row r = Evaluate(source, v, skeletons);
      rows[{source, v.name}] = r;
      std::printf("| %s | %s | %.3f | %.3f | %.3f | %.1f | %zu | %.3f / %.3f |\n", source.c_str(),
                  v.name.c_str(), r.mean.iou, r.mean.f1, r.mean.coverage, r.ms_per_frame, r.frames,
                  r.pooled.iou, r.pooled.coverage);
      std::fflush(stdout);
    }
  }
  // Other maskers or sequences make it a measurement: the checks are for the default sequence.
  if (std::getenv("HYBRIDMAP_MASKERS") != nullptr || root_.empty()) return;
  auto at = [&](const std::string& source, const std::string& name) -> const MaskMetrics& {
    return rows[{source, name}].mean;
  };
  if (rows.count({"truth", "segmentation blazepose"}) == 0) return;
  // On true skeletons the segmentation is far tighter than the volumes; the fallbacks for the
  // people and limbs it misses raise its coverage and keep its IoU. The figures measured on the
  // default sequence (IoU, coverage) are in the comments.
  const MaskMetrics& volumes = at("truth", "bounding volumes");          // 0.442, 1.000
  const MaskMetrics& blazepose = at("truth", "segmentation blazepose");  // 0.851, 0.891
  const MaskMetrics& selfie = at("truth", "segmentation selfie");        // 0.834, 0.868
  const MaskMetrics& fallback =
      at("truth", "blazepose, volumes fallback per person");  // 0.838, 0.891
  EXPECT_GT(volumes.coverage, 0.97);
  EXPECT_GT(blazepose.iou, 0.78);
  EXPECT_GT(blazepose.coverage, 0.84);
  EXPECT_GT(blazepose.iou, volumes.iou + 0.3);
  EXPECT_GT(selfie.iou, 0.77);
  EXPECT_GT(selfie.coverage, 0.81);
  EXPECT_GE(fallback.coverage, blazepose.coverage);
  EXPECT_GT(fallback.iou, blazepose.iou - 0.02);
  const MaskMetrics& body =
      at("truth", "blazepose, body-sized volumes fallback per person");  // 0.871, 0.914
  const MaskMetrics& per_volume =
      at("truth", "blazepose, body-sized volumes fallback per volume");  // 0.869, 0.947
  EXPECT_GT(body.coverage, fallback.coverage + 0.01);
  EXPECT_GT(body.iou, blazepose.iou - 0.02);
  EXPECT_GT(per_volume.coverage, body.coverage + 0.02);
  EXPECT_GT(per_volume.iou, blazepose.iou - 0.05);
  const MaskMetrics& silhouettes =
      at("truth", "blazepose, body-silhouette fallback");  // 0.872, 0.913
  EXPECT_GT(silhouettes.coverage, blazepose.coverage + 0.01);
  EXPECT_GT(silhouettes.iou, blazepose.iou - 0.02);
  const MaskMetrics& best = at(  // 0.882, 0.989
      "truth", "blazepose+selfie + whole frame, body-sized volumes fallback per volume");
  EXPECT_GT(best.coverage, body.coverage);
  EXPECT_GT(best.coverage, 0.97);
  EXPECT_GT(best.iou, 0.8);
  // GrabCut on the OR of the crops, the whole frame, the silhouettes and the middle-sized
  // volumes: as much coverage, a tighter mask.
  const MaskMetrics& grabcut = at(  // 0.912, 0.996
      "truth", "blazepose+selfie + whole frame OR body silhouettes OR middle volumes, GrabCut");
  EXPECT_GT(grabcut.coverage, 0.985);
  EXPECT_GT(grabcut.iou, 0.87);
  EXPECT_GT(grabcut.iou, volumes.iou + 0.3);
  // The depth inside the volumes: what is behind or in front of a person is not masked. Alone
  // and kept through GrabCut on the selfie masks it meets the goal (coverage 0.99 at
  // IoU 0.78; the paper's Mask R-CNN: 0.986 / 0.769).
  const MaskMetrics& depth = at("truth", "depth volumes");  // 0.994, 0.996
  const MaskMetrics& kept =
      at("truth", "selfie + whole frame, GrabCut keeping the depth volumes");  // 0.977, 1.000
  EXPECT_GT(depth.coverage, 0.99);
  EXPECT_GT(depth.iou, 0.95);
  EXPECT_GT(kept.coverage, 0.99);
  EXPECT_GT(kept.iou, 0.93);
  if (rows.count({"movenet", "selfie + whole frame, GrabCut keeping the depth volumes"}) != 0) {
    // With MoveNet's people (and the ones it lost, where the tracker expects them) the depth
    // keeps the masks on the people: tighter and fuller than GrabCut on the loose union.
    const MaskMetrics& detected =
        at("movenet", "selfie + whole frame, GrabCut keeping the depth volumes");  // .922 .944
    const MaskMetrics& loose = at(                                                 // 0.827, 0.925
        "movenet", "blazepose+selfie + whole frame OR body silhouettes OR middle volumes, GrabCut");
    EXPECT_GT(detected.iou, loose.iou + 0.05);
    EXPECT_GT(detected.coverage, loose.coverage);
    EXPECT_GT(detected.coverage, 0.92);
  }
  // MoveNet misses people the crops then miss too; the whole frame finds them (and needs no
  // skeleton at all).
  if (rows.count({"movenet", "segmentation blazepose"}) != 0) {
    // Measured 0.749 on the test's own sequence (fixed: only the models' arithmetic on another
    // CPU moves it). Other sequences differ: with MoveNet's skeletons this row averages 0.600
    // (drone) and 0.692 (orbit) in docs/evaluation/people-masks.md, so the bound is for this one.
    EXPECT_GT(at("movenet", "segmentation blazepose").iou, 0.7);
    EXPECT_GT(at("movenet", "segmentation blazepose").iou, at("movenet", "bounding volumes").iou);
    EXPECT_GT(at("movenet", "segmentation selfie + whole frame").coverage,
              at("movenet", "segmentation selfie").coverage + 0.1);
  }
  if (rows.count({"none", "segmentation selfie + whole frame"}) != 0) {
    EXPECT_GT(at("none", "segmentation selfie + whole frame").iou, 0.5);
  }
}

// `hybridmap run` picks the masker by config (people.masker.*), keeps people.bounding_volumes.*
// where they were, and writes the masks that eval-masks scores.
TEST_F(PeopleMasksTest, RunUsesTheConfiguredMasker) {
  if (root_.empty()) GTEST_SKIP() << "the run check uses the default sequence";
  RunConfig run;
  for (const char* o :
       {"people.detector=movenet", "people.floor_known=true", "people_masks=skeletons",
        "people.write_masks=true", "people.masker.type=union",
        "people.masker.union_fallback_share=0.3",
        "people.masker.segmentation.model=blazepose+selfie",
        "people.masker.segmentation.full_frame=true", "people.bounding_volumes.torso_radius_m=0.2",
        "maps.use_octree=false", "picture.width_px=160", "picture.height_px=120"}) {
    const Status st = config::ApplyOverride(o, &run);
    ASSERT_TRUE(st.ok()) << st.ToString();
  }
  EXPECT_EQ(run.people.masker.bounding_volumes.torso_radius_m, 0.2);
  EXPECT_FALSE(
      config::ApplyOverride("people.masker.bounding_volumes.torso_radius_m=0.2", &run).ok())
      << "the volumes live at people.bounding_volumes";
  RunConfig bad = run;
  bad.people.masker.type = "mask_rcnn";
  auto refused = RunOffline(*sequences_[0].source, bad, root_ / "bad");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("mask_rcnn"), std::string::npos);

  auto result = RunOffline(*sequences_[0].source, run, root_ / "out");
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  std::ifstream metrics_file(root_ / "out" / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(metrics_file);
  EXPECT_EQ(metrics["people_masker"], "union");
  EXPECT_TRUE(metrics["timings_ms"].contains("people_mask"));
  auto masks = EvaluateMaskFolders(root_.string(), (root_ / "out" / "masks").string());
  ASSERT_TRUE(masks.ok()) << masks.status().ToString();
  std::printf("run with the union masker on MoveNet skeletons: coverage %.3f, IoU %.3f\n",
              masks->mean.coverage, masks->mean.iou);
  EXPECT_GT(masks->mean.coverage, 0.6);
  EXPECT_GT(masks->mean.iou, 0.5);
  // The written config reads back.
  RunConfig again;
  ASSERT_TRUE(config::LoadFile((root_ / "out" / "config.yaml").string(), &again).ok());
  EXPECT_EQ(again.people.masker.segmentation.model, "blazepose+selfie");
  EXPECT_EQ(again.people.masker.bounding_volumes.torso_radius_m, 0.2);
}

}  // namespace
}  // namespace hybridmap
