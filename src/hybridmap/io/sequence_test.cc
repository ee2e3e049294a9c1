#include "hybridmap/io/sequence.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "hybridmap/io/image_io.h"
#include "hybridmap/io/io_test_util.h"
#include "hybridmap/io/sequence_writer.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::WriteFile;

constexpr int kW = 8;
constexpr int kH = 6;

// What the library logs while it lives.
class LogCapture {
 public:
  LogCapture() : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(text_)) {
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~LogCapture() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  std::string text() const { return text_.str(); }

 private:
  std::ostringstream text_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
};

PinholeCamera TinyCamera(int w = kW, int h = kH) {
  PinholeCamera c;
  c.width = w;
  c.height = h;
  c.fx = 10.5;
  c.fy = 11.25;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  return c;
}

ColorImage TinyColor(int seed, int w = kW, int h = kH) {
  ColorImage image(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      image(x, y) = Rgb8{static_cast<std::uint8_t>(seed * 50 + x), static_cast<std::uint8_t>(y * 9),
                         static_cast<std::uint8_t>(255 - seed)};
    }
  }
  return image;
}

// Depth in whole millimetres so that it survives the 16-bit PNG exactly.
DepthImage TinyDepth(int seed, int w = kW, int h = kH) {
  DepthImage depth(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int mm = (x + y) % 5 == 0 ? 0 : 500 + 37 * x + 11 * y + seed;
      depth(x, y) = static_cast<float>(mm / 1000.0);
    }
  }
  return depth;
}

Rigid3d TestPose(int i) {
  return Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1 + 0.3 * i, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(0.1 * i, -0.2, 1.0 / 3.0 + i));
}

std::string MatrixLine(const Eigen::Matrix4d& m) {
  std::string s;
  char buffer[64];
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buffer, sizeof(buffer), "%s%.17g", s.empty() ? "" : " ", m(r, c));
      s += buffer;
    }
  }
  return s;
}

std::string MatrixRows(const Eigen::Matrix4d& m, const char* eol) {
  std::string s;
  char buffer[128];
  for (int r = 0; r < 4; ++r) {
    std::snprintf(buffer, sizeof(buffer), "%.17g %.17g %.17g %.17g%s", m(r, 0), m(r, 1), m(r, 2),
                  m(r, 3), eol);
    s += buffer;
  }
  return s;
}

// Element-wise on the 4x4 matrices (an angle from acos would be too coarse near 0).
void ExpectPoseNear(const Rigid3d& a, const Rigid3d& b, double tol = 1e-12) {
  EXPECT_LT((a.Matrix() - b.Matrix()).cwiseAbs().maxCoeff(), tol) << "\n"
                                                                  << a.Matrix() << "\nvs\n"
                                                                  << b.Matrix();
}

// ---------------------------------------------------------------------------------------------

TEST(SequenceFormat, ParseAndName) {
  for (const char* name : {"auto", "hybridmap", "tum", "scannet", "dvmvs"}) {
    const StatusOr<SequenceFormat> f = ParseSequenceFormat(name);
    ASSERT_TRUE(f.ok()) << name;
    EXPECT_EQ(SequenceFormatName(*f), name);
  }
  EXPECT_EQ(*ParseSequenceFormat("TUM"), SequenceFormat::kTumRgbd);
  const StatusOr<SequenceFormat> bad = ParseSequenceFormat("kitti");
  HM_EXPECT_ERROR_CONTAINS(bad.status(), "kitti");
  HM_EXPECT_ERROR_CONTAINS(bad.status(), "dvmvs");
}

TEST(SequenceFormat, DetectListsWhatWasLookedFor) {
  TempDir dir;
  const StatusOr<SequenceFormat> none = DetectSequenceFormat(dir.path());
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
  const std::string dir_name = dir.path().string();
  for (const std::string& needle :
       {std::string("calib.json"), std::string("rgb.txt"), std::string("intrinsic_color.txt"),
        std::string("poses.txt"), dir_name}) {
    HM_EXPECT_ERROR_CONTAINS(none.status(), needle);
  }
  HM_EXPECT_ERROR_CONTAINS(DetectSequenceFormat(dir / "missing").status(), "missing");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir / "missing").status(), "missing");
}

