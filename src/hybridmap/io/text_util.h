#pragma once
/// Internal helpers of the io module for small text files (poses, intrinsics, lists). Not part of
/// the public API.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::io_internal {

/// The whole file as bytes. NotFound when it does not exist, IoError when it cannot be read.
StatusOr<std::string> ReadTextFile(const std::filesystem::path& path);

/// Splits into lines at "\n", "\r\n" or a lone "\r". The line terminators are not included; a
/// final line without a terminator is kept; an empty trailing line is not produced.
std::vector<std::string_view> SplitLines(std::string_view text);

/// Splits at spaces and tabs (and any other ASCII whitespace), dropping empty tokens.
std::vector<std::string_view> SplitWhitespace(std::string_view line);

/// Parses one number (accepts a leading '+', "inf", "-inf", "nan"). False when the whole token is
/// not a number.
bool ParseDouble(std::string_view token, double* value);
bool ParseInt(std::string_view token, long long* value);

/// Parses every whitespace-separated token of `line` as a number; the error names
/// `path`:`line_number` and the offending token.
StatusOr<std::vector<double>> ParseNumberLine(std::string_view line,
                                              const std::filesystem::path& path, int line_number);

/// Reads exactly `count` numbers spread over any number of lines (any line ending). Errors name
/// the file and line for a bad token, a missing number or trailing content.
StatusOr<std::vector<double>> ReadNumbers(const std::filesystem::path& path, int count);

/// A row-major 4x4 (16 numbers) or 3x3 (9 numbers) matrix file.
StatusOr<Eigen::Matrix4d> ReadMatrix4File(const std::filesystem::path& path);
StatusOr<Eigen::Matrix3d> ReadMatrix3File(const std::filesystem::path& path);

/// "'path'" for error messages.
std::string Quoted(const std::filesystem::path& path);

/// True when every entry is finite.
bool AllFinite(const Eigen::Matrix4d& m);

}  // namespace hybridmap::io_internal
