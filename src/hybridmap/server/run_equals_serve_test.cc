// Run equals serve: the same frames through `run` and through `serve` (wait mode, lossless
// colour on the wire, `replay`) give the same mesh (within 1e-5 m) and the same skeletons.jsonl,
// because both drive the one frame pipeline. On sensor depth (also from an original-protocol
// client that pauses 30 s before its first frame), on multi-view stereo depth with the default
// post-processing, and on a populated sim sequence with MoveNet + BlazePose, the people preset's
// masker and the map's free space.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "hybridmap/client/replay.h"
#include "hybridmap/eval/reconstruction.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/net/legacy_protocol.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/presets.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset";

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("hybridmap_run_serve_test_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

// The largest distance between corresponding vertices (the meshes must have the same size).
double MeshDifference(const fs::path& a_path, const fs::path& b_path) {
  auto a = ReadPlyMesh(a_path);
  auto b = ReadPlyMesh(b_path);
  EXPECT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_TRUE(b.ok()) << b.status().ToString();
  if (!a.ok() || !b.ok()) return INFINITY;
  EXPECT_EQ(a->vertices.size(), b->vertices.size());
  EXPECT_EQ(a->triangles.size(), b->triangles.size());
  if (a->vertices.size() != b->vertices.size()) return INFINITY;
  EXPECT_GT(a->triangles.size(), 1000u) << "a real mesh";
  double max_error = 0;
  for (size_t i = 0; i < a->vertices.size(); ++i)
    max_error = std::max(max_error, double((a->vertices[i] - b->vertices[i]).norm()));
  return max_error;
}

// skeletons.jsonl's lines without serve's "session".
std::vector<nlohmann::json> SkeletonLines(const fs::path& path) {
  std::ifstream file(path);
  EXPECT_TRUE(file) << path;
  std::vector<nlohmann::json> lines;
  std::string line;
  while (std::getline(file, line)) {
    nlohmann::json j = nlohmann::json::parse(line);
    j.erase("session");
    lines.push_back(std::move(j));
  }
  return lines;
}

// Equal JSON, numbers within `tolerance`; the first difference's place in `*where`.
bool SameJson(const nlohmann::json& a, const nlohmann::json& b, double tolerance,
              std::string* where) {
  if (a.is_number() && b.is_number()) {
    if (std::abs(a.get<double>() - b.get<double>()) <= tolerance) return true;
    *where = a.dump() + " vs " + b.dump();
    return false;
  }
  if (a.type() != b.type() || a.size() != b.size()) {
    *where = a.dump().substr(0, 200) + " vs " + b.dump().substr(0, 200);
    return false;
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key()) || !SameJson(it.value(), b[it.key()], tolerance, where)) {
        *where = it.key() + ": " + *where;
        return false;
      }
    }
    return true;
  }
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i) {
      if (!SameJson(a[i], b[i], tolerance, where)) {
        *where = "[" + std::to_string(i) + "] " + *where;
        return false;
      }
    }
    return true;
  }
  if (a == b) return true;
  *where = a.dump() + " vs " + b.dump();
  return false;
}

ServeConfig ServeLike(const RunConfig& run, const fs::path& out) {
  ServeConfig c;
  static_cast<PipelineOptions&>(c) = run;  // the same pipeline options
  c.people.floor_known = false;            // a gravity-aligned client says so instead
  c.native_port = 0;
  c.legacy_port = -1;
  c.output_dir = out.string();
  c.pool_full_strategy = "wait";
  c.stats_interval_s = 0.5;
  c.picture = run.picture;
  return c;
}

struct Served {
  ReplayResult replay;
  SessionStats stats;
  fs::path session_dir;
};

Served Serve(const FrameSource& source, const ServeConfig& config, ReplayOptions options) {
  auto server = MappingServer::Start(config);
  EXPECT_TRUE(server.ok()) << server.status().ToString();
  if (!server.ok()) return {};
  options.port = (*server)->native_port();
  options.jpeg_quality = 0;  // raw colour: the pipeline sees exactly the run's pixels
  auto result = Replay(source, options);
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  Served served;
  if (result.ok()) served.replay = *result;
  (*server)->Shutdown();
  served.stats = (*server)->Sessions().at(0);
  served.session_dir = served.stats.output_dir;
  return served;
}

RunConfig SmallRun() {
  RunConfig run;
  run.maps.octree.pixel_stride = 2;
  run.picture.width_px = 320;
  run.picture.height_px = 240;
  return run;
}

TEST(RunEqualsServeTest, SensorDepth) {
  auto source = OpenSequence(kData);
  ASSERT_TRUE(source.ok());
  const fs::path out = TempDir("sensor");
  RunConfig run = SmallRun();
  run.max_frames = 10;
  auto offline = RunOffline(**source, run, out / "run");
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();
  ReplayOptions replay;
  replay.max_frames = 10;
  const Served served = Serve(**source, ServeLike(run, out / "serve"), replay);
  EXPECT_EQ(served.replay.frames_queued, 10);
  EXPECT_EQ(served.stats.fused, 10u);
  EXPECT_LT(MeshDifference(out / "run" / "mesh.ply", served.session_dir / "mesh.ply"), 1e-5);
  for (const char* f : {"mesh.glb", "octree.bt", "octree.ot", "map.png", "metrics.json"})
    EXPECT_TRUE(fs::exists(served.session_dir / f)) << f;
  fs::remove_all(out);
}

