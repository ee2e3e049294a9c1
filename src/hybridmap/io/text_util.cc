#include "hybridmap/io/text_util.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <system_error>

namespace hybridmap::io_internal {

std::string Quoted(const std::filesystem::path& path) {
  std::string s = "'";
  s += path.string();
  s += '\'';
  return s;
}

StatusOr<std::string> ReadTextFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return NotFoundError("file " + Quoted(path) + " does not exist");
  }
  if (std::filesystem::is_directory(path, ec)) {
    return InvalidArgumentError(Quoted(path) + " is a directory, expected a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open " + Quoted(path) + " for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return IoError("error while reading " + Quoted(path));
  return buffer.str();
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == '\n' || c == '\r') {
      lines.push_back(text.substr(start, i - start));
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      ++i;
      start = i;
    } else {
      ++i;
    }
  }
  if (start < text.size()) lines.push_back(text.substr(start));
  return lines;
}

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

bool ParseDouble(std::string_view token, double* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

bool ParseInt(std::string_view token, long long* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

StatusOr<std::vector<double>> ParseNumberLine(std::string_view line,
                                              const std::filesystem::path& path, int line_number) {
  std::vector<double> values;
  for (const std::string_view token : SplitWhitespace(line)) {
    double v = 0;
    if (!ParseDouble(token, &v)) {
      return DataLossError(path.string() + ":" + std::to_string(line_number) + ": cannot parse '" +
                           std::string(token) + "' as a number");
    }
    values.push_back(v);
  }
  return values;
}

StatusOr<std::vector<double>> ReadNumbers(const std::filesystem::path& path, int count) {
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  const std::vector<std::string_view> lines = SplitLines(text);
  std::vector<double> values;
  values.reserve(count);
  int last_line = 0;
  for (size_t l = 0; l < lines.size(); ++l) {
    const int line_number = static_cast<int>(l) + 1;
    HM_ASSIGN_OR_RETURN(const std::vector<double> row,
                        ParseNumberLine(lines[l], path, line_number));
    if (row.empty()) continue;
    if (static_cast<int>(values.size() + row.size()) > count) {
      return DataLossError(path.string() + ":" + std::to_string(line_number) +
                           ": more than the expected " + std::to_string(count) + " numbers");
    }
    values.insert(values.end(), row.begin(), row.end());
    last_line = line_number;
  }
  if (static_cast<int>(values.size()) != count) {
    return DataLossError(path.string() + ":" + std::to_string(last_line) + ": expected " +
                         std::to_string(count) + " numbers, found " +
                         std::to_string(values.size()));
  }
  return values;
}

StatusOr<Eigen::Matrix4d> ReadMatrix4File(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const std::vector<double> v, ReadNumbers(path, 16));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  }
  return m;
}

StatusOr<Eigen::Matrix3d> ReadMatrix3File(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const std::vector<double> v, ReadNumbers(path, 9));
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = v[r * 3 + c];
  }
  return m;
}

bool AllFinite(const Eigen::Matrix4d& m) {
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(m.data()[i])) return false;
  }
  return true;
}

}  // namespace hybridmap::io_internal
