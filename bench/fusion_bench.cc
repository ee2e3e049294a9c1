// Whole-pipeline fusion bench: hybridmap's TSDF against Open3D's CPU VoxelBlockGrid (tensor API)
// and legacy ScalableTSDFVolume on the same frames, in the same run. Prints a table of
// per-frame integration times, meshing times and the ratios.
//
//   build/bench/fusion_bench [--frames N] [--legacy-frames N] [--threads N]

#include <open3d/Open3D.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/timing.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/mapping/analytic_scene_testing.h"
#include "hybridmap/mapping/tsdf.h"

namespace hm = hybridmap;
namespace o3c = open3d::core;

namespace {

struct Dataset {
  std::string name;
  hm::PinholeCamera camera;
  std::vector<hm::DepthImage> depth;
  std::vector<hm::ColorImage> color;
  std::vector<hm::Rigid3d> poses;
};

Dataset Hololens(int max_frames) {
  Dataset d;
  d.name = "hololens 540x360";
  auto source = hm::OpenSequence(std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset");
  if (!source.ok()) {
    std::fprintf(stderr, "%s\n", source.status().ToString().c_str());
    std::exit(1);
  }
  for (int i = 0; i < (*source)->size() && i < max_frames; ++i) {
    auto f = (*source)->Read(i);
    if (!f.ok() || !f->depth) continue;
    d.camera = f->depth_camera;
    d.depth.push_back(*f->depth);
    d.color.push_back(f->color);
    d.poses.push_back(f->world_from_camera);
  }
  return d;
}

Dataset SyntheticVga(int frames) {
  Dataset d;
  d.name = "synthetic 640x480";
  d.camera = {640, 480, 525.0, 525.0, 319.5, 239.5};
  hm::testing::AnalyticScene scene;
  scene.has_room = true;
  scene.room = {Eigen::Vector3d(-2.5, -2.0, 0.0), Eigen::Vector3d(2.5, 2.0, 2.6)};
  scene.spheres.push_back({Eigen::Vector3d(1.0, 0.5, 0.8), 0.4});
  scene.boxes.push_back({Eigen::Vector3d(-1.2, -1.0, 0.0), Eigen::Vector3d(-0.4, -0.2, 0.8)});
  for (int i = 0; i < frames; ++i) {
    const double yaw = 2 * M_PI * i / frames;
    const Eigen::Vector3d eye(0.3 * std::cos(yaw), 0.3 * std::sin(yaw), 1.3);
    d.poses.push_back(
        hm::testing::LookAt(eye, eye + Eigen::Vector3d(std::cos(yaw), std::sin(yaw), -0.3)));
    d.depth.push_back(scene.Render(d.camera, d.poses.back()));
    hm::ColorImage c(d.camera.width, d.camera.height);
    for (int y = 0; y < c.height(); ++y) {
      for (int x = 0; x < c.width(); ++x)
        c(x, y) = {static_cast<uint8_t>(x), static_cast<uint8_t>(y), 128};
    }
    d.color.push_back(std::move(c));
  }
  return d;
}

struct Result {
  double integrate_ms = 0;  // mean per frame
  double mesh_ms = 0;
  size_t triangles = 0;
};

Result RunHybridmap(const Dataset& d, double voxel, int threads) {
  hm::TsdfOptions options;
  options.voxel_size_m = voxel;
  hm::ThreadPool pool(threads);
  hm::TsdfVolume tsdf(options, &pool);
  hm::Stopwatch watch;
  for (size_t i = 0; i < d.depth.size(); ++i) {
    hm::MapInput in;
    in.depth = &d.depth[i];
    in.depth_camera = d.camera;
    in.color = &d.color[i];
    in.color_camera = d.camera;
    in.world_from_camera = d.poses[i];
    (void)tsdf.Integrate(in);
  }
  Result r;
  r.integrate_ms = 1e3 * watch.ElapsedS() / d.depth.size();
  watch.Reset();
  r.triangles = tsdf.ExtractMesh().triangles.size();
  r.mesh_ms = 1e3 * watch.ElapsedS();
  return r;
}

o3c::Tensor ToTensor(const Eigen::Matrix4d& m) {
  o3c::Tensor t = o3c::Tensor::Zeros({4, 4}, o3c::Float64);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) t[r][c] = m(r, c);
  }
  return t;
}

