// Rendering speed of the synthetic scenes (frames per second at 640x480).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "hybridmap/core/check.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap::sim {
namespace {

SimOptions BenchOptions(int people, int blur_samples) {
  const std::filesystem::path data = std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data";
  SimOptions o;
  o.seed = 1;
  o.people = people;
  o.frames = 300;
  o.width = 640;
  o.height = 480;
  o.blur_samples = blur_samples;
  o.body_model_dir = (data / "body-model").string();
  o.mocap_dir = (data / "cmu-mocap").string();
  return o;
}

// One frame rendered (colour, depth, static depth, instances, skeletons), no file output.
void BM_SimRenderFrame(benchmark::State& state) {
  auto sim = Simulator::Create(
      BenchOptions(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))));
  HM_CHECK(sim.ok()) << sim.status().ToString();
  SimFrame frame;
  int i = 0;
  for (auto _ : state) {
    HM_CHECK((*sim)->Render(i, &frame).ok());
    i = (i + 7) % (*sim)->frame_count();
    benchmark::DoNotOptimize(frame.color.data());
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimRenderFrame)
    ->ArgNames({"people", "blur"})
    ->Args({0, 1})
    ->Args({3, 1})
    ->Args({3, 4})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace hybridmap::sim