TEST(SequenceFormat, DetectSaysWhatEachLayoutLacks) {
  TempDir dir;
  WriteFile(dir / "calib.json", "{}");
  WriteFile(dir / "frame-000638.color.png", "");
  WriteFile(dir / "frame-000639.color.jpg", "");
  WriteFile(dir / "rgb.txt", "");
  const Status s = DetectSequenceFormat(dir.path()).status();
  HM_EXPECT_ERROR_CONTAINS(s, "hybridmap: missing frame-000000.color.png");
  HM_EXPECT_ERROR_CONTAINS(s, "start at frame-000638.color.png");
  HM_EXPECT_ERROR_CONTAINS(s, "numbered 0..N without gaps");
  HM_EXPECT_ERROR_CONTAINS(s, "1 colour frames are JPEG");
  HM_EXPECT_ERROR_CONTAINS(s, "tum: missing depth.txt, groundtruth.txt");
  HM_EXPECT_ERROR_CONTAINS(s, "scannet: missing color/, pose/, intrinsic/intrinsic_color.txt");
  HM_EXPECT_ERROR_CONTAINS(s, "dvmvs: missing images/, poses.txt, K.txt");
}

// ---------------------------------------------------------------------------------------------
// hybridmap layout.

TEST(HybridmapSequence, WriterRoundTripsExactly) {
  TempDir dir;
  const PinholeCamera color_camera = TinyCamera();
  const PinholeCamera depth_camera = TinyCamera(4, 3);
  StatusOr<SequenceWriter> writer = SequenceWriter::Create(dir / "seq", color_camera, depth_camera);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  std::vector<Frame> frames;
  for (int i = 0; i < 3; ++i) {
    Frame f;
    f.index = 100 + i;  // not used by the writer
    f.timestamp_s = 0.1 * i + 1.0 / 7.0;
    f.color = TinyColor(i);
    f.color_camera = color_camera;
    if (i != 1) {  // frame 1 is "monocular": no depth
      f.depth = TinyDepth(i, 4, 3);
      f.depth_camera = depth_camera;
    }
    f.world_from_camera = TestPose(i);
    ASSERT_TRUE(writer->Write(f).ok());
    frames.push_back(f);
  }
  EXPECT_EQ(writer->frames_written(), 3);
  const std::string calib = testing::ReadFile(dir / "seq" / "calib.json");
  EXPECT_NE(calib.find("\n    \"colour\": {"), std::string::npos) << calib;  // indent 4
  const std::string pose_text = testing::ReadFile(dir / "seq" / "frame-000002.pose.txt");
  EXPECT_EQ(pose_text.find('\r'), std::string::npos);
  EXPECT_EQ(std::count(pose_text.begin(), pose_text.end(), '\n'), 4);

  ASSERT_EQ(*DetectSequenceFormat(dir / "seq"), SequenceFormat::kHybridmap);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir / "seq");
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const FrameSource& seq = **source;
  EXPECT_EQ(seq.size(), 3);
  EXPECT_TRUE(seq.has_depth());
  EXPECT_EQ(seq.name(), "hybridmap:seq");
  for (int i = 0; i < 3; ++i) {
    const StatusOr<Frame> f = seq.Read(i);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->index, i);
    EXPECT_EQ(f->timestamp_s, frames[i].timestamp_s);
    EXPECT_EQ(f->color, frames[i].color);
    EXPECT_EQ(f->color_camera, color_camera);
    ASSERT_EQ(f->depth.has_value(), frames[i].depth.has_value()) << i;
    if (f->depth.has_value()) {
      EXPECT_EQ(*f->depth, *frames[i].depth);
      EXPECT_EQ(f->depth_camera, depth_camera);
    }
    ExpectPoseNear(f->world_from_camera, frames[i].world_from_camera, 1e-15);
  }
  HM_EXPECT_ERROR_CONTAINS(seq.Read(3).status(), "3");
  EXPECT_FALSE(seq.Read(-1).ok());

  // The writer refuses to overwrite, and checks image sizes and depth.
  EXPECT_EQ(SequenceWriter::Create(dir / "seq", color_camera, std::nullopt).status().code(),
            StatusCode::kFailedPrecondition);
  StatusOr<SequenceWriter> mono = SequenceWriter::Create(dir / "mono", color_camera, std::nullopt);
  ASSERT_TRUE(mono.ok());
  HM_EXPECT_ERROR_CONTAINS(mono->Write(frames[0]), "without a depth camera");
  Frame wrong = frames[1];
  wrong.color = TinyColor(0, 5, 5);
  HM_EXPECT_ERROR_CONTAINS(mono->Write(wrong), "5x5");
}