Result RunOpen3dVbg(const Dataset& d, double voxel) {
  const o3c::Device device("CPU:0");
  const float trunc_multiplier = 10.0f, depth_max = 4.0f;
  open3d::t::geometry::VoxelBlockGrid vbg(
      {"tsdf", "weight", "color"}, {o3c::Float32, o3c::Float32, o3c::Float32}, {{1}, {1}, {3}},
      static_cast<float>(voxel), 16, 60000, device);
  o3c::Tensor intrinsic = o3c::Tensor::Init<double>(
      {{d.camera.fx, 0, d.camera.cx}, {0, d.camera.fy, d.camera.cy}, {0, 0, 1}});
  std::vector<open3d::t::geometry::Image> depth, color;
  std::vector<o3c::Tensor> extrinsic;
  for (size_t i = 0; i < d.depth.size(); ++i) {
    o3c::Tensor dt({d.camera.height, d.camera.width, 1}, o3c::Float32);
    std::memcpy(dt.GetDataPtr(), d.depth[i].data(), d.depth[i].size() * sizeof(float));
    depth.emplace_back(dt);
    o3c::Tensor ct({d.camera.height, d.camera.width, 3}, o3c::Float32);
    float* cp = ct.GetDataPtr<float>();
    for (size_t k = 0; k < d.color[i].size(); ++k) {
      cp[3 * k] = d.color[i].data()[k].r / 255.0f;
      cp[3 * k + 1] = d.color[i].data()[k].g / 255.0f;
      cp[3 * k + 2] = d.color[i].data()[k].b / 255.0f;
    }
    color.emplace_back(ct);
    extrinsic.push_back(ToTensor(d.poses[i].Inverse().Matrix()));
  }
  hm::Stopwatch watch;
  for (size_t i = 0; i < depth.size(); ++i) {
    o3c::Tensor blocks = vbg.GetUniqueBlockCoordinates(depth[i], intrinsic, extrinsic[i], 1.0f,
                                                       depth_max, trunc_multiplier);
    vbg.Integrate(blocks, depth[i], color[i], intrinsic, extrinsic[i], 1.0f, depth_max,
                  trunc_multiplier);
  }
  Result r;
  r.integrate_ms = 1e3 * watch.ElapsedS() / depth.size();
  watch.Reset();
  r.triangles = vbg.ExtractTriangleMesh(1.0f).GetTriangleIndices().GetLength();
  r.mesh_ms = 1e3 * watch.ElapsedS();
  return r;
}

Result RunOpen3dLegacy(const Dataset& d, double voxel, int frames) {
  using open3d::geometry::Image;
  open3d::pipelines::integration::ScalableTSDFVolume volume(
      voxel, 10 * voxel, open3d::pipelines::integration::TSDFVolumeColorType::RGB8);
  const open3d::camera::PinholeCameraIntrinsic intrinsic(
      d.camera.width, d.camera.height, d.camera.fx, d.camera.fy, d.camera.cx, d.camera.cy);
  std::vector<std::shared_ptr<open3d::geometry::RGBDImage>> rgbd;
  const int n = std::min<int>(frames, d.depth.size());
  for (int i = 0; i < n; ++i) {
    Image depth, color;
    depth.Prepare(d.camera.width, d.camera.height, 1, 4);
    std::memcpy(depth.data_.data(), d.depth[i].data(), d.depth[i].size() * sizeof(float));
    color.Prepare(d.camera.width, d.camera.height, 3, 1);
    std::memcpy(color.data_.data(), d.color[i].data(), d.color[i].size() * 3);
    rgbd.push_back(
        open3d::geometry::RGBDImage::CreateFromColorAndDepth(color, depth, 1.0, 4.0, false));
  }
  hm::Stopwatch watch;
  for (int i = 0; i < n; ++i) volume.Integrate(*rgbd[i], intrinsic, d.poses[i].Inverse().Matrix());
  Result r;
  r.integrate_ms = 1e3 * watch.ElapsedS() / n;
  watch.Reset();
  r.triangles = volume.ExtractTriangleMesh()->triangles_.size();
  r.mesh_ms = 1e3 * watch.ElapsedS();
  return r;
}

