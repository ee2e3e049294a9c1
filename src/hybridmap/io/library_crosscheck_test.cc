// The project's own glTF writer and zip reader against the Debian libraries that do the same
// job (TinyGLTF, libzip): what ours writes, TinyGLTF reads back exactly; what ours reads from a
// .npz, libzip extracts byte for byte. (docs/architecture.md says why the project keeps its own.)

#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <zip.h>

#include <cstring>
#include <random>

#include "hybridmap/io/gltf.h"
#include "hybridmap/io/npz.h"

namespace hybridmap {
namespace {

// A mesh with every attribute: a strip of random triangles.
TriangleMesh RandomMesh(int vertices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  TriangleMesh mesh;
  for (int i = 0; i < vertices; ++i) {
    mesh.vertices.emplace_back(u(rng), u(rng), u(rng));
    mesh.colors.push_back({static_cast<std::uint8_t>(i % 256), static_cast<std::uint8_t>(i / 3),
                           static_cast<std::uint8_t>(255 - i % 256)});
  }
  for (int i = 0; i + 2 < vertices; ++i) mesh.triangles.emplace_back(i, i + 1, i + 2);
  mesh.ComputeVertexNormals();
  return mesh;
}

// The accessor `index` of `model` as floats (VEC3 float, or normalised unsigned bytes).
std::vector<float> AccessorValues(const tinygltf::Model& model, int index, int* components) {
  const tinygltf::Accessor& a = model.accessors.at(static_cast<size_t>(index));
  const tinygltf::BufferView& view = model.bufferViews.at(static_cast<size_t>(a.bufferView));
  const std::vector<unsigned char>& data = model.buffers.at(static_cast<size_t>(view.buffer)).data;
  *components = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
  const size_t stride = view.byteStride != 0 ? view.byteStride : size * *components;
  std::vector<float> out;
  for (size_t i = 0; i < a.count; ++i) {
    const unsigned char* p = data.data() + view.byteOffset + a.byteOffset + i * stride;
    for (int c = 0; c < *components; ++c) {
      if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
        float f;
        std::memcpy(&f, p + c * size, sizeof f);
        out.push_back(f);
      } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
        out.push_back(p[c] / 255.0f);
      } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
        std::uint32_t v;
        std::memcpy(&v, p + c * size, sizeof v);
        out.push_back(static_cast<float>(v));
      }
    }
  }
  return out;
}

TEST(LibraryCrosscheckTest, TinyGltfReadsOurGlbExactly) {
  const TriangleMesh mesh = RandomMesh(1000);
  auto glb = EncodeGlb(mesh);
  ASSERT_TRUE(glb.ok()) << glb.status().ToString();
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn,
                                          reinterpret_cast<const unsigned char*>(glb->data()),
                                          static_cast<unsigned int>(glb->size())))
      << err;
  EXPECT_TRUE(warn.empty()) << warn;
  ASSERT_EQ(model.meshes.size(), 1u);
  ASSERT_EQ(model.meshes[0].primitives.size(), 1u);
  const tinygltf::Primitive& p = model.meshes[0].primitives[0];
  EXPECT_EQ(p.mode, TINYGLTF_MODE_TRIANGLES);
  int n = 0;
  const std::vector<float> positions = AccessorValues(model, p.attributes.at("POSITION"), &n);
  ASSERT_EQ(n, 3);
  ASSERT_EQ(positions.size(), 3 * mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(positions[3 * i + c], mesh.vertices[i][c]) << i;
  const std::vector<float> normals = AccessorValues(model, p.attributes.at("NORMAL"), &n);
  ASSERT_EQ(normals.size(), 3 * mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(normals[3 * i + c], mesh.normals[i][c], 1e-6) << i;
  const std::vector<float> colors = AccessorValues(model, p.attributes.at("COLOR_0"), &n);
  ASSERT_EQ(n, 4);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    ASSERT_NEAR(colors[4 * i], mesh.colors[i].r / 255.0f, 1e-6) << i;
    ASSERT_NEAR(colors[4 * i + 2], mesh.colors[i].b / 255.0f, 1e-6) << i;
  }
  const std::vector<float> indices = AccessorValues(model, p.indices, &n);
  ASSERT_EQ(indices.size(), 3 * mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(indices[3 * t + c], mesh.triangles[t][c]) << t;
}

TEST(LibraryCrosscheckTest, LibzipExtractsWhatOurNpzReaderReads) {
  const std::string path = std::string(HYBRIDMAP_SOURCE_DIR) + "/tests/fixtures/smpl/tiny_smpl.npz";
  auto ours = NpzFile::Open(path);
  ASSERT_TRUE(ours.ok()) << ours.status().ToString();
  int error = 0;
  zip_t* archive = zip_open(path.c_str(), ZIP_RDONLY, &error);
  ASSERT_NE(archive, nullptr) << "libzip error " << error;
  const zip_int64_t entries = zip_get_num_entries(archive, 0);
  ASSERT_GT(entries, 3);
  for (zip_int64_t i = 0; i < entries; ++i) {
    zip_stat_t st;
    ASSERT_EQ(zip_stat_index(archive, static_cast<zip_uint64_t>(i), 0, &st), 0);
    std::string bytes(st.size, '\0');
    zip_file_t* f = zip_fopen_index(archive, static_cast<zip_uint64_t>(i), 0);
    ASSERT_NE(f, nullptr);
    ASSERT_EQ(zip_fread(f, bytes.data(), st.size), static_cast<zip_int64_t>(st.size));
    zip_fclose(f);
    std::string key = st.name;
    ASSERT_TRUE(key.size() > 4 && key.ends_with(".npy")) << key;
    key.resize(key.size() - 4);
    auto theirs = ParseNpy(bytes, key);
    ASSERT_TRUE(theirs.ok()) << theirs.status().ToString();
    auto mine = ours->Read(key);
    ASSERT_TRUE(mine.ok()) << mine.status().ToString();
    EXPECT_EQ(mine->shape, theirs->shape) << key;
    EXPECT_EQ(mine->data, theirs->data) << key;
    EXPECT_EQ(mine->dtype, theirs->dtype) << key;
  }
  zip_close(archive);
}

}  // namespace
}  // namespace hybridmap
