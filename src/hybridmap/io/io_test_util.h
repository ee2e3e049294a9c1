#pragma once
/// Test-only helpers of the io tests: a temporary folder removed on destruction, small files.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>

namespace hybridmap::testing {

/// A fresh, uniquely named folder under the system temp dir; deleted with its contents.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = std::filesystem::temp_directory_path() /
            ("hybridmap_io_test_" + std::to_string(::getpid()) + "_" + std::to_string(now) + "_" +
             std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline void WriteFile(const std::filesystem::path& path, const std::string& content) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << content;
  ASSERT_TRUE(out.good()) << path;
}

inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline std::filesystem::path SourceDir() { return HYBRIDMAP_SOURCE_DIR; }

/// A full disk, for this process: while it lives, no file can grow past `bytes` (RLIMIT_FSIZE;
/// a write past it fails with EFBIG, "File too large", as one on a full disk fails with ENOSPC).
class ScopedFileSizeLimit {
 public:
  explicit ScopedFileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &previous_);
    previous_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = previous_;
    limit.rlim_cur = bytes;
    EXPECT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  }
  ~ScopedFileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &previous_);
    std::signal(SIGXFSZ, previous_handler_);
  }
  ScopedFileSizeLimit(const ScopedFileSizeLimit&) = delete;
  ScopedFileSizeLimit& operator=(const ScopedFileSizeLimit&) = delete;

 private:
  rlimit previous_{};
  void (*previous_handler_)(int) = SIG_DFL;
};

}  // namespace hybridmap::testing

/// Expects `status_expr` (a Status) to fail with a message containing `needle`.
#define HM_EXPECT_ERROR_CONTAINS(status_expr, needle)                               \
  do {                                                                              \
    const ::hybridmap::Status hm_s_ = (status_expr);                                \
    EXPECT_FALSE(hm_s_.ok());                                                       \
    EXPECT_NE(hm_s_.message().find(needle), std::string::npos)                      \
        << "message: " << hm_s_.message() << "\nexpected to contain: " << (needle); \
  } while (false)
