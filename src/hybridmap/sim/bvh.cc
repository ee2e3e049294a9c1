#include "hybridmap/sim/bvh.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace hybridmap::sim {

int BvhClip::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void BvhClip::Pose(int f, std::vector<Eigen::Quaterniond>* rot,
                   std::vector<Eigen::Vector3d>* pos) const {
  const std::vector<double>& values = frames[static_cast<size_t>(f)];
  rot->resize(joints.size());
  pos->resize(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {
    const BvhJoint& joint = joints[j];
    Eigen::Quaterniond local = Eigen::Quaterniond::Identity();
    Eigen::Vector3d translation = joint.offset;
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double v = values[static_cast<size_t>(joint.first_channel) + c];
      const int kind = joint.channels[c];
      if (kind < 3) {
        translation[kind] += v;
      } else {
        local = local * Eigen::Quaterniond(
                            Eigen::AngleAxisd(v * M_PI / 180.0, Eigen::Vector3d::Unit(kind - 3)));
      }
    }
    if (joint.parent < 0) {
      (*rot)[j] = local;
      (*pos)[j] = translation;
    } else {
      (*rot)[j] = (*rot)[joint.parent] * local;
      (*pos)[j] = (*pos)[joint.parent] + (*rot)[joint.parent] * translation;
    }
  }
}

StatusOr<BvhClip> ReadBvh(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("cannot open BVH file '" + path.string() + "'");
  BvhClip clip;
  std::string token;
  std::vector<int> stack;
  int channel_count = 0;
  int line_hint = 0;
  auto fail = [&](const std::string& what) {
    return DataLossError("BVH file '" + path.string() + "': " + what + " (near token " +
                         std::to_string(line_hint) + ")");
  };
  bool end_site = false;
  std::vector<Eigen::Vector3d> end_offsets;
  while (in >> token) {
    ++line_hint;
    if (token == "HIERARCHY") continue;
    if (token == "ROOT" || token == "JOINT") {
      BvhJoint j;
      in >> j.name;
      j.parent = stack.empty() ? -1 : stack.back();
      clip.joints.push_back(j);
      end_offsets.push_back(Eigen::Vector3d::Zero());
    } else if (token == "End") {
      in >> token;  // "Site"
      end_site = true;
    } else if (token == "{") {
      if (end_site) {
        stack.push_back(-2);
      } else {
        stack.push_back(static_cast<int>(clip.joints.size()) - 1);
      }
    } else if (token == "}") {
      if (stack.empty()) return fail("unbalanced '}'");
      if (stack.back() == -2) end_site = false;
      stack.pop_back();
    } else if (token == "OFFSET") {
      Eigen::Vector3d o;
      if (!(in >> o.x() >> o.y() >> o.z())) return fail("bad OFFSET");
      if (end_site) {
        end_offsets[clip.joints.size() - 1] = o;
      } else {
        if (clip.joints.empty()) return fail("OFFSET before a joint");
        clip.joints.back().offset = o;
      }
    } else if (token == "CHANNELS") {
      int n = 0;
      if (!(in >> n) || n < 0 || n > 6 || clip.joints.empty()) return fail("bad CHANNELS");
      BvhJoint& j = clip.joints.back();
      j.first_channel = channel_count;
      for (int i = 0; i < n; ++i) {
        in >> token;
        const int axis = token[0] - 'X';
        if (axis < 0 || axis > 2) return fail("unknown channel '" + token + "'");
        if (token.find("position") != std::string::npos) {
          j.channels.push_back(axis);
        } else if (token.find("rotation") != std::string::npos) {
          j.channels.push_back(3 + axis);
        } else {
          return fail("unknown channel '" + token + "'");
        }
      }
      channel_count += n;
    } else if (token == "MOTION") {
      break;
    } else {
      return fail("unexpected token '" + token + "'");
    }
  }
  int frame_count = 0;
  std::string label;
  in >> label >> frame_count;  // "Frames:" N
  if (label != "Frames:" || frame_count <= 0) return fail("missing 'Frames:'");
  in >> label >> token >> clip.frame_time_s;  // "Frame Time:" dt
  if (clip.frame_time_s <= 0) return fail("bad 'Frame Time:'");
  clip.frames.resize(static_cast<size_t>(frame_count));
  for (auto& frame : clip.frames) {
    frame.resize(static_cast<size_t>(channel_count));
    for (double& v : frame) {
      if (!(in >> v)) return fail("motion data ends early");
    }
  }
  // Rest directions: down the first child until an offset is non-zero.
  for (size_t j = 0; j < clip.joints.size(); ++j) {
    int current = static_cast<int>(j);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    while (sum.norm() < 1e-6) {
      int child = -1;
      for (size_t k = static_cast<size_t>(current) + 1; k < clip.joints.size(); ++k) {
        if (clip.joints[k].parent == current) {
          child = static_cast<int>(k);
          break;
        }
      }
      if (child < 0) {
        sum += end_offsets[static_cast<size_t>(current)];
        break;
      }
      sum += clip.joints[static_cast<size_t>(child)].offset;
      current = child;
    }
    clip.joints[j].rest_direction = sum;
  }
  return clip;
}

}  // namespace hybridmap::sim
