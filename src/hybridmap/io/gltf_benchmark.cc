// The project's GLB writer against TinyGLTF's on the same mesh (what `serve` publishes to
// viewers and `run` writes as mesh.glb): positions, normals, colours and indices of a mesh the
// size of a room's map.
//   build/bench/gltf_benchmark

#include <benchmark/benchmark.h>
#include <tiny_gltf.h>

#include <cstring>
#include <random>
#include <sstream>

#include "hybridmap/io/gltf.h"

namespace hybridmap {
namespace {

TriangleMesh RoomSizedMesh(int vertices) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  TriangleMesh mesh;
  for (int i = 0; i < vertices; ++i) {
    mesh.vertices.emplace_back(u(rng), u(rng), u(rng));
    mesh.colors.push_back({static_cast<std::uint8_t>(i), 128, 64});
  }
  for (int i = 0; i + 2 < vertices; i += 1) mesh.triangles.emplace_back(i, i + 1, i + 2);
  mesh.ComputeVertexNormals();
  return mesh;
}

template <typename T>
int AddView(tinygltf::Model* m, const std::vector<T>& values, int target) {
  tinygltf::Buffer& buffer = m->buffers[0];
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.data.size();
  view.byteLength = values.size() * sizeof(T);
  view.target = target;
  buffer.data.resize(buffer.data.size() + view.byteLength);
  std::memcpy(buffer.data.data() + view.byteOffset, values.data(), view.byteLength);
  m->bufferViews.push_back(view);
  return static_cast<int>(m->bufferViews.size()) - 1;
}

int AddAccessor(tinygltf::Model* m, int view, int component, int type, size_t count,
                bool normalized = false) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.normalized = normalized;
  m->accessors.push_back(a);
  return static_cast<int>(m->accessors.size()) - 1;
}

// The same layout as ours, built and written with TinyGLTF.
std::string TinyGltfGlb(const TriangleMesh& mesh) {
  tinygltf::Model m;
  m.buffers.resize(1);
  std::vector<float> positions, normals;
  std::vector<std::uint8_t> colors;
  std::vector<std::uint32_t> indices;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int c = 0; c < 3; ++c) positions.push_back(mesh.vertices[i][c]);
    for (int c = 0; c < 3; ++c) normals.push_back(mesh.normals[i][c]);
    colors.insert(colors.end(), {mesh.colors[i].r, mesh.colors[i].g, mesh.colors[i].b, 255});
  }
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int c = 0; c < 3; ++c) indices.push_back(static_cast<std::uint32_t>(t[c]));
  tinygltf::Primitive p;
  const size_t n = mesh.vertices.size();
  p.attributes["POSITION"] = AddAccessor(&m, AddView(&m, positions, TINYGLTF_TARGET_ARRAY_BUFFER),
                                         TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  p.attributes["NORMAL"] = AddAccessor(&m, AddView(&m, normals, TINYGLTF_TARGET_ARRAY_BUFFER),
                                       TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  p.attributes["COLOR_0"] =
      AddAccessor(&m, AddView(&m, colors, TINYGLTF_TARGET_ARRAY_BUFFER),
                  TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, n, true);
  p.indices =
      AddAccessor(&m, AddView(&m, indices, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                  TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  p.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh gm;
  gm.primitives.push_back(p);
  m.meshes.push_back(gm);
  tinygltf::Node node;
  node.mesh = 0;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  m.asset.version = "2.0";
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  writer.WriteGltfSceneToStream(&m, out, false, true);
  return out.str();
}

void BM_EncodeGlbOurs(benchmark::State& state) {
  const TriangleMesh mesh = RoomSizedMesh(static_cast<int>(state.range(0)));
  size_t bytes = 0;
  for (auto _ : state) {
    StatusOr<std::string> glb = EncodeGlb(mesh);
    bytes = glb->size();
    benchmark::DoNotOptimize(glb);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodeGlbOurs)->Arg(200000)->Unit(benchmark::kMillisecond);

void BM_EncodeGlbTinyGltf(benchmark::State& state) {
  const TriangleMesh mesh = RoomSizedMesh(static_cast<int>(state.range(0)));
  size_t bytes = 0;
  for (auto _ : state) {
    std::string glb = TinyGltfGlb(mesh);
    bytes = glb.size();
    benchmark::DoNotOptimize(glb);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodeGlbTinyGltf)->Arg(200000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hybridmap
