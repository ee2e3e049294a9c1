#include "hybridmap/io/ply.h"

#include <gtest/gtest.h>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

fs::path Fixture(const char* name) { return testing::SourceDir() / "tests/fixtures/io" / name; }

TriangleMesh TestMesh(bool colors, bool normals) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1.5f, 0, 0}, {0, 2.25f, 0}, {0.1f, 0.2f, 1.0f / 3.0f}};
  mesh.triangles = {{0, 1, 2}, {0, 1, 3}, {1, 2, 3}};
  if (colors) mesh.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {12, 34, 56}};
  if (normals) mesh.ComputeVertexNormals();
  return mesh;
}

void ExpectSameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(Ply, MeshRoundTripBinaryAndAscii) {
  TempDir dir;
  for (const PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kAscii}) {
    for (const bool colors : {false, true}) {
      for (const bool normals : {false, true}) {
        const TriangleMesh mesh = TestMesh(colors, normals);
        const fs::path path = dir / "m.ply";
        ASSERT_TRUE(WritePly(path, mesh, format).ok());
        const std::string text = ReadFile(path);
        EXPECT_NE(text.find(format == PlyFormat::kAscii ? "format ascii 1.0"
                                                        : "format binary_little_endian 1.0"),
                  std::string::npos);
        EXPECT_EQ(text.find("property uchar red") != std::string::npos, colors);
        EXPECT_EQ(text.find("property float nx") != std::string::npos, normals);
        const StatusOr<TriangleMesh> read = ReadPlyMesh(path);
        ASSERT_TRUE(read.ok()) << read.status().ToString();
        ExpectSameMesh(*read, mesh);
      }
    }
  }
}

TEST(Ply, PointCloudRoundTrip) {
  TempDir dir;
  PointCloud cloud;
  cloud.points = {{1, 2, 3}, {-4, 5.5f, 6e-3f}};
  cloud.colors = {{1, 2, 3}, {250, 251, 252}};
  cloud.normals = {{0, 0, 1}, {1, 0, 0}};
  for (const PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kAscii}) {
    ASSERT_TRUE(WritePly(dir / "c.ply", cloud, format).ok());
    EXPECT_EQ(ReadFile(dir / "c.ply").find("element face"), std::string::npos);
    const StatusOr<PointCloud> read = ReadPlyPointCloud(dir / "c.ply");
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    EXPECT_EQ(read->points, cloud.points);
    EXPECT_EQ(read->colors, cloud.colors);
    EXPECT_EQ(read->normals, cloud.normals);
    const StatusOr<TriangleMesh> as_mesh = ReadPlyMesh(dir / "c.ply");
    ASSERT_TRUE(as_mesh.ok());
    EXPECT_TRUE(as_mesh->triangles.empty());
  }
  // A mesh file read as a point cloud keeps its vertices.
  ASSERT_TRUE(WritePly(dir / "m.ply", TestMesh(true, false)).ok());
  const StatusOr<PointCloud> vertices = ReadPlyPointCloud(dir / "m.ply");
  ASSERT_TRUE(vertices.ok());
  EXPECT_EQ(vertices->size(), 4u);
}

TEST(Ply, WriterRejectsInconsistentMeshes) {
  TempDir dir;
  TriangleMesh mesh = TestMesh(true, false);
  mesh.colors.pop_back();
  HM_EXPECT_ERROR_CONTAINS(WritePly(dir / "bad.ply", mesh), "colours");
  mesh = TestMesh(false, false);
  mesh.triangles.push_back({0, 1, 4});
  HM_EXPECT_ERROR_CONTAINS(WritePly(dir / "bad.ply", mesh), "triangle 3");
  HM_EXPECT_ERROR_CONTAINS(WritePly(dir / "no" / "dir.ply", TestMesh(false, false)), "dir.ply");
}

