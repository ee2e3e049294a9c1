// The cost of decoding one frame off the wire (what `serve` now does once per frame, when it
// arrives, instead of once in each worker): a frame of the bench sequence's size, its colour as
// the replay client sends it (JPEG 90), with and without its 16-bit PNG depth.
//   build/bench/wire_frame_benchmark

#include <benchmark/benchmark.h>

#include "hybridmap/io/sequence.h"
#include "hybridmap/net/wire_frame.h"

namespace hybridmap::net {
namespace {

// The first frame of the embedded HoloLens subset, at its own size.
struct Sample {
  WireFrame wire;
  SessionCalibration calibration;
};

Sample MakeSample(bool with_depth) {
  auto source = OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
  Frame frame = *(*source)->Read(0);
  if (!with_depth) frame.depth.reset();
  Sample s;
  s.wire = *EncodeWireFrame(frame, 90);
  s.calibration.color_camera = frame.color_camera;
  if (with_depth) s.calibration.depth_camera = frame.depth_camera;
  return s;
}

void BM_DecodeWireFrame(benchmark::State& state) {
  const Sample s = MakeSample(state.range(0) != 0);
  for (auto _ : state) {
    StatusOr<Frame> frame = DecodeWireFrame(s.wire, s.calibration);
    benchmark::DoNotOptimize(frame);
  }
  state.SetLabel(state.range(0) != 0 ? "JPEG colour + PNG depth" : "JPEG colour");
}
BENCHMARK(BM_DecodeWireFrame)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap::net