TEST(HybridmapSequence, MonocularWithoutDepthFilesAndDefaultTimestamps) {
  TempDir dir;
  StatusOr<SequenceWriter> writer = SequenceWriter::Create(dir.path(), TinyCamera(), std::nullopt);
  ASSERT_TRUE(writer.ok());
  for (int i = 0; i < 2; ++i) {
    Frame f;
    f.color = TinyColor(i);
    f.world_from_camera = TestPose(i);
    ASSERT_TRUE(writer->Write(f).ok());
  }
  fs::remove(dir / "timestamps.txt");
  LogCapture log;
  StatusOr<std::unique_ptr<FrameSource>> source =
      OpenSequence(dir.path(), SequenceFormat::kHybridmap);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_NE(log.text().find("no timestamps.txt: its frames are taken as 30 fps"), std::string::npos)
      << "a missing timestamp file is a warning naming the rate assumed: " << log.text();
  EXPECT_FALSE((*source)->has_depth());
  const StatusOr<Frame> f = (*source)->Read(1);
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->depth.has_value());
  EXPECT_DOUBLE_EQ(f->timestamp_s, 1.0 / 30.0);
}

// A hand-made hybridmap folder (as the original system wrote it).
void MakeHandMadeHybridmap(const fs::path& dir, int n, const char* eol) {
  WriteFile(dir / "calib.json",
            R"({"colour": {"width": 8, "height": 6, "fx": 10, "fy": 10, "cx": 3.5, "cy": 2.5}})");
  for (int i = 0; i < n; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.", i);
    ASSERT_TRUE(WriteColorPng(dir / (std::string(name) + "color.png"), TinyColor(i)).ok());
    ASSERT_TRUE(WriteDepthPng(dir / (std::string(name) + "depth.png"), TinyDepth(i)).ok());
    WriteFile(dir / (std::string(name) + "pose.txt"), MatrixRows(TestPose(i).Matrix(), eol));
  }
}

TEST(HybridmapSequence, PeopleMasksAreReadWhenPresent) {
  TempDir dir;
  MakeHandMadeHybridmap(dir.path(), 2, "\n");
  Mask mask(8, 6, 0);
  mask(3, 2) = kMaskOn;
  ASSERT_TRUE(WriteMaskPng(dir / "frame-000001.mask.png", mask).ok());
  auto source = OpenSequence(dir.path(), SequenceFormat::kHybridmap);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_FALSE((*source)->Read(0)->people_mask.has_value());
  const StatusOr<Frame> f = (*source)->Read(1);
  ASSERT_TRUE(f.ok());
  ASSERT_TRUE(f->people_mask.has_value());
  EXPECT_EQ(*f->people_mask, mask);
  ASSERT_TRUE(WriteMaskPng(dir / "frame-000000.mask.png", Mask(4, 4, 0)).ok());
  auto again = OpenSequence(dir.path(), SequenceFormat::kHybridmap);
  ASSERT_TRUE(again.ok());
  const StatusOr<Frame> bad = (*again)->Read(0);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("frame-000000.mask.png"), std::string::npos);
}

