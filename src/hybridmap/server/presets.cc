#include "hybridmap/server/presets.h"

#include <sstream>

namespace hybridmap {

StatusOr<Preset> FindPreset(std::string_view name) {
  std::string names;
  for (const Preset& p : Presets()) {
    if (p.name == name) return p;
    names += (names.empty() ? "" : ", ") + std::string(p.name);
  }
  return NotFoundError("no preset '" + std::string(name) + "' (presets: " + names + ")");
}

std::string PresetSummary(const Preset& preset) {
  std::istringstream text(preset.yaml);
  std::string line, summary;
  while (std::getline(text, line) && line.rfind('#', 0) == 0) {
    line = line.substr(line.rfind("# ", 0) == 0 ? 2 : 1);
    summary += (summary.empty() ? "" : " ") + line;
  }
  const std::string prefix = std::string(preset.name) + ": ";
  if (summary.rfind(prefix, 0) == 0) summary = summary.substr(prefix.size());
  return summary;
}

std::string DescribePresets() {
  std::string out;
  for (const Preset& p : Presets())
    out += "  " + std::string(p.name) + "\n      " + PresetSummary(p) + "\n";
  return out;
}

}  // namespace hybridmap
