#include "hybridmap/io/camera_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::TempDir;
using testing::WriteFile;

TEST(CameraCalibration, ReadsRosCameraInfoAndOpenCvFiles) {
  TempDir dir;
  WriteFile(dir / "ros.yaml",
            "image_width: 640\nimage_height: 480\ncamera_name: test\ncamera_matrix:\n  rows: 3\n"
            "  cols: 3\n  data: [500, 0, 320.5, 0, 501, 240.5, 0, 0, 1]\n"
            "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
            "  data: [-0.1, 0.02, 0.001, -0.002, 0]\n");
  StatusOr<CameraCalibration> c = ReadCameraCalibration(dir / "ros.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->camera.width, 640);
  EXPECT_DOUBLE_EQ(c->camera.fy, 501);
  EXPECT_DOUBLE_EQ(c->camera.cx, 320.5);
  EXPECT_DOUBLE_EQ(c->k1, -0.1);
  EXPECT_DOUBLE_EQ(c->p2, -0.002);
  EXPECT_TRUE(c->HasDistortion());
  // What OpenCV's FileStorage writes (its directive, its matrix tags) reads the same.
  WriteFile(dir / "opencv.yaml",
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320.5, 0., 501., 240.5, 0., "
            "0., 1. ]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
            "   data: [ -0.1, 0.02, 0.001, -0.002, 0. ]\n");
  StatusOr<CameraCalibration> o = ReadCameraCalibration(dir / "opencv.yaml");
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->camera, c->camera);
  EXPECT_DOUBLE_EQ(o->k2, 0.02);
  // And what we write.
  ASSERT_TRUE(WriteCameraCalibration(dir / "back.yaml", *c).ok());
  StatusOr<CameraCalibration> back = ReadCameraCalibration(dir / "back.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->camera, c->camera);
  EXPECT_DOUBLE_EQ(back->p1, c->p1);
}

TEST(CameraCalibration, ReadsOrbSlamSettings) {
  TempDir dir;
  WriteFile(dir / "orb.yaml",
            "%YAML:1.0\nCamera.type: \"PinHole\"\nCamera.fx: 517.306408\nCamera.fy: 516.469215\n"
            "Camera.cx: 318.643040\nCamera.cy: 255.313989\nCamera.k1: 0.262383\n"
            "Camera.k2: -0.953104\nCamera.p1: -0.005358\nCamera.p2: 0.002628\n"
            "Camera.k3: 1.163314\nCamera.width: 640\nCamera.height: 480\nCamera.fps: 30.0\n");
  StatusOr<CameraCalibration> c = ReadCameraCalibration(dir / "orb.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_DOUBLE_EQ(c->camera.fx, 517.306408);
  EXPECT_DOUBLE_EQ(c->k3, 1.163314);
  EXPECT_EQ(c->camera.height, 480);
}

TEST(CameraCalibration, TheTelloShipsAsAPreset) {
  StatusOr<CameraCalibration> c = LoadCameraCalibration("tello");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->camera.width, 960);
  EXPECT_EQ(c->camera.height, 720);
  EXPECT_DOUBLE_EQ(c->camera.fx, 921.17);
  EXPECT_DOUBLE_EQ(c->k1, -0.033458);
  const Status s = LoadCameraCalibration("telo").status();
  EXPECT_NE(s.message().find("presets: tello"), std::string::npos) << s.ToString();
}

TEST(CameraCalibration, ErrorsNameTheFileAndTheField) {
  TempDir dir;
  WriteFile(dir / "a.yaml", "image_width: 640\ncamera_matrix:\n  data: [1, 2, 3]\n");
  HM_EXPECT_ERROR_CONTAINS(ReadCameraCalibration(dir / "a.yaml").status(), "a.yaml");
  HM_EXPECT_ERROR_CONTAINS(ReadCameraCalibration(dir / "a.yaml").status(), "expected 9");
  WriteFile(dir / "b.yaml", "Camera.fx: 500\nCamera.fy: 500\nCamera.cx: 320\n");
  HM_EXPECT_ERROR_CONTAINS(ReadCameraCalibration(dir / "b.yaml").status(), "Camera.cy");
  WriteFile(dir / "c.yaml",
            "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [500, 0, 320, 0, 500, "
            "240, 0, 0, 1]\ndistortion_model: equidistant\n");
  HM_EXPECT_ERROR_CONTAINS(ReadCameraCalibration(dir / "c.yaml").status(), "equidistant");
  WriteFile(dir / "d.yaml", "{ not yaml");
  HM_EXPECT_ERROR_CONTAINS(ReadCameraCalibration(dir / "d.yaml").status(), "not YAML");
  const CameraCalibration tello = *LoadCameraCalibration("tello");
  HM_EXPECT_ERROR_CONTAINS(tello.CheckImageSize(640, 480, "frame 0 of x.mp4"), "960x720");
}

TEST(CameraCalibration, UndistortionMovesEachPixelToItsPinholePlace) {
  CameraCalibration c;
  c.camera = {320, 240, 300, 300, 159.5, 119.5};
  c.k1 = -0.25;
  c.k2 = 0.08;
  c.source = "test";
  StatusOr<Undistorter> u = Undistorter::Make(c);
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  // A chequerboard seen through the distortion: each output pixel, projected with the new
  // pinhole camera and distorted with OpenCV's model, lands where the input holds its colour.
  ColorImage distorted(320, 240);
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      const std::uint8_t v = ((x / 16) + (y / 16)) % 2 ? 255 : 0;
      distorted(x, y) = {v, v, v};
    }
  }
  StatusOr<ColorImage> out = u->Apply(distorted);
  ASSERT_TRUE(out.ok());
  const PinholeCamera& k = u->camera();
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << c.k1, c.k2, 0, 0, 0);
  const cv::Mat k0 = (cv::Mat_<double>(3, 3) << 300, 0, 159.5, 0, 300, 119.5, 0, 0, 1);
  int checked = 0, agree = 0;
  for (int y = 20; y < 220; y += 7) {
    for (int x = 20; x < 300; x += 7) {
      std::vector<cv::Point3d> ray = {{(x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0}};
      std::vector<cv::Point2d> px;
      cv::projectPoints(ray, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k0, dist, px);
      // Away from the squares' edges, where the bilinear sampling mixes two squares.
      const auto inside = [](double v) {
        const double f = std::fmod(v + 0.5, 16.0);
        return f > 1.5 && f < 14.5;
      };
      if (px[0].x < 1 || px[0].y < 1 || px[0].x > 318 || px[0].y > 238 || !inside(px[0].x) ||
          !inside(px[0].y))
        continue;
      const int sx = static_cast<int>(std::lround(px[0].x)),
                sy = static_cast<int>(std::lround(px[0].y));
      ++checked;
      agree += (*out)(x, y).r == distorted(sx, sy).r;
    }
  }
  EXPECT_GT(checked, 500);
  EXPECT_GT(agree, checked * 0.97);
  EXPECT_FALSE(u->Apply(ColorImage(10, 10)).ok());
  // Without distortion the image passes through and the camera is the calibration's.
  CameraCalibration none = c;
  none.k1 = none.k2 = 0;
  StatusOr<Undistorter> same = Undistorter::Make(none);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->camera(), none.camera);
  EXPECT_EQ(*same->Apply(distorted), distorted);
}

}  // namespace
}  // namespace hybridmap
