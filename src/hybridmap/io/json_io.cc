#include "hybridmap/io/json_io.h"

#include <algorithm>
#include <fstream>
#include <string>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {

Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value, int indent) {
  std::string text;
  try {
    // Text that is not UTF-8 (a client's name, say) is replaced, not a failure.
    text = value.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgumentError("cannot serialise JSON for '" + path.string() + "': " + e.what());
  }
  text += '\n';
  return WriteFileAtomic(path, text);
}

StatusOr<nlohmann::json> ParseJson(std::string_view text, std::string_view source) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based position of the offending byte.
    const size_t offset = e.byte > 0 ? std::min<size_t>(e.byte - 1, text.size()) : 0;
    int line = 1;
    size_t line_start = 0;
    for (size_t i = 0; i < offset; ++i) {
      if (text[i] == '\n') {
        ++line;
        line_start = i + 1;
      }
    }
    const size_t column = offset - line_start + 1;
    return DataLossError(std::string(source) + ":" + std::to_string(line) + ":" +
                         std::to_string(column) + ": JSON parse error: " + e.what());
  } catch (const nlohmann::json::exception& e) {
    return DataLossError(std::string(source) + ": JSON error: " + e.what());
  }
}

StatusOr<nlohmann::json> ReadJsonFile(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string text, io_internal::ReadTextFile(path));
  return ParseJson(text, path.string());
}

}  // namespace hybridmap