TEST(Ply, ReadsHandWrittenAsciiFixture) {
  const StatusOr<TriangleMesh> mesh = ReadPlyMesh(Fixture("quad_ascii.ply"));
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ASSERT_EQ(mesh->vertices.size(), 5u);
  EXPECT_EQ(mesh->vertices[4], Eigen::Vector3f(0.5f, 0.5f, 1.0f));
  ASSERT_EQ(mesh->colors.size(), 5u);
  EXPECT_EQ(mesh->colors[4], (Rgb8{10, 20, 30}));
  EXPECT_TRUE(mesh->normals.empty());
  // The quad is fan-triangulated.
  ASSERT_EQ(mesh->triangles.size(), 3u);
  EXPECT_EQ(mesh->triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(mesh->triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(mesh->triangles[2], Eigen::Vector3i(0, 1, 4));
}

TEST(Ply, ReadsBinaryBigEndianFixture) {
  const StatusOr<TriangleMesh> mesh = ReadPlyMesh(Fixture("tetra_binary_be.ply"));
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ASSERT_EQ(mesh->vertices.size(), 4u);
  EXPECT_EQ(mesh->vertices[3], Eigen::Vector3f(0, 0, 1));
  ASSERT_EQ(mesh->normals.size(), 4u);
  EXPECT_EQ(mesh->normals[0], Eigen::Vector3f(0, 0, 1));
  ASSERT_EQ(mesh->colors.size(), 4u);
  EXPECT_EQ(mesh->colors[0], (Rgb8{255, 0, 0}));
  EXPECT_EQ(mesh->colors[3], (Rgb8{128, 128, 128}));
  ASSERT_EQ(mesh->triangles.size(), 4u);
  EXPECT_EQ(mesh->triangles[0], Eigen::Vector3i(0, 2, 1));
  EXPECT_EQ(mesh->triangles[3], Eigen::Vector3i(1, 2, 3));
}

TEST(Ply, MissingAndBadHeaderNameFileAndLine) {
  TempDir dir;
  const StatusOr<TriangleMesh> missing = ReadPlyMesh(dir / "none.ply");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  HM_EXPECT_ERROR_CONTAINS(missing.status(), "none.ply");

  WriteFile(dir / "a.ply", "obj\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "a.ply").status(), "a.ply:1");
  WriteFile(dir / "b.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "b.ply").status(), "b.ply:4");
  WriteFile(dir / "c.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "c.ply").status(), "end_header");
  WriteFile(dir / "d.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "end_header\n1 2\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "d.ply").status(), "d.ply:3");  // no z
  WriteFile(dir / "e.ply", "ply\r\nformat binary_middle_endian 1.0\r\nend_header\r\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "e.ply").status(), "e.ply:2");
}

TEST(Ply, TruncatedAndOutOfRangeDataNameTheElement) {
  TempDir dir;
  ASSERT_TRUE(WritePly(dir / "m.ply", TestMesh(true, true)).ok());
  const std::string good = ReadFile(dir / "m.ply");
  WriteFile(dir / "trunc.ply", good.substr(0, good.size() - 5));
  const Status truncated = ReadPlyMesh(dir / "trunc.ply").status();
  EXPECT_EQ(truncated.code(), StatusCode::kDataLoss);
  HM_EXPECT_ERROR_CONTAINS(truncated, "trunc.ply");
  HM_EXPECT_ERROR_CONTAINS(truncated, "element 'face' entry 2");
  HM_EXPECT_ERROR_CONTAINS(truncated, "truncated");

  const std::string big = ReadFile(Fixture("tetra_binary_be.ply"));
  WriteFile(dir / "big_trunc.ply", big.substr(0, big.size() - 40));
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "big_trunc.ply").status(), "element 'face'");
  WriteFile(dir / "vtrunc.ply", big.substr(0, big.find("end_header") + 30));
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "vtrunc.ply").status(), "element 'vertex' entry 0");

  WriteFile(dir / "range.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n");
  const Status range = ReadPlyMesh(dir / "range.ply").status();
  HM_EXPECT_ERROR_CONTAINS(range, "range.ply");
  HM_EXPECT_ERROR_CONTAINS(range, "element 'face' entry 1");
  HM_EXPECT_ERROR_CONTAINS(range, "vertex index 3");

  WriteFile(dir / "token.ply",
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n0 0 0\n1 zero 0\n");
  const Status token = ReadPlyMesh(dir / "token.ply").status();
  HM_EXPECT_ERROR_CONTAINS(token, "line 9");
  HM_EXPECT_ERROR_CONTAINS(token, "'zero'");

  // A corrupt count must fail cleanly, not allocate the count.
  WriteFile(dir / "count.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n");
  HM_EXPECT_ERROR_CONTAINS(ReadPlyMesh(dir / "count.ply").status(), "truncated");
}

}  // namespace
}  // namespace hybridmap