TEST(HybridmapSequence, PoseLineEndingsAndTheLastRow) {
  for (const char* eol : {"\r", "\n", "\r\n"}) {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, eol);
    // A last row within 1e-6 of 0 0 0 1 is made exactly that.
    Eigen::Matrix4d m = TestPose(1).Matrix();
    m.row(3) << 1e-9, 0, 0, 0.9999999;
    WriteFile(dir / "frame-000001.pose.txt", MatrixRows(m, eol));
    StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    ASSERT_EQ((*source)->size(), 2);
    for (int i = 0; i < 2; ++i) {
      const StatusOr<Frame> f = (*source)->Read(i);
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      ExpectPoseNear(f->world_from_camera, TestPose(i));
      ASSERT_TRUE(f->depth.has_value());
      EXPECT_EQ(f->depth_camera, f->color_camera);  // no "depth" section: the colour camera
    }
  }
  // A row-vector matrix (the transpose, its translation in the last row) is an error naming the
  // file and the line, not silently "fixed" by dropping the translation.
  TempDir dir;
  MakeHandMadeHybridmap(dir.path(), 2, "\n");
  WriteFile(dir / "frame-000001.pose.txt", MatrixRows(TestPose(1).Matrix().transpose(), "\n"));
  const StatusOr<std::unique_ptr<FrameSource>> transposed = OpenSequence(dir.path());
  ASSERT_FALSE(transposed.ok());
  HM_EXPECT_ERROR_CONTAINS(transposed.status(), "frame-000001.pose.txt");
  HM_EXPECT_ERROR_CONTAINS(transposed.status(), "line 4");
}

TEST(HybridmapSequence, AllZeroDepthMeansNoDepth) {
  TempDir dir;
  MakeHandMadeHybridmap(dir.path(), 2, "\n");
  ASSERT_TRUE(WriteDepthPng(dir / "frame-000001.depth.png", DepthImage(kW, kH, 0.0f)).ok());
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_TRUE((*source)->Read(0)->depth.has_value());
  EXPECT_FALSE((*source)->Read(1)->depth.has_value());
}

TEST(HybridmapSequence, OpenErrorsNameTheFile) {
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    WriteFile(dir / "calib.json",
              R"({"color": {"width": 8, "height": 6, "fx": 10, "fy": 10, "cx": 3.5, "cy": 2.5}})");
    const auto s = OpenSequence(dir.path(), SequenceFormat::kHybridmap).status();
    HM_EXPECT_ERROR_CONTAINS(s, "calib.json");
    HM_EXPECT_ERROR_CONTAINS(s, "found 'color': the key is 'colour'");
    HM_EXPECT_ERROR_CONTAINS(s, "\"fx\"");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 3, "\n");
    fs::remove(dir / "frame-000001.pose.txt");
    const auto s = OpenSequence(dir.path()).status();
    EXPECT_EQ(s.code(), StatusCode::kNotFound);
    HM_EXPECT_ERROR_CONTAINS(s, "frame-000001.pose.txt");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 3, "\n");
    fs::remove(dir / "frame-000001.color.png");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "frame-000001.color.png");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 3, "\n");
    fs::remove(dir / "frame-000002.depth.png");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "frame-000002.depth.png");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m(0, 0) = 2.0;  // not a rotation
    WriteFile(dir / "frame-000001.pose.txt", MatrixRows(m, "\n"));
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "frame-000001.pose.txt");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    WriteFile(dir / "frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1\n");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "frame-000000.pose.txt:3");
    WriteFile(dir / "frame-000000.pose.txt", "1 0 0 0\n0 1 zero 0\n0 0 1 0\n0 0 0 1\n");
    const auto s = OpenSequence(dir.path()).status();
    HM_EXPECT_ERROR_CONTAINS(s, "frame-000000.pose.txt:2");
    HM_EXPECT_ERROR_CONTAINS(s, "zero");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    WriteFile(
        dir / "calib.json",
        R"({"colour": {"width": 8, "height": 6, "fx": "ten", "fy": 10, "cx": 3.5, "cy": 2.5}})");
    const auto s = OpenSequence(dir.path()).status();
    HM_EXPECT_ERROR_CONTAINS(s, "calib.json");
    HM_EXPECT_ERROR_CONTAINS(s, "colour.fx");
    WriteFile(dir / "calib.json", "{\"colour\": {\"width\": 8,\n \"height\": 6,, }}");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "calib.json:2:");
    WriteFile(dir / "calib.json",
              R"({"colour": {"width": 9, "height": 6, "fx": 10, "fy": 10, "cx": 3.5, "cy": 2.5}})");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "frame-000000.color.png");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    WriteFile(dir / "timestamps.txt", "0 0.5\n1 abc\n");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "timestamps.txt:2");
    WriteFile(dir / "timestamps.txt", "0 0.5\n");
    HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "timestamps.txt");
  }
  {
    TempDir dir;
    MakeHandMadeHybridmap(dir.path(), 2, "\n");
    // A corrupt image is reported when the frame is read, naming the file.
    WriteFile(dir / "frame-000001.color.png", "garbage");
    StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
    ASSERT_TRUE(source.ok()) << source.status().ToString();
    HM_EXPECT_ERROR_CONTAINS((*source)->Read(1).status(), "frame-000001.color.png");
  }
}

