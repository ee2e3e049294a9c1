#pragma once
// Running the `hybridmap` program from the end-to-end tests: its exit status and everything it
// printed, and fresh temporary folders.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace hybridmap::testing {

struct Result {
  int exit_code;
  std::string output;  // stdout and stderr
};

/// Runs `hybridmap ARGS` (HYBRIDMAP_BINARY) through the shell.
inline Result RunHybridmap(const std::string& args) {
  const std::string command = std::string(HYBRIDMAP_BINARY) + " " + args + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) out += buf.data();
  const int status = pclose(pipe);
  return {WEXITSTATUS(status), out};
}

/// A temporary path unique to this process (removed if it existed; not created).
inline std::filesystem::path TempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    (prefix + "_" + name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

}  // namespace hybridmap::testing
