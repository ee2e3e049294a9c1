// Decoding a frame off the wire: the images' sizes are read from their headers and checked
// against the calibration before any pixel is decoded, so a small message cannot make the
// server allocate what its images claim (decompression bombs).

#include "hybridmap/net/wire_frame.h"

#include <gtest/gtest.h>

#include "hybridmap/io/image_io.h"

namespace hybridmap::net {
namespace {

Frame SmallFrame() {
  Frame f;
  f.color_camera = {64, 48, 50, 50, 31.5, 23.5};
  f.color = ColorImage(64, 48, Rgb8{10, 200, 30});
  f.depth_camera = f.color_camera;
  f.depth = DepthImage(64, 48, 1.5f);
  return f;
}

SessionCalibration Calibration(const Frame& f) {
  SessionCalibration c;
  c.color_camera = f.color_camera;
  c.depth_camera = f.depth_camera;
  return c;
}

// Writes a big-endian 32-bit value (a PNG IHDR field).
void Put32(std::vector<std::uint8_t>* b, size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) (*b)[at + k] = static_cast<std::uint8_t>(v >> (24 - 8 * k));
}

TEST(WireFrameTest, HeadersGiveTheSizeOfPngAndJpeg) {
  const Frame f = SmallFrame();
  auto jpeg = EncodeJpeg(f.color, 90);
  auto png = EncodePng16(*f.depth);
  ASSERT_TRUE(jpeg.ok() && png.ok());
  EXPECT_EQ(*EncodedImageSize(*jpeg), std::make_pair(64, 48));
  EXPECT_EQ(*EncodedImageSize(*png), std::make_pair(64, 48));
  const std::vector<std::uint8_t> junk = {1, 2, 3, 4, 5};
  EXPECT_FALSE(EncodedImageSize(junk).ok());
  std::vector<std::uint8_t> cut(jpeg->begin(), jpeg->begin() + 4);
  EXPECT_FALSE(EncodedImageSize(cut).ok()) << "a JPEG cut before its frame header";
}

TEST(WireFrameTest, AnImageWhoseHeaderClaimsMoreIsRefusedUndecoded) {
  const Frame f = SmallFrame();
  auto wire = EncodeWireFrame(f, 90);
  ASSERT_TRUE(wire.ok());
  ASSERT_TRUE(DecodeWireFrame(*wire, Calibration(f)).ok());
  // A depth PNG whose IHDR says 20000x20000 (what a bomb's would): refused by its header.
  WireFrame bomb = *wire;
  Put32(&bomb.depth_bytes, 16, 20000);
  Put32(&bomb.depth_bytes, 20, 20000);
  auto refused = DecodeWireFrame(bomb, Calibration(f));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("depth image header says 20000x20000"),
            std::string::npos)
      << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("not decoded"), std::string::npos);
  // A colour JPEG of another size than the calibration's.
  WireFrame other = *wire;
  auto big = EncodeJpeg(ColorImage(128, 96), 90);
  ASSERT_TRUE(big.ok());
  other.color_bytes = *big;
  auto wrong = DecodeWireFrame(other, Calibration(f));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("colour image header says 128x96"), std::string::npos)
      << wrong.status().ToString();
  // Bytes that are no image at all.
  WireFrame junk = *wire;
  junk.color_bytes = {0xFF, 0xD8, 0x00, 0x00};
  EXPECT_FALSE(DecodeWireFrame(junk, Calibration(f)).ok());
}

}  // namespace
}  // namespace hybridmap::net
