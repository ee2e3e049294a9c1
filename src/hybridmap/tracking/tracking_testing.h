#pragma once
// A synthetic drone flight rendered once per test process, shared by the tracking tests: take-
// off, the vertical training motion, flying about; no people; the simulated Tello altitude.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "hybridmap/sim/simulator.h"

namespace hybridmap::tracking::testing {

struct SimFlight {
  std::filesystem::path dir;
  sim::SimOptions options;
  ~SimFlight() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

/// The flight's folder (a sequence with altitude.csv); an empty path when rendering failed.
inline const SimFlight& TestFlight() {
  static const SimFlight flight = [] {
    SimFlight f;
    f.dir = std::filesystem::temp_directory_path() /
            ("hybridmap_tracking_flight_" + std::to_string(getpid()));
    std::filesystem::remove_all(f.dir);
    f.options.people = 0;
    f.options.frames = std::getenv("HM_SIM_FRAMES") ? std::atoi(std::getenv("HM_SIM_FRAMES")) : 120;
    f.options.fps = std::getenv("HM_SIM_FPS") ? std::atof(std::getenv("HM_SIM_FPS")) : 15;
    f.options.seed = std::getenv("HM_SIM_SEED") ? std::atoi(std::getenv("HM_SIM_SEED")) : 1;
    f.options.trajectory = "drone";
    if (!sim::WriteSimSequence(f.options, f.dir).ok()) f.dir.clear();
    return f;
  }();
  return flight;
}

}  // namespace hybridmap::tracking::testing