// ---------------------------------------------------------------------------------------------
// TUM RGB-D.

Rigid3d TumGt(double t) {
  // Rotation about z growing with time, translation linear in time.
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(t, Eigen::Vector3d::UnitZ())),
                 Eigen::Vector3d(t, 2 * t, -t));
}

std::string TumGtLine(double t) {
  const Rigid3d p = TumGt(t);
  const Eigen::Quaterniond& q = p.rotation();
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "%.6f %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n", t,
                p.translation().x(), p.translation().y(), p.translation().z(), q.x(), q.y(), q.z(),
                q.w());
  return buffer;
}

void MakeTum(const fs::path& dir, int w, int h, bool with_calib) {
  WriteFile(dir / "rgb.txt",
            "# color images\n# file: 'tiny'\n# timestamp filename\n"
            "1.000000 rgb/1.000000.png\n1.100000 rgb/1.100000.png\n"
            "1.200000 rgb/1.200000.png\n1.300000 rgb/1.300000.png\n");
  WriteFile(dir / "depth.txt",
            "# depth maps\n1.005000 depth/1.005000.png\n1.110000 depth/1.110000.png\n"
            "1.250000 depth/1.250000.png\n1.300000 depth/1.300000.png\n");
  WriteFile(dir / "groundtruth.txt",
            "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n" + TumGtLine(0.95) +
                TumGtLine(1.05) + TumGtLine(1.15) + TumGtLine(1.25));
  if (with_calib) WriteFile(dir / "calib.txt", "# fx fy cx cy\n10 11 3.5 2.5\n");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  int seed = 0;
  for (const char* t : {"1.000000", "1.100000", "1.200000", "1.300000"}) {
    ASSERT_TRUE(
        WriteColorPng(dir / "rgb" / (std::string(t) + ".png"), TinyColor(seed++, w, h)).ok());
  }
  for (const char* t : {"1.005000", "1.110000", "1.250000", "1.300000"}) {
    DepthImage depth(w, h, 0.0f);
    depth(1, 1) = 1.0f;  // written with 1000 per metre: 1000, read with 5000: 0.2 m
    ASSERT_TRUE(WriteDepthPng(dir / "depth" / (std::string(t) + ".png"), depth).ok());
  }
}

