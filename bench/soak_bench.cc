// Soak bench: an in-process mapping server (wait mode, the sessions' outputs saved as in `serve`)
// and N clients that replay a sequence over loopback again and again, each replay a session,
// for a given time. Every minute, and at the end, it prints the sessions finished, the frames
// sent, fused, dropped and rejected, and this process's memory (VmRSS) and threads; the goal is
// nothing lost in wait mode, memory at the end within 1.5x of memory after the first minute, and
// threads constant.
//
//   build/bench/soak_bench [--input DIR] [--minutes M] [--clients N] [--frames F]
//                          [--output DIR] [--set key=value ...]
//
// The process holds the server and its clients; the clients read the sequence's frames from the
// disk one at a time, so the memory is the server's.

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/client/replay.h"
#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/server/mapping_server.h"

namespace hm = hybridmap;
using Clock = std::chrono::steady_clock;

namespace {

// A field of /proc/self/status ("VmRSS:" in kB, "Threads:").
long ProcStatus(const char* field) {
  std::ifstream status("/proc/self/status");
  std::string line;
  const std::string key = field;
  while (std::getline(status, line)) {
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + key.size());
  }
  return -1;
}

struct Totals {
  std::atomic<long> sessions{0}, sent{0}, fused{0}, dropped{0}, rejected{0}, failed{0};
};

void PrintRow(double minutes, const Totals& t, const hm::MappingServer& server) {
  std::printf("| %6.1f | %8ld | %8ld | %8ld | %7ld | %8ld | %6zu | %8.1f | %7ld |\n", minutes,
              t.sessions.load(), t.sent.load(), t.fused.load(), t.dropped.load(), t.rejected.load(),
              server.LiveSessions(), ProcStatus("VmRSS:") / 1024.0, ProcStatus("Threads:"));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string input = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset";
  double minutes = 5;
  int clients = 3;
  int frames = 0;
  std::string output = "out/soak";
  std::vector<std::string> overrides;
  const char* usage =
      "usage: soak_bench [--input DIR] [--minutes M] [--clients N] [--frames F] [--output DIR] "
      "[--set key=value ...]\n";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s", usage);
      return 2;
    }
    const char* v = argv[++i];
    if (a == "--input") {
      input = v;
    } else if (a == "--minutes") {
      minutes = std::atof(v);
    } else if (a == "--clients") {
      clients = std::atoi(v);
    } else if (a == "--frames") {
      frames = std::atoi(v);
    } else if (a == "--output") {
      output = v;
    } else if (a == "--set") {
      overrides.emplace_back(v);
    } else {
      std::fprintf(stderr, "%s", usage);
      return 2;
    }
  }
  (void)hm::SetLogLevel("warn");
  auto source = hm::OpenSequence(input);
  if (!source.ok()) {
    std::fprintf(stderr, "%s\n", source.status().ToString().c_str());
    return 1;
  }
  std::filesystem::remove_all(output);
  hm::ServeConfig config;
  config.native_port = 0;
  config.legacy_port = -1;
  config.output_dir = output;
  config.pool_full_strategy = "wait";
  config.stats_interval_s = 60;
  for (const std::string& o : overrides) {
    if (hm::Status s = hm::config::ApplyOverride(o, &config); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 2;
    }
  }
  auto server = hm::MappingServer::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "%s\n", server.status().ToString().c_str());
    return 1;
  }
  std::printf("soak: %d clients replaying %s (%d frames each) for %.1f min, wait mode\n\n", clients,
              (*source)->name().c_str(), frames > 0 ? frames : (*source)->size(), minutes);
  std::printf(
      "| minute | sessions | sent | fused | dropped | rejected | live | RSS (MiB) | threads |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  Totals totals;
  const auto start = Clock::now();
  const Clock::time_point end = start + std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(60.0 * minutes));
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      while (Clock::now() < end) {
        hm::ReplayOptions options;
        options.port = (*server)->native_port();
        options.max_frames = frames;
        options.client_name = "soak-" + std::to_string(c);
        const hm::StatusOr<hm::ReplayResult> r = hm::Replay(**source, options);
        if (!r.ok()) {
          totals.failed++;
          std::fprintf(stderr, "client %d: %s\n", c, r.status().ToString().c_str());
          std::this_thread::sleep_for(std::chrono::seconds(1));
          continue;
        }
        totals.sessions++;
        totals.sent += r->frames_sent;
        totals.fused += static_cast<long>(r->server_fused);
        totals.dropped += r->frames_dropped;
        totals.rejected += static_cast<long>(r->server_rejected);
      }
    });
  }
  for (int minute = 1; Clock::now() < end; ++minute) {
    const Clock::time_point next = start + std::chrono::minutes(minute);
    while (Clock::now() < std::min(next, end)) std::this_thread::sleep_for(std::chrono::seconds(1));
    PrintRow(std::chrono::duration<double>(Clock::now() - start).count() / 60.0, totals, **server);
  }
  for (auto& t : threads) t.join();
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the last connections reaped
  PrintRow(std::chrono::duration<double>(Clock::now() - start).count() / 60.0, totals, **server);
  (*server)->Shutdown();
  std::printf("\nlost in wait mode: %ld of %ld frames; %ld replays failed; %zu saves failed\n",
              totals.sent - totals.fused, totals.sent.load(), totals.failed.load(),
              (*server)->SaveFailures().size());
  return totals.sent == totals.fused && totals.failed == 0 ? 0 : 1;
}