/// Runs `fn` in a child process, so that a crash inside a peer library (Open3D 0.16's
/// VoxelBlockGrid meshing asserts on some inputs) is reported instead of ending the bench.
std::optional<Result> RunIsolated(const std::function<Result()>& fn) {
  int fds[2];
  if (pipe(fds) != 0) return std::nullopt;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const Result r = fn();
    const ssize_t n = write(fds[1], &r, sizeof(r));
    _exit(n == static_cast<ssize_t>(sizeof(r)) ? 0 : 1);
  }
  close(fds[1]);
  Result r;
  const ssize_t n = read(fds[0], &r, sizeof(r));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (n != static_cast<ssize_t>(sizeof(r)) || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return std::nullopt;
  return r;
}

std::string Cell(const std::optional<Result>& r, double Result::*field, const char* fmt) {
  if (!r) return "crashed";
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, (*r).*field);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 40, legacy_frames = 8, threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (a == "--frames")
      frames = v;
    else if (a == "--legacy-frames")
      legacy_frames = v;
    else if (a == "--threads")
      threads = v;
    else {
      std::fprintf(stderr, "usage: fusion_bench [--frames N] [--legacy-frames N] [--threads N]\n");
      return 2;
    }
  }
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  const std::vector<Dataset> datasets = {Hololens(frames), SyntheticVga(frames)};
  std::printf(
      "TSDF fusion, %d hybridmap threads, Open3D %s on CPU:0 (its own threading); truncation 10 "
      "voxels, max depth 4 m\n",
      threads, OPEN3D_VERSION);
  std::printf(
      "| data | voxel | frames | hybridmap ms/frame | Open3D VBG ms/frame | VBG/hybridmap | Open3D "
      "legacy ms/frame (%d frames) | legacy/hybridmap | mesh ms (hm / VBG / legacy) | triangles "
      "(hm / VBG / legacy) |\n",
      legacy_frames);
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Dataset& d : datasets) {
    for (double voxel : {0.01, 0.02, 0.05}) {
      const Result h = RunHybridmap(d, voxel, threads);
      const auto v = RunIsolated([&] { return RunOpen3dVbg(d, voxel); });
      const auto l = RunIsolated([&] { return RunOpen3dLegacy(d, voxel, legacy_frames); });
      auto ratio = [&](const std::optional<Result>& o) {
        if (!o) return std::string("-");
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%.1fx", o->integrate_ms / h.integrate_ms);
        return std::string(buf);
      };
      auto tris = [](const std::optional<Result>& o) {
        return o ? std::to_string(o->triangles) : std::string("-");
      };
      std::printf(
          "| %s | %.0f cm | %zu | %.2f | %s | %s | %s | %s | %.0f / %s / %s | %zu / %s / %s |\n",
          d.name.c_str(), voxel * 100, d.depth.size(), h.integrate_ms,
          Cell(v, &Result::integrate_ms, "%.2f").c_str(), ratio(v).c_str(),
          Cell(l, &Result::integrate_ms, "%.1f").c_str(), ratio(l).c_str(), h.mesh_ms,
          Cell(v, &Result::mesh_ms, "%.0f").c_str(), Cell(l, &Result::mesh_ms, "%.0f").c_str(),
          h.triangles, tris(v).c_str(), tris(l).c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}
