// hybridmap eval-depth: depth metrics of estimated depth images against a sequence's own depth.

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap {
namespace {

struct EvalDepthArgs {
  std::string input;
  std::string format = "auto";
  std::string estimate;
  std::string output;
  DepthMetricsOptions metrics;
  bool per_frame = false;
};

StatusOr<std::string> EvaluateDepth(const EvalDepthArgs& args) {
  HM_ASSIGN_OR_RETURN(const SequenceFormat format, ParseSequenceFormat(args.format));
  HM_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, OpenSequence(args.input, format));
  if (!source->has_depth()) {
    return FailedPreconditionError("sequence '" + args.input + "' has no ground-truth depth");
  }
  if (!std::filesystem::is_directory(args.estimate)) {
    return NotFoundError("estimate folder '" + args.estimate + "' does not exist");
  }
  DepthMetricsAccumulator acc(args.metrics);
  nlohmann::json frames = nlohmann::json::array();
  int skipped = 0;
  for (int i = 0; i < source->size(); ++i) {
    HM_ASSIGN_OR_RETURN(const Frame frame, source->Read(i));
    const std::filesystem::path path =
        std::filesystem::path(args.estimate) / fmt::format("frame-{:06d}.depth.png", frame.index);
    if (!std::filesystem::exists(path) || !frame.depth.has_value()) {
      ++skipped;
      continue;
    }
    HM_ASSIGN_OR_RETURN(const DepthImage estimate, ReadDepthPng(path));
    const DepthMetrics m = acc.Add(estimate, *frame.depth);
    if (args.per_frame) {
      nlohmann::json j = nlohmann::json::parse(ToJson(m));
      j["frame"] = frame.index;
      frames.push_back(j);
    }
  }
  if (acc.frames() == 0) {
    return NotFoundError("no frame-NNNNNN.depth.png in '" + args.estimate +
                         "' matches a frame of '" + args.input + "'");
  }
  nlohmann::json out = nlohmann::json::parse(ToJson(acc.Total()));
  out["frames"] = acc.frames();
  out["frames_skipped"] = skipped;
  if (args.per_frame) out["per_frame"] = frames;
  return out.dump(2);
}

}  // namespace

void AddEvalDepthCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "eval-depth",
      "Depth metrics (abs-rel, abs, sq-rel, RMSE, delta < 1.25^k, valid fraction) of estimated "
      "depth images (frame-NNNNNN.depth.png, as `run --set write_depth=true` writes) against a "
      "sequence's depth, per sequence (pixel-pooled) and optionally per frame (JSON on stdout)");
  auto args = std::make_shared<EvalDepthArgs>();
  cmd->add_option("--input,-i", args->input, "sequence folder with ground-truth depth")->required();
  cmd->add_option("--format", args->format, "sequence layout: auto, hybridmap, tum, scannet, dvmvs")
      ->capture_default_str();
  cmd->add_option("--estimate,-e", args->estimate, "folder of estimated depth PNGs")->required();
  cmd->add_option("--min-depth", args->metrics.min_depth_m, "ground truth below is ignored (m)")
      ->capture_default_str();
  cmd->add_option("--max-depth", args->metrics.max_depth_m, "ground truth beyond is ignored (m)")
      ->capture_default_str();
  cmd->add_flag("--per-frame", args->per_frame, "also list the metrics of every frame");
  cmd->add_option("--output,-o", args->output, "also write the JSON to this file");
  cmd->callback([args, exit_code] {
    StatusOr<std::string> json = EvaluateDepth(*args);
    if (!json.ok()) {
      *exit_code = Fail(json.status());
      return;
    }
    std::cout << *json << std::endl;
    if (!args->output.empty()) {
      std::ofstream f(args->output);
      f << *json << "\n";
      if (!f) {
        *exit_code = Fail(IoError("cannot write '" + args->output + "'"));
        return;
      }
    }
    *exit_code = 0;
  });
}

}  // namespace hybridmap