// The original system's client sends its calibration at once and its first frame only once its
// tracker is ready, which may take half a minute; the original server waits for it. These are
// the bytes it sends (JPEG colour, PNG depth, a 4-byte ack read after each frame), with a 30 s
// pause, three times read_timeout_ms.
TEST(RunEqualsServeTest, AnOriginalProtocolClientThatPausesThirtySecondsBeforeItsFrames) {
  auto source = OpenSequence(kData);
  ASSERT_TRUE(source.ok());
  const fs::path out = TempDir("legacy_pause");
  RunConfig run = SmallRun();
  run.max_frames = 8;
  auto offline = RunOffline(**source, run, out / "run");
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();
  ServeConfig config = ServeLike(run, out / "serve");
  config.legacy_port = 0;
  ASSERT_EQ(config.read_timeout_ms, 10000) << "the default";
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto tcp = net::TcpConnection::Connect("127.0.0.1", (*server)->legacy_port(),
                                         std::chrono::milliseconds(2000));
  ASSERT_TRUE(tcp.ok());
  const std::chrono::milliseconds timeout(20000);
  const Frame first = *(*source)->Read(0);
  net::SessionCalibration calibration;
  calibration.color_camera = first.color_camera;
  calibration.depth_camera = first.depth_camera;
  ASSERT_TRUE((*tcp)->WriteAll(net::legacy::EncodeCalibration(calibration), timeout).ok());
  std::array<std::uint8_t, net::legacy::kAckBytes> ack;
  ASSERT_TRUE((*tcp)->ReadExact(ack, timeout).ok());
  std::this_thread::sleep_for(std::chrono::seconds(30));
  for (int i = 0; i < 8; ++i) {
    std::vector<std::uint8_t> header;
    auto message =
        net::legacy::EncodeFrame(*net::EncodeWireFrame(*(*source)->Read(i)), calibration, &header);
    ASSERT_TRUE(message.ok());
    ASSERT_TRUE((*tcp)->WriteAll(header, timeout).ok()) << "frame " << i;
    ASSERT_TRUE((*tcp)->WriteAll(*message, timeout).ok()) << "frame " << i;
    ASSERT_TRUE((*tcp)->ReadExact(ack, timeout).ok()) << "frame " << i;
  }
  tcp->reset();  // the original protocol ends with the connection
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until &&
         !((*server)->Sessions().size() == 1 && (*server)->Sessions()[0].saved))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const std::vector<SessionStats> sessions = (*server)->Sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].fused, 8u);
  EXPECT_EQ((*server)->closed_for_errors(), 0u) << "the pause is not an error";
  // The original protocol carries poses as float32: the same surface, not the same vertices
  // (marching cubes may add or drop a vertex where a voxel's sign is a rounding away).
  auto a = ReadPlyMesh(out / "run" / "mesh.ply");
  auto b = ReadPlyMesh(fs::path(sessions[0].output_dir) / "mesh.ply");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(static_cast<double>(b->vertices.size()), static_cast<double>(a->vertices.size()),
              1e-3 * a->vertices.size());
  const auto cloud = [](const TriangleMesh& m) {
    PointCloud c;
    for (const Eigen::Vector3f& v : m.vertices) c.points.push_back(v);
    return c;
  };
  ReconstructionEvalOptions options;
  options.percentiles = {99.0};
  for (const auto& [from, to] : {std::pair(&*a, &*b), std::pair(&*b, &*a)}) {
    const DistanceStats d =
        ComputeDistanceStats(NearestDistances(cloud(*from), cloud(*to)), options);
    EXPECT_LT(d.percentiles_m.at(0).second, 1e-4) << "99 % of the vertices within 0.1 mm";
    EXPECT_LT(d.max_m, config.maps.tsdf.voxel_size_m) << "none further than a voxel";
  }
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(RunEqualsServeTest, MultiViewStereoDepthWithTheDefaultPostProcessing) {
  auto source = OpenSequence(kData);
  ASSERT_TRUE(source.ok());
  const fs::path out = TempDir("mvs");
  RunConfig run = SmallRun();
  run.max_frames = 14;
  run.depth = "mvs";
  auto offline = RunOffline(**source, run, out / "run");
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();
  EXPECT_GE(offline->frames_integrated, 8) << "all but the first frames get a depth";
  EXPECT_EQ(offline->frames_integrated + offline->frames_without_depth, 14);
  ReplayOptions replay;
  replay.max_frames = 14;
  replay.send_depth = false;  // a monocular client
  const Served served = Serve(**source, ServeLike(run, out / "serve"), replay);
  EXPECT_EQ(served.stats.fused, static_cast<std::uint64_t>(offline->frames_integrated));
  EXPECT_EQ(served.stats.without_depth, static_cast<std::uint64_t>(offline->frames_without_depth));
  for (size_t r = 1; r < kNotFusedCount; ++r)
    EXPECT_EQ(served.stats.not_fused[r], offline->not_fused[r]) << NotFusedName(NotFused(r));
  EXPECT_LT(MeshDifference(out / "run" / "mesh.ply", served.session_dir / "mesh.ply"), 1e-5);
  fs::remove_all(out);
}

