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

std::string DescribePresets() {
  std::string out;
  for (const Preset& p : Presets()) {
    std::istringstream text(p.yaml);
    std::string first;
    std::getline(text, first);
    if (first.rfind("# ", 0) == 0) first = first.substr(2);
    out += "  " + std::string(p.name) + "\n      " + first + "\n";
  }
  return out;
}

}  // namespace hybridmap
