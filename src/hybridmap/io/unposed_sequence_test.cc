// Inputs without poses: a folder of images and a video file, each with a calibration.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "hybridmap/io/camera_calibration.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/io_test_util.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::WriteFile;

ColorImage Pattern(int i, int w = 320, int h = 240) {
  ColorImage image(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      image(x, y) = {static_cast<std::uint8_t>((x + 20 * i) % 256),
                     static_cast<std::uint8_t>((y * 2) % 256), static_cast<std::uint8_t>(40 * i)};
    }
  }
  return image;
}

fs::path WriteCalibration(const TempDir& dir, int w, int h, double k1 = 0) {
  CameraCalibration c;
  c.camera = {w, h, 250, 250, (w - 1) / 2.0, (h - 1) / 2.0};
  c.k1 = k1;
  EXPECT_TRUE(WriteCameraCalibration(dir / "calib.yaml", c).ok());
  return dir / "calib.yaml";
}

double MeanAbsDifference(const ColorImage& a, const ColorImage& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sum += std::abs(a.data()[i].r - b.data()[i].r) + std::abs(a.data()[i].g - b.data()[i].g) +
           std::abs(a.data()[i].b - b.data()[i].b);
  }
  return sum / (3.0 * a.size());
}

TEST(ImageFolder, ImagesInNaturalOrderWithTheirTimesAndNoPoses) {
  TempDir dir;
  fs::create_directories(dir / "images");
  for (const int i : {10, 2, 1}) {
    ASSERT_TRUE(
        WriteColorPng(dir / "images" / ("frame" + std::to_string(i) + ".png"), Pattern(i)).ok());
  }
  WriteFile(dir / "times.txt", "# name t\nframe1.png 5.0\nframe2.png 5.1\nframe10.png 5.3\n");
  UnposedInputOptions options;
  options.calibration = WriteCalibration(dir, 320, 240).string();
  options.timestamps = dir / "times.txt";
  auto source = OpenSequence(dir / "images", SequenceFormat::kImages, options);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_FALSE((*source)->has_poses());
  EXPECT_FALSE((*source)->has_depth());
  ASSERT_EQ((*source)->size(), 3);
  const StatusOr<Frame> last = (*source)->Read(2);
  ASSERT_TRUE(last.ok());
  EXPECT_DOUBLE_EQ(last->timestamp_s, 5.3);
  EXPECT_EQ(last->color, Pattern(10)) << "frame10 comes after frame2";
  // Without a timestamp file, the rate, said in a warning.
  options.timestamps.clear();
  options.fps = 4;
  source = OpenSequence(dir / "images", SequenceFormat::kImages, options);
  ASSERT_TRUE(source.ok());
  EXPECT_DOUBLE_EQ((*source)->Read(1)->timestamp_s, 0.25);
}

TEST(ImageFolder, TheCalibrationUndistortsAndMustFitTheImages) {
  TempDir dir;
  fs::create_directories(dir / "images");
  ASSERT_TRUE(WriteColorPng(dir / "images" / "0.png", Pattern(0)).ok());
  UnposedInputOptions options;
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir / "images", SequenceFormat::kImages, options).status(),
                           "no camera calibration");
  options.calibration = "tello";
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir / "images", SequenceFormat::kImages, options).status(),
                           "960x720");
  options.calibration = WriteCalibration(dir, 320, 240, -0.2).string();
  auto source = OpenSequence(dir / "images", SequenceFormat::kImages, options);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  const Frame f = *(*source)->Read(0);
  EXPECT_NE(f.color, Pattern(0)) << "undistorted";
  EXPECT_NE(f.color_camera.fx, 250.0) << "the undistorted images' own pinhole camera";
}

TEST(Video, FramesAndTimesAsOpenCvDecodesThem) {
  TempDir dir;
  const fs::path video = dir / "clip.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0,
                           cv::Size(320, 240));
    ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG";
    for (int i = 0; i < 12; ++i) {
      const ColorImage p = Pattern(i);
      cv::Mat rgb(240, 320, CV_8UC3, const_cast<Rgb8*>(p.data())), bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      writer.write(bgr);
    }
  }
  UnposedInputOptions options;
  options.calibration = WriteCalibration(dir, 320, 240).string();
  auto source = OpenSequence(video, SequenceFormat::kAuto, options);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_FALSE((*source)->has_poses());
  ASSERT_EQ((*source)->size(), 12);
  EXPECT_NEAR((*source)->Read(5)->timestamp_s, 0.5, 1e-6);
  // The same pictures as OpenCV's own FFmpeg reader (a second implementation), in order, and
  // close to what was written (MJPG is lossy); reading back goes back to the start.
  cv::VideoCapture capture(video.string());
  ASSERT_TRUE(capture.isOpened());
  for (int i = 0; i < 12; ++i) {
    cv::Mat bgr, rgb;
    ASSERT_TRUE(capture.read(bgr));
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    ColorImage theirs(320, 240);
    std::memcpy(theirs.data(), rgb.data, theirs.size() * 3);
    const StatusOr<Frame> ours = (*source)->Read(i);
    ASSERT_TRUE(ours.ok()) << ours.status().ToString();
    EXPECT_LT(MeanAbsDifference(ours->color, theirs), 2.0) << "frame " << i;
    EXPECT_LT(MeanAbsDifference(ours->color, Pattern(i)), 8.0) << "frame " << i;
  }
  EXPECT_LT(MeanAbsDifference((*source)->Read(0)->color, Pattern(0)), 8.0);
}

TEST(Video, BadVideosAreClearErrors) {
  TempDir dir;
  WriteFile(dir / "junk.mp4", std::string(4096, 'x'));
  UnposedInputOptions options;
  options.calibration = WriteCalibration(dir, 320, 240).string();
  const Status junk = OpenSequence(dir / "junk.mp4", SequenceFormat::kAuto, options).status();
  HM_EXPECT_ERROR_CONTAINS(junk, "junk.mp4");
  HM_EXPECT_ERROR_CONTAINS(OpenSequence(dir / "none.mp4", SequenceFormat::kAuto, options).status(),
                           "none.mp4");
}

}  // namespace
}  // namespace hybridmap