TEST(RunEqualsServeTest, PopulatedSequenceWithThePeoplePresetAndTheFreeSpace) {
  if (!people::MakeSkeletonDetector(people::SkeletonDetectorOptions()).ok()) {
    GTEST_SKIP() << "no skeleton detector (models not set up)";
  }
  const fs::path out = TempDir("people");
  sim::SimOptions sim;
  sim.people = 3;
  sim.frames = 30;
  sim.width = 480;
  sim.height = 360;
  sim.fps = 10;
  sim.seed = 2;
  sim.trajectory = "drone";
  sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  ASSERT_TRUE(sim::WriteSimSequence(sim, out / "seq").ok());
  auto source = OpenSequence(out / "seq");
  ASSERT_TRUE(source.ok());

  RunConfig run = SmallRun();
  ASSERT_TRUE(ApplyPreset("people", &run).ok());
  run.people.floor_known = true;
  EXPECT_EQ(run.people.detector, "movenet_blazepose");
  EXPECT_TRUE(run.people.free_space.enabled);
  auto offline = RunOffline(**source, run, out / "run");
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();
  EXPECT_GT(offline->skeletons, 15u) << "people in view";
  EXPECT_GT(offline->bodies, 2u);
  EXPECT_GT(offline->free_space_pixels, 0u);

  ReplayOptions replay;
  replay.gravity_aligned = true;
  const Served served = Serve(**source, ServeLike(run, out / "serve"), replay);
  EXPECT_EQ(served.stats.fused, 30u);
  EXPECT_EQ(served.stats.depopulated_pixels, offline->depopulated_pixels);
  EXPECT_EQ(served.stats.free_space_pixels, offline->free_space_pixels);
  EXPECT_EQ(served.stats.occupied_veto_pixels, offline->occupied_veto_pixels);
  EXPECT_EQ(served.stats.skeletons, offline->skeletons);
  EXPECT_EQ(served.stats.bodies, offline->bodies);
  EXPECT_LT(MeshDifference(out / "run" / "mesh.ply", served.session_dir / "mesh.ply"), 1e-5);

  const std::vector<nlohmann::json> a = SkeletonLines(out / "run" / "skeletons.jsonl");
  const std::vector<nlohmann::json> b = SkeletonLines(served.session_dir / "skeletons.jsonl");
  ASSERT_EQ(a.size(), 30u);
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    std::string where;
    EXPECT_TRUE(SameJson(a[i], b[i], 1e-6, &where)) << "line " << i << ": " << where;
  }
  std::printf(
      "run = serve: %zu skeletons, %zu bodies, %zu depopulated pixels; serve shared %llu "
      "frames' detections between its workers\n",
      offline->skeletons, offline->bodies, offline->depopulated_pixels,
      static_cast<unsigned long long>(served.stats.detections_shared));
  fs::remove_all(out);
}

// Every preset loads into both configs and validates; serve refuses the offline-only one by
// name.
TEST(PresetsTest, EveryPresetLoadsAndValidates) {
  ASSERT_GE(Presets().size(), 4u);
  for (const char* name : {"people", "people-offline", "monocular", "fast"})
    EXPECT_TRUE(FindPreset(name).ok()) << name;
  for (const Preset& p : Presets()) {
    RunConfig run;
    const Status applied = ApplyPreset(p.name, &run);
    ASSERT_TRUE(applied.ok()) << p.name << ": " << applied.ToString();
    EXPECT_TRUE(run.Validate().ok()) << p.name << ": " << run.Validate().ToString();
    EXPECT_NE(config::ToYamlString(run), config::ToYamlString(RunConfig())) << p.name;
    ServeConfig serve;
    ASSERT_TRUE(ApplyPreset(p.name, &serve).ok()) << p.name;
    const Status valid = serve.Validate();
    if (run.people.free_space_two_pass) {
      EXPECT_NE(valid.message().find("people.free_space_two_pass is for `hybridmap run` only"),
                std::string::npos)
          << p.name << ": " << valid.ToString();
    } else {
      EXPECT_TRUE(valid.ok()) << p.name << ": " << valid.ToString();
    }
    EXPECT_NE(DescribePresets().find(p.name), std::string::npos);
  }
  RunConfig run;
  const Status missing = ApplyPreset("no-such", &run);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_NE(missing.message().find("people-offline"), std::string::npos) << "lists the presets";
}

}  // namespace
}  // namespace hybridmap
