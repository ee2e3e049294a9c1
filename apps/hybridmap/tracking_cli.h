#pragma once
// The camera tracking shared by `hybridmap track` and `hybridmap run --poses track`: its
// options on the command line, and a sequence through the tracker with progress.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/tracking/sequence_tracking.h"

namespace hybridmap {

/// The input layout and what frames without poses need (a calibration, their times).
struct InputArgs {
  std::string format = "auto";
  UnposedInputOptions unposed;
};

/// Adds --format, --calib, --timestamps and --fps.
void AddInputOptions(CLI::App* cmd, InputArgs* args);

/// Opens `input` as those options say.
StatusOr<std::unique_ptr<FrameSource>> OpenInput(const std::string& input, const InputArgs& args);

struct TrackingArgs {
  std::string altitude;     // file; empty: the input's altitude.csv when it has one
  std::string scale;        // fit, paper, none (empty: the config's)
  std::string config_file;  // YAML of SequenceTrackingOptions
  std::vector<std::string> overrides;
  std::string align_to;       // a reference trajectory: Sim(3)-align the poses to it
  std::string exclude_masks;  // folder of frame-%06d.mask.png: no features there
};

/// Adds --altitude, --scale, --align-to and the config options, the latter named with
/// `prefix` ("" for `track`: --config/--set; "track-" for `run`: --track-config/--track-set).
void AddTrackingOptions(CLI::App* cmd, TrackingArgs* args, const std::string& prefix);

/// Tracks `source` (progress on stderr unless `quiet`), scales it with the altitude, and with
/// --align-to aligns it to the reference; logs what it did.
StatusOr<tracking::SequenceTracking> TrackForCli(const FrameSource& source,
                                                 const std::filesystem::path& input,
                                                 const TrackingArgs& args, bool quiet);

/// One line on how tracking went: frames tracked and lost, the scale.
std::string TrackingSummary(const tracking::SequenceTracking& tracking);

}  // namespace hybridmap
