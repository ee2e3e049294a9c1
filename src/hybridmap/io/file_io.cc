#include "hybridmap/io/file_io.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>

#include "hybridmap/io/text_util.h"

namespace hybridmap {

bool NaturalNameLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) &&
        std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      const std::string da = a.substr(i, ie - i), db = b.substr(j, je - j);
      const std::string ta = da.substr(std::min(da.find_first_not_of('0'), da.size() - 1));
      const std::string tb = db.substr(std::min(db.find_first_not_of('0'), db.size() - 1));
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = ie, j = je;
      continue;
    }
    if (a[i] != b[j]) return a[i] < b[j];
    ++i, ++j;
  }
  return a.size() - i < b.size() - j;
}

namespace fs = std::filesystem;
using io_internal::Quoted;

namespace {

std::atomic<std::uint64_t> g_temporary_counter{0};

/// A name no other writer of this process or another uses at the same time.
std::string UniqueSuffix() {
  return fmt::format("{}-{}", static_cast<long>(getpid()), g_temporary_counter++);
}

Status ErrnoError(const std::string& what, const fs::path& path) {
  return IoError(fmt::format("{} {}: {}", what, Quoted(path), std::strerror(errno)));
}

/// Writes all of `bytes` to the open `fd`, then (with `sync`) flushes it and closes it.
Status WriteAndClose(int fd, const fs::path& path, std::string_view bytes, bool sync) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      const Status s = ErrnoError("error while writing", path);
      close(fd);
      return s;
    }
    done += static_cast<size_t>(n);
  }
  if (sync && fsync(fd) != 0) {
    const Status s = ErrnoError("cannot flush", path);
    close(fd);
    return s;
  }
  if (close(fd) != 0) return ErrnoError("error while closing", path);
  return Status::Ok();
}

Status WriteFile(const fs::path& path, std::string_view bytes, bool sync) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ErrnoError("cannot open for writing", path);
  return WriteAndClose(fd, path, bytes, sync);
}

/// Makes a rename or a new file in `dir` durable (best effort: not every file system can).
void SyncDirectory(const fs::path& dir) {
  const int fd = open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)fsync(fd);
  close(fd);
}

}  // namespace

Status WriteFileBytes(const fs::path& path, std::string_view bytes) {
  return WriteFile(path, bytes, false);
}

Status SyncFile(const fs::path& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ErrnoError("cannot open", path);
  if (fsync(fd) != 0) {
    const Status s = ErrnoError("cannot flush", path);
    close(fd);
    return s;
  }
  close(fd);
  return Status::Ok();
}

Status WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  fs::path temporary = path;
  temporary += ".tmp-" + UniqueSuffix();
  if (Status s = WriteFile(temporary, bytes, true); !s.ok()) {
    std::error_code ec;
    fs::remove(temporary, ec);
    return s.WithContext("writing " + Quoted(path));
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const Status s = ErrnoError("cannot rename the new file over", path);
    std::error_code ec;
    fs::remove(temporary, ec);
    return s;
  }
  SyncDirectory(path.parent_path());
  return Status::Ok();
}

OutputSet::OutputSet(fs::path directory, fs::path staging)
    : directory_(std::move(directory)), staging_(std::move(staging)) {}

OutputSet::OutputSet(OutputSet&& other) noexcept
    : directory_(std::move(other.directory_)),
      staging_(std::move(other.staging_)),
      done_(other.done_) {
  other.done_ = true;
}

OutputSet::~OutputSet() {
  if (done_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

StatusOr<OutputSet> OutputSet::Begin(const fs::path& directory) {
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec)
    return IoError("cannot create output directory " + Quoted(directory) + ": " + ec.message());
  // The staging folders of saves that never finished (a killed process) go first.
  const std::string own = fmt::format(".saving-{}-", static_cast<long>(getpid()));
  for (const fs::directory_entry& e : fs::directory_iterator(directory, ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with(".saving-") && !name.starts_with(own)) {
      std::error_code ignored;
      fs::remove_all(e.path(), ignored);
    }
  }
  const fs::path staging = directory / (".saving-" + UniqueSuffix());
  fs::create_directory(staging, ec);
  if (ec) return IoError("cannot create " + Quoted(staging) + ": " + ec.message());
  return OutputSet(directory, staging);
}

StatusOr<std::vector<std::string>> OutputSet::Commit() {
  if (done_)
    return FailedPreconditionError("the output set of " + Quoted(directory_) + " was committed");
  std::vector<std::string> names;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(staging_, ec)) {
    if (!e.is_regular_file()) {
      return InternalError("the staging folder " + Quoted(staging_) + " holds " +
                           Quoted(e.path().filename()) + ", which is not a file");
    }
    names.push_back(e.path().filename().string());
  }
  if (ec) return IoError("cannot list " + Quoted(staging_) + ": " + ec.message());
  std::sort(names.begin(), names.end());
  nlohmann::json files = nlohmann::json::array();
  // Everything on the disk first: a failure here leaves the previous set untouched.
  for (const std::string& name : names) {
    HM_RETURN_IF_ERROR(SyncFile(staging_ / name));
    files.push_back({{"name", name}, {"bytes", fs::file_size(staging_ / name, ec)}});
  }
  // The previous manifest goes before the first file is replaced: a set without a manifest is
  // one being replaced.
  fs::remove(directory_ / kManifest, ec);
  for (const std::string& name : names) {
    if (std::rename((staging_ / name).c_str(), (directory_ / name).c_str()) != 0)
      return ErrnoError("cannot move the new file into place:", directory_ / name);
  }
  SyncDirectory(directory_);
  const auto now = std::chrono::system_clock::now();
  const nlohmann::json manifest = {
      {"files", files},
      {"saved_at_unix_s", std::chrono::duration<double>(now.time_since_epoch()).count()}};
  HM_RETURN_IF_ERROR(WriteFileAtomic(directory_ / kManifest, manifest.dump(2) + "\n"));
  done_ = true;
  fs::remove_all(staging_, ec);
  return names;
}

}  // namespace hybridmap
