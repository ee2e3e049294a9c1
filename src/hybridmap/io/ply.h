#pragma once
/// PLY (Stanford polygon format) reading and writing for meshes and point clouds.
/// Coordinates are written as-is (world frame, metres, as float32); colours as uchar red green
/// blue; normals as float nx ny nz when present; faces as "list uchar int vertex_indices".
/// The reader accepts ascii, binary_little_endian and binary_big_endian files with vertex
/// properties x y z (float or double), optional nx ny nz, optional red green blue (uchar, or float
/// in 0..1), any other properties of any PLY scalar or list type (ignored), faces as a list named
/// vertex_indices or vertex_index (polygons fan-triangulated, fewer than 3 vertices dropped), and
/// other elements (skipped). Errors name the file and the header line or element entry.

#include <filesystem>

#include "hybridmap/core/mesh.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

enum class PlyFormat { kBinaryLittleEndian, kAscii };

/// Fails when colours or normals are neither empty nor one per vertex, or a triangle index is out
/// of range.
Status WritePly(const std::filesystem::path& path, const TriangleMesh& mesh,
                PlyFormat format = PlyFormat::kBinaryLittleEndian);
Status WritePly(const std::filesystem::path& path, const PointCloud& cloud,
                PlyFormat format = PlyFormat::kBinaryLittleEndian);

/// Reads vertices (with colours/normals when present) and faces. A file without a face element
/// gives a mesh without triangles.
StatusOr<TriangleMesh> ReadPlyMesh(const std::filesystem::path& path);
/// Reads the vertex element only (faces are skipped).
StatusOr<PointCloud> ReadPlyPointCloud(const std::filesystem::path& path);

}  // namespace hybridmap
