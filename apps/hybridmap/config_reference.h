#pragma once
// docs/config.md, made from the options' declarations: every key of every command with its
// default, its meaning and its declared choices or range, and the presets.

#include <string>

namespace hybridmap {

std::string ConfigReference();

}  // namespace hybridmap
