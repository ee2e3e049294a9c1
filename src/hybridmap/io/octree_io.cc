#include "hybridmap/io/octree_io.h"

#include <octomap/AbstractOcTree.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using io_internal::Quoted;

constexpr std::string_view kBinaryHeader = "# Octomap OcTree binary file";
constexpr std::string_view kFullHeader = "# Octomap OcTree file";
constexpr int kMaxTreeDepth = 16;  // OctoMap's key depth

struct OctreeHeader {
  std::string id;
  long long size = -1;
  double resolution = 0;
  size_t data_offset = 0;
};

// Parses the text header up to and including the "data" line.
StatusOr<OctreeHeader> ParseOctreeHeader(std::string_view bytes, const fs::path& path) {
  OctreeHeader header;
  size_t pos = 0;
  int line_number = 0;
  while (true) {
    const size_t newline = bytes.find('\n', pos);
    if (newline == std::string_view::npos) {
      return DataLossError(Quoted(path) + ": octree header has no 'data' line (truncated?)");
    }
    std::string_view line = bytes.substr(pos, newline - pos);
    pos = newline + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_number == 1 || line.empty() || line.front() == '#') continue;
    const std::vector<std::string_view> tokens = io_internal::SplitWhitespace(line);
    if (tokens.size() == 1 && tokens[0] == "data") break;
    const std::string where = path.string() + ":" + std::to_string(line_number);
    if (tokens.size() != 2) {
      return DataLossError(where + ": bad octree header line '" + std::string(line) + "'");
    }
    if (tokens[0] == "id") {
      header.id = std::string(tokens[1]);
    } else if (tokens[0] == "size") {
      if (!io_internal::ParseInt(tokens[1], &header.size) || header.size < 0) {
        return DataLossError(where + ": bad size '" + std::string(tokens[1]) + "'");
      }
    } else if (tokens[0] == "res") {
      if (!io_internal::ParseDouble(tokens[1], &header.resolution) || !(header.resolution > 0)) {
        return DataLossError(where + ": bad resolution '" + std::string(tokens[1]) + "'");
      }
    } else {
      return DataLossError(where + ": unknown octree header field '" + std::string(tokens[0]) +
                           "'");
    }
  }
  if (header.id.empty() || header.size < 0 || !(header.resolution > 0)) {
    return DataLossError(Quoted(path) + ": octree header lacks id, size or res");
  }
  header.data_offset = pos;
  return header;
}

// Walks the node stream without building a tree; false when it runs past the end or too deep.
// Full format: per node a 4-byte float log-odds and a 1-byte child mask, depth first.
bool CountFullNodes(std::string_view data, size_t* pos, int depth, long long* count) {
  if (depth > kMaxTreeDepth || *pos + 5 > data.size()) return false;
  const auto mask = static_cast<unsigned char>(data[*pos + 4]);
  *pos += 5;
  ++*count;
  for (int i = 0; i < 8; ++i) {
    if ((mask >> i) & 1) {
      if (!CountFullNodes(data, pos, depth + 1, count)) return false;
    }
  }
  return true;
}

// Binary format: per inner node 2 bytes holding a 2-bit code per child (01 occupied leaf, 10
// free leaf, 11 inner node whose own 2 bytes follow, depth first after both bytes).
bool CountBinaryNodes(std::string_view data, size_t* pos, int depth, long long* count) {
  if (depth > kMaxTreeDepth || *pos + 2 > data.size()) return false;
  const unsigned bits = static_cast<unsigned char>(data[*pos]) |
                        (static_cast<unsigned>(static_cast<unsigned char>(data[*pos + 1])) << 8);
  *pos += 2;
  ++*count;  // this node
  for (int i = 0; i < 8; ++i) {
    const unsigned code = (bits >> (2 * i)) & 3u;
    if (code == 1 || code == 2) ++*count;
  }
  for (int i = 0; i < 8; ++i) {
    if (((bits >> (2 * i)) & 3u) == 3u) {
      if (!CountBinaryNodes(data, pos, depth + 1, count)) return false;
    }
  }
  return true;
}

}  // namespace

Status WriteOctreeBt(const fs::path& path, const octomap::OcTree& tree) {
  std::ostringstream stream(std::ios::binary);
  if (!tree.writeBinaryConst(stream)) {
    return InternalError("OctoMap failed to serialise the octree for " + Quoted(path));
  }
  return WriteFileBytes(path, stream.str());
}

Status WriteOctreeOt(const fs::path& path, const octomap::OcTree& tree) {
  std::ostringstream stream(std::ios::binary);
  if (!tree.write(stream)) {
    return InternalError("OctoMap failed to serialise the octree for " + Quoted(path));
  }
  return WriteFileBytes(path, stream.str());
}

StatusOr<std::unique_ptr<octomap::OcTree>> ReadOctree(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string bytes, io_internal::ReadTextFile(path));
  const std::string_view view(bytes);
  const bool binary = view.starts_with(kBinaryHeader);
  const bool full = !binary && view.starts_with(kFullHeader);
  if (!binary && !full) {
    return DataLossError(Quoted(path) + ": not an OctoMap file (the first line must start with '" +
                         std::string(kBinaryHeader) + "' or '" + std::string(kFullHeader) + "')");
  }
  HM_ASSIGN_OR_RETURN(const OctreeHeader header, ParseOctreeHeader(view, path));
  if (header.id != "OcTree") {
    return InvalidArgumentError(Quoted(path) + " holds an octree of type '" + header.id +
                                "', expected 'OcTree'");
  }
  const std::string_view data = view.substr(header.data_offset);
  long long nodes = 0;
  size_t pos = 0;
  if (header.size > 0) {
    const bool complete =
        binary ? CountBinaryNodes(data, &pos, 0, &nodes) : CountFullNodes(data, &pos, 0, &nodes);
    if (!complete) {
      return DataLossError(Quoted(path) + ": octree data is truncated or corrupt (header says " +
                           std::to_string(header.size) + " nodes, " + std::to_string(data.size()) +
                           " data bytes)");
    }
  }
  if (nodes != header.size) {
    return DataLossError(Quoted(path) + ": octree data holds " + std::to_string(nodes) +
                         " nodes, the header says " + std::to_string(header.size));
  }

  std::istringstream stream(bytes, std::ios::binary);
  if (binary) {
    auto tree = std::make_unique<octomap::OcTree>(header.resolution);
    if (!tree->readBinary(stream)) {
      return DataLossError(Quoted(path) + ": OctoMap could not read the binary octree");
    }
    return tree;
  }
  std::unique_ptr<octomap::AbstractOcTree> abstract(octomap::AbstractOcTree::read(stream));
  if (abstract == nullptr) {
    return DataLossError(Quoted(path) + ": OctoMap could not read the octree");
  }
  auto* tree = dynamic_cast<octomap::OcTree*>(abstract.get());
  if (tree == nullptr) {
    return InvalidArgumentError(Quoted(path) + " holds an octree of type '" +
                                abstract->getTreeType() + "', expected 'OcTree'");
  }
  (void)abstract.release();  // now owned by the returned pointer
  return std::unique_ptr<octomap::OcTree>(tree);
}

}  // namespace hybridmap