TEST(TumSequence, AssociatesAndInterpolates) {
  TempDir dir;
  MakeTum(dir.path(), kW, kH, true);
  ASSERT_EQ(*DetectSequenceFormat(dir.path()), SequenceFormat::kTumRgbd);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const FrameSource& seq = **source;
  // 1.2 has no depth within 0.02 s; 1.3 is after the last ground truth.
  ASSERT_EQ(seq.size(), 2);
  EXPECT_TRUE(seq.has_depth());
  for (int i = 0; i < 2; ++i) {
    const StatusOr<Frame> f = seq.Read(i);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->index, i);
    const double t = 1.0 + 0.1 * i;
    EXPECT_DOUBLE_EQ(f->timestamp_s, t);
    EXPECT_EQ(f->color, TinyColor(i));
    EXPECT_DOUBLE_EQ(f->color_camera.fx, 10);
    EXPECT_DOUBLE_EQ(f->color_camera.fy, 11);
    ASSERT_TRUE(f->depth.has_value());
    EXPECT_FLOAT_EQ((*f->depth)(1, 1), 0.2f);
    EXPECT_EQ(f->depth_camera, f->color_camera);
    // Interpolation halfway between samples: slerp of rotations about z is exact here.
    ExpectPoseNear(f->world_from_camera, TumGt(t), 1e-6);
  }
}

TEST(TumSequence, DefaultIntrinsicsFromFolderName) {
  TempDir dir;
  const fs::path fr1 = dir / "rgbd_dataset_freiburg1_tiny";
  MakeTum(fr1, 640, 480, false);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(fr1, SequenceFormat::kTumRgbd);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const StatusOr<Frame> f = (*source)->Read(0);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_DOUBLE_EQ(f->color_camera.fx, 517.3);
  EXPECT_DOUBLE_EQ(f->color_camera.cy, 255.3);
  EXPECT_EQ(f->color_camera.width, 640);

  const fs::path other = dir / "my_recording";
  MakeTum(other, 640, 480, false);
  source = OpenSequence(other, SequenceFormat::kTumRgbd);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_DOUBLE_EQ((*source)->Read(0)->color_camera.fx, 525.0);
  EXPECT_DOUBLE_EQ((*source)->Read(0)->color_camera.cx, 319.5);
}

TEST(TumSequence, ErrorsNameFileAndLine) {
  TempDir dir;
  MakeTum(dir.path(), kW, kH, true);
  WriteFile(dir / "groundtruth.txt", "# gt\n" + TumGtLine(0.95) + "1.05 1 2 3 0 0 0\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "groundtruth.txt:3");
  MakeTum(dir.path(), kW, kH, true);
  WriteFile(dir / "rgb.txt", "1.0 rgb/1.000000.png\n1.1\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "rgb.txt:2");
  MakeTum(dir.path(), kW, kH, true);
  fs::remove(dir / "depth" / "1.110000.png");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "1.110000.png");
  MakeTum(dir.path(), kW, kH, true);
  fs::remove(dir / "depth.txt");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path(), SequenceFormat::kTumRgbd).status(),
                           "depth.txt");
  MakeTum(dir.path(), kW, kH, true);
  WriteFile(dir / "calib.txt", "10 11 3.5\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "calib.txt:1");
  MakeTum(dir.path(), kW, kH, true);
  WriteFile(dir / "groundtruth.txt", TumGtLine(5.0) + TumGtLine(6.0));
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "no frame");
}

// ---------------------------------------------------------------------------------------------
// ScanNet.

std::string Matrix4Text(const Eigen::Matrix4d& m) { return MatrixRows(m, "\n"); }

