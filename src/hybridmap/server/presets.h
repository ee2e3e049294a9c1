#pragma once
/// Presets: named settings of the pipeline's keys (config/presets/NAME.yaml, compiled into the
/// program), for `--preset NAME` of `run` and `serve`. A preset is applied first; the config
/// file, then --set overrides and the command's own flags go over it.

#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

struct Preset {
  const char* name;
  const char* yaml;  // the file's text, its first comment lines saying what it is for
};

/// Every preset, by name.
const std::vector<Preset>& Presets();

/// The preset `name`, or NotFound listing the presets there are.
StatusOr<Preset> FindPreset(std::string_view name);

/// What a preset is for: its leading comment lines joined, without its "NAME: ".
std::string PresetSummary(const Preset& preset);

/// "  NAME" and its summary per preset, for --help.
std::string DescribePresets();

/// Applies the preset `name` to `options` (its keys only; the rest keep their values).
template <typename T>
Status ApplyPreset(std::string_view name, T* options) {
  HM_ASSIGN_OR_RETURN(const Preset preset, FindPreset(name));
  YAML::Node node;
  try {
    node = YAML::Load(preset.yaml);
  } catch (const YAML::Exception& e) {
    return InternalError("preset '" + std::string(name) + "' is not valid YAML: " + e.what());
  }
  return config::FromYaml(node, options, "preset '" + std::string(name) + "'");
}

/// A command's config in order: the preset `preset` (none when empty), the YAML file `path`
/// (none when empty), then each `key=value` of `overrides` (config::LoadFileAndOverrides).
template <typename T>
Status LoadPresetFileAndOverrides(std::string_view preset, const std::string& path,
                                  const std::vector<std::string>& overrides, T* options) {
  if (!preset.empty()) HM_RETURN_IF_ERROR(ApplyPreset(preset, options));
  return config::LoadFileAndOverrides(path, overrides, options);
}

}  // namespace hybridmap
