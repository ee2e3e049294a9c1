// Speed of the monocular tracker, per frame, on the real HoloLens run (540x360) and on a sim
// drone flight (640x480, 30 fps), the local bundle adjustment included (it runs on the
// tracking thread). The peer, measured on the same frames: the feature extraction ORB-SLAM2
// does on every frame with the original system's Tello settings (ORB, 2000 features, 8 levels
// of scale 1.2, FAST 20), which is a floor under its per-frame cost.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "hybridmap/core/check.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/sim/simulator.h"
#include "hybridmap/tracking/monocular_tracker.h"

namespace hybridmap::tracking {
namespace {

struct Frames {
  PinholeCamera camera;
  std::vector<ColorImage> images;
};

const Frames& HoloLensRun() {
  static const Frames frames = [] {
    Frames f;
    auto source =
        OpenSequence(std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data" / "hololens-000-run");
    HM_CHECK(source.ok()) << source.status().ToString();
    for (int i = 0; i < (*source)->size(); ++i) {
      StatusOr<Frame> frame = (*source)->Read(i);
      HM_CHECK(frame.ok()) << frame.status().ToString();
      f.camera = frame->color_camera;
      f.images.push_back(std::move(frame->color));
    }
    return f;
  }();
  return frames;
}

const Frames& SimFlight() {
  static const Frames frames = [] {
    sim::SimOptions o;
    o.seed = 1;
    o.people = 0;
    o.frames = 150;
    o.fps = 30;
    auto sim = sim::Simulator::Create(o);
    HM_CHECK(sim.ok()) << sim.status().ToString();
    Frames f;
    f.camera = (*sim)->camera();
    sim::SimFrame frame;
    for (int i = 0; i < o.frames; ++i) {
      HM_CHECK((*sim)->Render(i, &frame).ok());
      f.images.push_back(frame.color);
    }
    return f;
  }();
  return frames;
}

// A whole sequence through a new tracker per iteration, OpenCV on the tracking thread alone:
// one core, and with `ba_thread` the bundle adjustment on the second.
void TrackAll(benchmark::State& state, const Frames& frames, bool ba_thread) {
  cv::setNumThreads(1);
  TrackerOptions options;
  options.ba_thread = ba_thread;
  int tracked = 0;
  double seconds = 0;
  for (auto _ : state) {
    MonocularTracker tracker(frames.camera, options);
    tracked = 0;
    const auto start = std::chrono::steady_clock::now();
    for (const ColorImage& image : frames.images) {
      StatusOr<TrackResult> r = tracker.Track(image);
      HM_CHECK(r.ok()) << r.status().ToString();
      tracked += r->has_pose;
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  state.counters["ms_per_frame"] =
      1000.0 * seconds / static_cast<double>(state.iterations() * frames.images.size());
  state.counters["tracked"] = tracked;
  state.counters["frames"] = static_cast<double>(frames.images.size());
}

void OrbSlamFeatures(benchmark::State& state, const Frames& frames) {
  const cv::Ptr<cv::ORB> orb =
      cv::ORB::create(2000, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
  std::vector<cv::Mat> grey;
  for (const ColorImage& image : frames.images) {
    const cv::Mat rgb(image.height(), image.width(), CV_8UC3, const_cast<Rgb8*>(image.data()));
    cv::Mat g;
    cv::cvtColor(rgb, g, cv::COLOR_RGB2GRAY);
    grey.push_back(g);
  }
  size_t i = 0;
  double seconds = 0;
  for (auto _ : state) {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    const auto start = std::chrono::steady_clock::now();
    orb->detectAndCompute(grey[i], cv::noArray(), keypoints, descriptors);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    benchmark::DoNotOptimize(descriptors.data);
    i = (i + 1) % grey.size();
  }
  state.counters["ms_per_frame"] = 1000.0 * seconds / static_cast<double>(state.iterations());
}

void BM_TrackHoloLensRun(benchmark::State& state) { TrackAll(state, HoloLensRun(), false); }
void BM_TrackSimFlight(benchmark::State& state) { TrackAll(state, SimFlight(), false); }
void BM_TrackHoloLensRunBaThread(benchmark::State& state) { TrackAll(state, HoloLensRun(), true); }
void BM_TrackSimFlightBaThread(benchmark::State& state) { TrackAll(state, SimFlight(), true); }
void BM_PeerOrbSlamFeaturesHoloLensRun(benchmark::State& state) {
  OrbSlamFeatures(state, HoloLensRun());
}
void BM_PeerOrbSlamFeaturesSimFlight(benchmark::State& state) {
  OrbSlamFeatures(state, SimFlight());
}
BENCHMARK(BM_TrackHoloLensRun)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_TrackSimFlight)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_TrackHoloLensRunBaThread)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_TrackSimFlightBaThread)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_PeerOrbSlamFeaturesHoloLensRun)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PeerOrbSlamFeaturesSimFlight)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap::tracking