void MakeScanNet(const fs::path& dir) {
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
  fs::create_directories(dir / "pose");
  fs::create_directories(dir / "intrinsic");
  Eigen::Matrix4d kc = Eigen::Matrix4d::Identity();
  kc(0, 0) = 12;
  kc(1, 1) = 13;
  kc(0, 2) = 3.5;
  kc(1, 2) = 2.5;
  Eigen::Matrix4d kd = Eigen::Matrix4d::Identity();
  kd(0, 0) = 6;
  kd(1, 1) = 6.5;
  kd(0, 2) = 1.5;
  kd(1, 2) = 1.0;
  WriteFile(dir / "intrinsic" / "intrinsic_color.txt", Matrix4Text(kc));
  WriteFile(dir / "intrinsic" / "intrinsic_depth.txt", Matrix4Text(kd));
  for (const int n : {0, 1, 2, 10}) {
    const std::string s = std::to_string(n);
    ASSERT_TRUE(WriteColorJpeg(dir / "color" / (s + ".jpg"), TinyColor(n % 5)).ok());
    ASSERT_TRUE(WriteDepthPng(dir / "depth" / (s + ".png"), TinyDepth(n, 4, 3)).ok());
    WriteFile(dir / "pose" / (s + ".txt"),
              n == 1 ? "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
                       "-inf -inf -inf -inf\n"
                     : Matrix4Text(TestPose(n).Matrix()));
  }
}

TEST(ScanNetSequence, SortsNumericallySkipsInfPosesKeepsBothCameras) {
  TempDir dir;
  MakeScanNet(dir.path());
  ASSERT_EQ(*DetectSequenceFormat(dir.path()), SequenceFormat::kScanNet);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const FrameSource& seq = **source;
  ASSERT_EQ(seq.size(), 3);
  EXPECT_TRUE(seq.has_depth());
  const int expected[] = {0, 2, 10};
  for (int i = 0; i < 3; ++i) {
    const StatusOr<Frame> f = seq.Read(i);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->index, expected[i]);
    EXPECT_DOUBLE_EQ(f->timestamp_s, expected[i] / 30.0);
    EXPECT_EQ(f->color.width(), kW);
    EXPECT_DOUBLE_EQ(f->color_camera.fx, 12);
    ASSERT_TRUE(f->depth.has_value());
    EXPECT_EQ(f->depth->width(), 4);
    EXPECT_EQ(f->depth_camera.width, 4);
    EXPECT_DOUBLE_EQ(f->depth_camera.fy, 6.5);
    EXPECT_EQ(*f->depth, TinyDepth(expected[i], 4, 3));
    ExpectPoseNear(f->world_from_camera, TestPose(expected[i]), 1e-12);
  }
}

TEST(ScanNetSequence, ErrorsNameTheFile) {
  TempDir dir;
  MakeScanNet(dir.path());
  fs::remove(dir / "intrinsic" / "intrinsic_depth.txt");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "intrinsic_depth.txt");
  MakeScanNet(dir.path());
  fs::remove(dir / "pose" / "10.txt");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "10.txt");
  MakeScanNet(dir.path());
  fs::remove(dir / "depth" / "2.png");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "2.png");
  MakeScanNet(dir.path());
  WriteFile(dir / "pose" / "2.txt", "1 0 0 0\n0 1 0 0\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "2.txt:2");
}

// ---------------------------------------------------------------------------------------------
// DeepVideoMVS.

void MakeDvmvs(const fs::path& dir) {
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "depth");
  std::string poses;
  for (const int n : {3, 5, 12}) {
    char name[32];
    std::snprintf(name, sizeof(name), "%05d.png", n);
    ASSERT_TRUE(WriteColorPng(dir / "images" / name, TinyColor(n % 5)).ok());
    ASSERT_TRUE(WriteDepthPng(dir / "depth" / name, TinyDepth(n)).ok());
    poses += MatrixLine(TestPose(n).Matrix()) + "\n";
  }
  WriteFile(dir / "poses.txt", poses);
  WriteFile(dir / "K.txt", "1.05e+01 0 3.5\n0 1.1e+01 2.5\n0 0 1\n");
}

