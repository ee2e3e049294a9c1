#include "config_reference.h"

#include "hybridmap/core/config.h"
#include "hybridmap/server/detector_service.h"
#include "hybridmap/server/image_detection.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/presets.h"
#include "hybridmap/sim/simulator.h"
#include "hybridmap/tracking/sequence_tracking.h"

namespace hybridmap {

std::string ConfigReference() {
  const std::set<std::string> pipeline = config::TopLevelNames(PipelineOptions());
  std::string out =
      "# Configuration reference\n\n"
      "Generated from the options' declarations by `hybridmap config --reference` (a test fails "
      "when this file is stale: remake it with `build/hybridmap config --reference > "
      "docs/config.md`).\n\n"
      "Every command reads its keys in this order, each over the one before: the defaults, "
      "`--preset NAME` (`run`, `serve`), `--config FILE` (YAML, nested sections), each "
      "`--set key=value` in order, then the command's own flags (`--frames`, `--port`, ...). "
      "An unknown key, a value of the wrong type, a choice not listed or a number out of its "
      "range is an error that names the key. `build/hybridmap config --for run|serve [...]` "
      "prints the config those would give, as YAML. Guidance on what to set: "
      "[usage.md](usage.md).\n\n"
      "## Presets (`--preset NAME`, `run` and `serve`)\n\n"
      "The files are in `config/presets/` and compiled into the program.\n\n"
      "| preset | what it is for |\n|---|---|\n";
  for (const Preset& p : Presets())
    out += "| `" + std::string(p.name) + "` | " + PresetSummary(p) + " |\n";
  out += "\n## The pipeline (`run` and `serve`: the same keys)\n\n" +
         config::DescribeMarkdown(PipelineOptions());
  out += "\n## `hybridmap run`'s own keys\n\n" + config::DescribeMarkdown(RunConfig(), pipeline);
  out +=
      "\n## `hybridmap serve`'s own keys\n\nA gravity-aligned client's session has "
      "`people.floor_known` set. Keys that need the whole sequence "
      "(`people_masks = sequence`, `people.detector = ground_truth`, "
      "`people.free_space_two_pass`, `people.write_masks`) are refused by name.\n\n" +
      config::DescribeMarkdown(ServeConfig(), pipeline);
  out += "\nKeys `serve` had before it shared `run`'s fail with an error that names the new key:";
  for (const config::RenamedKey& r : ServeConfig::RenamedKeys())
    out += std::string(" `") + r.old_key + "` -> `" + r.new_key + "`;";
  out.back() = '.';
  out += "\n\n## `hybridmap detect-serve`\n\n" + config::DescribeMarkdown(DetectorServiceConfig());
  out += "\n## `hybridmap detect`\n\n" + config::DescribeMarkdown(ImageDetectionOptions());
  out +=
      "\n## `hybridmap track` (and `run --poses track`)\n\n`track` takes them with `--config` "
      "and `--set`, `run` with `--track-config` and `--track-set`.\n\n" +
      config::DescribeMarkdown(tracking::SequenceTrackingOptions());
  out += "\n## `hybridmap sim`\n\n" + config::DescribeMarkdown(sim::SimOptions());
  return out;
}

}  // namespace hybridmap
