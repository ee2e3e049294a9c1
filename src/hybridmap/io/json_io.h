#pragma once
/// Reading and writing JSON files (nlohmann::json). Errors name the file and, for parse errors,
/// the line and column; no exception leaves these functions.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string_view>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// Writes `value` pretty-printed with `indent` spaces (and a final newline), atomically
/// (WriteFileAtomic: the file holds the old value or the new, never a part).
Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value,
                     int indent = 2);

/// Reads and parses a JSON file. NotFound when missing; DataLoss naming
/// "path:line:column" when it does not parse.
StatusOr<nlohmann::json> ReadJsonFile(const std::filesystem::path& path);

/// Parses JSON text; `source` names it in errors (a file name or "request body").
StatusOr<nlohmann::json> ParseJson(std::string_view text, std::string_view source);

}  // namespace hybridmap
