#include "hybridmap/io/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::TempDir;
using testing::WriteFile;

ColorImage TestColorImage(int w = 8, int h = 6) {
  ColorImage image(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      image(x, y) = Rgb8{static_cast<std::uint8_t>(30 * x), static_cast<std::uint8_t>(40 * y),
                         static_cast<std::uint8_t>(200 - 10 * x)};
    }
  }
  return image;
}

TEST(ImageIo, ColorPngRoundTripIsExactAndRgb) {
  TempDir dir;
  const ColorImage image = TestColorImage();
  ASSERT_TRUE(WriteColorPng(dir / "c.png", image).ok());
  // On disk the file is a normal PNG: OpenCV (BGR) sees the red channel last.
  const cv::Mat bgr = cv::imread((dir / "c.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(2, 3)[2], image(3, 2).r);
  EXPECT_EQ(bgr.at<cv::Vec3b>(2, 3)[0], image(3, 2).b);
  const StatusOr<ColorImage> read = ReadColorImage(dir / "c.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(*read, image);
}

TEST(ImageIo, ColorJpegRoundTripIsClose) {
  TempDir dir;
  const ColorImage image(16, 16, Rgb8{200, 100, 50});
  ASSERT_TRUE(WriteColorJpeg(dir / "c.jpg", image, 95).ok());
  const StatusOr<ColorImage> read = ReadColorImage(dir / "c.jpg");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->width(), 16);
  EXPECT_NEAR((*read)(5, 5).r, 200, 4);
  EXPECT_NEAR((*read)(5, 5).g, 100, 4);
  EXPECT_NEAR((*read)(5, 5).b, 50, 4);
  HM_EXPECT_ERROR_CONTAINS(WriteColorJpeg(dir / "q.jpg", image, 101), "quality");
}

TEST(ImageIo, GreyAndBgraInputBecomeRgb) {
  TempDir dir;
  cv::Mat grey(6, 8, CV_8UC1, cv::Scalar(77));
  ASSERT_TRUE(cv::imwrite((dir / "g.png").string(), grey));
  StatusOr<ColorImage> read = ReadColorImage(dir / "g.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ((*read)(1, 1), (Rgb8{77, 77, 77}));

  cv::Mat bgra(6, 8, CV_8UC4, cv::Scalar(10, 20, 30, 128));  // B G R A
  ASSERT_TRUE(cv::imwrite((dir / "a.png").string(), bgra));
  read = ReadColorImage(dir / "a.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ((*read)(2, 3), (Rgb8{30, 20, 10}));

  cv::Mat deep(6, 8, CV_16UC3, cv::Scalar(1000, 2000, 3000));
  ASSERT_TRUE(cv::imwrite((dir / "d.png").string(), deep));
  const StatusOr<ColorImage> rejected = ReadColorImage(dir / "d.png");
  HM_EXPECT_ERROR_CONTAINS(rejected.status(), "d.png");
  HM_EXPECT_ERROR_CONTAINS(rejected.status(), "8-bit");
}

TEST(ImageIo, MissingAndCorruptColorFilesNameTheFile) {
  TempDir dir;
  const StatusOr<ColorImage> missing = ReadColorImage(dir / "nope.png");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  HM_EXPECT_ERROR_CONTAINS(missing.status(), "nope.png");

  WriteFile(dir / "bad.png", "\x89PNG\r\n\x1a\n this is not really a png");
  const StatusOr<ColorImage> corrupt = ReadColorImage(dir / "bad.png");
  EXPECT_EQ(corrupt.status().code(), StatusCode::kDataLoss);
  HM_EXPECT_ERROR_CONTAINS(corrupt.status(), "bad.png");

  HM_EXPECT_ERROR_CONTAINS(WriteColorPng(dir / "no_such_dir" / "x.png", TestColorImage()), "x.png");
  HM_EXPECT_ERROR_CONTAINS(WriteColorPng(dir / "empty.png", ColorImage()), "empty.png");
}

TEST(ImageIo, DepthPngConvertsMetresToMillimetres) {
  TempDir dir;
  DepthImage depth(4, 3, 0.0f);
  depth(0, 0) = 1.2345f;                                  // -> 1235 mm (rounded)
  depth(1, 0) = 0.0004f;                                  // -> 0 mm
  depth(2, 0) = 70.0f;                                    // -> clamped 65535
  depth(3, 0) = -1.0f;                                    // invalid -> 0
  depth(0, 1) = std::numeric_limits<float>::quiet_NaN();  // invalid -> 0
  depth(1, 1) = 2.0f;
  ASSERT_TRUE(WriteDepthPng(dir / "d.png", depth).ok());
  const cv::Mat raw = cv::imread((dir / "d.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 1235);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 2), 65535);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 3), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 0), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 1), 2000);

  const StatusOr<DepthImage> read = ReadDepthPng(dir / "d.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_FLOAT_EQ((*read)(0, 0), 1.235f);
  EXPECT_EQ((*read)(1, 0), 0.0f);
  EXPECT_FLOAT_EQ((*read)(2, 0), 65.535f);
  EXPECT_EQ((*read)(0, 1), 0.0f);
  EXPECT_FLOAT_EQ((*read)(1, 1), 2.0f);

  const StatusOr<DepthImage> tum = ReadDepthPng(dir / "d.png", 5000.0);
  ASSERT_TRUE(tum.ok());
  EXPECT_FLOAT_EQ((*tum)(1, 1), 0.4f);
  HM_EXPECT_ERROR_CONTAINS(ReadDepthPng(dir / "d.png", 0.0).status(), "depth_scale");
}

TEST(ImageIo, DepthReaderRejectsEightBitAndNamesTheFile) {
  TempDir dir;
  ASSERT_TRUE(WriteColorPng(dir / "colour.png", TestColorImage()).ok());
  const StatusOr<DepthImage> read = ReadDepthPng(dir / "colour.png");
  EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument);
  HM_EXPECT_ERROR_CONTAINS(read.status(), "colour.png");
  HM_EXPECT_ERROR_CONTAINS(read.status(), "16-bit");

  const StatusOr<DepthImage> missing = ReadDepthPng(dir / "missing.png");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  HM_EXPECT_ERROR_CONTAINS(missing.status(), "missing.png");
  WriteFile(dir / "trunc.png", "\x89PNG");
  HM_EXPECT_ERROR_CONTAINS(ReadDepthPng(dir / "trunc.png").status(), "trunc.png");
}

TEST(ImageIo, MaskRoundTrip) {
  TempDir dir;
  Mask mask(8, 6, 0);
  mask(3, 2) = kMaskOn;
  mask(7, 5) = kMaskOn;
  ASSERT_TRUE(WriteMaskPng(dir / "m.png", mask).ok());
  const StatusOr<Mask> read = ReadMaskPng(dir / "m.png");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(*read, mask);
  ASSERT_TRUE(WriteColorPng(dir / "c.png", TestColorImage()).ok());
  HM_EXPECT_ERROR_CONTAINS(ReadMaskPng(dir / "c.png").status(), "c.png");
}

TEST(ImageIo, InMemoryCodecs) {
  const ColorImage image(16, 8, Rgb8{10, 120, 240});
  const StatusOr<std::vector<std::uint8_t>> jpeg = EncodeJpeg(image, 90);
  ASSERT_TRUE(jpeg.ok()) << jpeg.status().ToString();
  ASSERT_GT(jpeg->size(), 4u);
  EXPECT_EQ((*jpeg)[0], 0xFF);
  EXPECT_EQ((*jpeg)[1], 0xD8);
  const StatusOr<ColorImage> decoded = DecodeJpeg(*jpeg);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_NEAR((*decoded)(4, 4).b, 240, 4);
  EXPECT_NEAR((*decoded)(4, 4).r, 10, 4);

  DepthImage depth(5, 4, 1.5f);
  depth(2, 2) = 0.0f;
  const StatusOr<std::vector<std::uint8_t>> png = EncodePng16(depth);
  ASSERT_TRUE(png.ok()) << png.status().ToString();
  const StatusOr<DepthImage> depth_back = DecodePng16(*png);
  ASSERT_TRUE(depth_back.ok()) << depth_back.status().ToString();
  EXPECT_EQ(*depth_back, depth);

  const std::vector<std::uint8_t> garbage = {1, 2, 3, 4, 5};
  EXPECT_EQ(DecodeJpeg(garbage).status().code(), StatusCode::kDataLoss);
  EXPECT_FALSE(DecodePng16(garbage).ok());
  EXPECT_FALSE(DecodeJpeg({}).ok());
  // A JPEG is 8-bit: not a depth image.
  HM_EXPECT_ERROR_CONTAINS(DecodePng16(*jpeg).status(), "16-bit");
  EXPECT_FALSE(EncodeJpeg(ColorImage()).ok());
}

TEST(ImageIo, ADecompressionBombIsRefusedByItsHeaderWithinTheDecodeBudget) {
  // A small PNG whose IHDR says 20000x20000 (400 Mpx): refused before a pixel is decoded.
  StatusOr<std::vector<std::uint8_t>> png = EncodePng16(DepthImage(4, 4, 1.0f));
  ASSERT_TRUE(png.ok());
  for (int at : {16, 20}) {
    (*png)[at] = 0;
    (*png)[at + 1] = 0;
    (*png)[at + 2] = 20000 >> 8;
    (*png)[at + 3] = 20000 & 0xFF;
  }
  ASSERT_EQ(*EncodedImageSize(*png), std::make_pair(20000, 20000));
  const Status refused = DecodePng16(*png).status();
  HM_EXPECT_ERROR_CONTAINS(refused, "20000x20000");
  HM_EXPECT_ERROR_CONTAINS(refused, "decode budget");
}

}  // namespace
}  // namespace hybridmap
