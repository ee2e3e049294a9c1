#pragma once
/// Writing files so that a failure (a full disk, a killed process) never leaves a truncated or
/// mixed set behind: every writer of the project goes through WriteFileBytes, outputs that stand
/// alone through WriteFileAtomic, and the files of one save (a map set's mesh, octree, picture
/// and metrics) through an OutputSet.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// File names in natural order: runs of digits compare by value ("frame-9" before
/// "frame-10"), the rest byte by byte; how image folders are ordered.
bool NaturalNameLess(const std::string& a, const std::string& b);

/// Writes `bytes` to `path` (replacing it), checking every step: an error names the file and
/// the system's reason (e.g. "No space left on device"). A failure may leave `path` partly
/// written; use WriteFileAtomic or an OutputSet where that matters.
Status WriteFileBytes(const std::filesystem::path& path, std::string_view bytes);

/// Writes `bytes` to a temporary file beside `path`, flushes it to the disk (fsync), then renames
/// it over `path`: `path` holds either its previous content or all of `bytes`, never a part.
Status WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

/// Flushes a written file's content to the disk (fsync).
Status SyncFile(const std::filesystem::path& path);

/// The files of one save, written together or not at all. Writers write into staging() (a
/// folder inside the directory); Commit() flushes every staged file to the disk, renames each
/// over its namesake in the directory, then writes manifest.json last: the names and sizes of
/// the files of the set, so that a reader can tell a complete set. A save that fails before
/// Commit, or whose Commit fails while flushing, leaves the directory's previous set as it was;
/// the staging folder is removed when the OutputSet goes.
class OutputSet {
 public:
  /// Creates `directory` when needed and a fresh staging folder in it.
  static StatusOr<OutputSet> Begin(const std::filesystem::path& directory);
  OutputSet(OutputSet&& other) noexcept;
  OutputSet& operator=(OutputSet&&) = delete;
  OutputSet(const OutputSet&) = delete;
  ~OutputSet();

  const std::filesystem::path& directory() const { return directory_; }
  /// Where this save's files are written.
  const std::filesystem::path& staging() const { return staging_; }
  /// Moves the staged files into the directory, then writes manifest.json (every file's name and
  /// size, and the time of the save). Returns the names moved, sorted.
  StatusOr<std::vector<std::string>> Commit();

  /// The manifest's name.
  static constexpr const char* kManifest = "manifest.json";

 private:
  OutputSet(std::filesystem::path directory, std::filesystem::path staging);
  std::filesystem::path directory_, staging_;
  bool done_ = false;
};

}  // namespace hybridmap