TEST(DeepVideoMvsSequence, ReadsTinySequence) {
  TempDir dir;
  MakeDvmvs(dir.path());
  ASSERT_EQ(*DetectSequenceFormat(dir.path()), SequenceFormat::kDeepVideoMvs);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir.path());
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  ASSERT_EQ((*source)->size(), 3);
  const int expected[] = {3, 5, 12};
  for (int i = 0; i < 3; ++i) {
    const StatusOr<Frame> f = (*source)->Read(i);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_EQ(f->index, expected[i]);
    EXPECT_DOUBLE_EQ(f->timestamp_s, i / 30.0);
    EXPECT_EQ(f->color, TinyColor(expected[i] % 5));
    EXPECT_DOUBLE_EQ(f->color_camera.fx, 10.5);
    ASSERT_TRUE(f->depth.has_value());
    EXPECT_EQ(*f->depth, TinyDepth(expected[i]));
    ExpectPoseNear(f->world_from_camera, TestPose(expected[i]), 1e-12);
  }
}

TEST(DeepVideoMvsSequence, ErrorsNameTheFile) {
  TempDir dir;
  MakeDvmvs(dir.path());
  WriteFile(dir / "poses.txt", MatrixLine(TestPose(0).Matrix()) + "\n");
  const auto count = OpenSequence(dir.path()).status();
  HM_EXPECT_ERROR_CONTAINS(count, "poses.txt");
  HM_EXPECT_ERROR_CONTAINS(count, "1 poses");
  MakeDvmvs(dir.path());
  WriteFile(dir / "poses.txt", MatrixLine(TestPose(0).Matrix()) + "\n1 2 3\n" +
                                   MatrixLine(TestPose(0).Matrix()) + "\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "poses.txt:2");
  MakeDvmvs(dir.path());
  WriteFile(dir / "K.txt", "10 0 3.5\n0 10 2.5\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "K.txt");
  MakeDvmvs(dir.path());
  WriteFile(dir / "K.txt", "-10 0 3.5\n0 10 2.5\n0 0 1\n");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "K.txt");
  MakeDvmvs(dir.path());
  fs::remove(dir / "depth" / "00005.png");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir.path()).status(), "00005.png");
}

// The embedded default dataset (40 frames of the DeepVideoMVS HoloLens sample).
TEST(EmbeddedDataset, HoloLensSubsetOpens) {
  const fs::path dir = testing::SourceDir() / "data" / "hololens-000-subset";
  const StatusOr<SequenceFormat> format = DetectSequenceFormat(dir);
  ASSERT_TRUE(format.ok()) << format.status().ToString();
  EXPECT_EQ(*format, SequenceFormat::kDeepVideoMvs);
  StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(dir, *format);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_EQ((*source)->size(), 40);
  EXPECT_TRUE((*source)->has_depth());
  const StatusOr<Frame> f = (*source)->Read(0);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->index, 3);
  EXPECT_EQ(f->color.width(), 540);
  EXPECT_EQ(f->color.height(), 360);
  EXPECT_NEAR(f->color_camera.fx, 495.5677570093457689, 1e-9);
  EXPECT_NEAR(f->color_camera.fy, 495.4819626168223863, 1e-9);
  EXPECT_NEAR(f->color_camera.cx, 269.5028971962616424, 1e-9);
  EXPECT_NEAR(f->color_camera.cy, 169.1941121495327138, 1e-9);
  ASSERT_TRUE(f->depth.has_value());
  EXPECT_EQ(f->depth->width(), 540);
  EXPECT_GT(static_cast<double>(CountValid(*f->depth)) / f->depth->size(), 0.5);
  const Eigen::Matrix4d m = f->world_from_camera.Matrix();
  EXPECT_NEAR((m.topLeftCorner<3, 3>().determinant()), 1.0, 1e-6);
  EXPECT_NEAR(m(0, 3), -1.943120000000000402, 1e-9);
  const StatusOr<Frame> last = (*source)->Read(39);
  ASSERT_TRUE(last.ok()) << last.status().ToString();
  EXPECT_EQ(last->index, 81);
}

}  // namespace
}  // namespace hybridmap
